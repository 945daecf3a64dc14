#pragma once
// Error types and checking macros. Every run-time failure in mssplace is an
// exception whose message names the operation (or file) and the problem, so
// bad input never turns into a crash or silent garbage.
#include <sstream>
#include <stdexcept>
#include <string>

namespace mssplace {

/// Base class of all mssplace errors.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// A tensor had the wrong rank or extent for an op.
struct ShapeError : Error {
  using Error::Error;
};
/// A file was missing, truncated or malformed.
struct IoError : Error {
  using Error::Error;
};
/// An argument value was out of range or otherwise invalid.
struct ValueError : Error {
  using Error::Error;
};

namespace detail {
template <class... Args>
std::string cat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

/// Throws E with the concatenation of the arguments.
template <class E = Error, class... Args>
[[noreturn]] void fail(const Args&... args) {
  throw E(detail::cat(args...));
}

}  // namespace mssplace

/// MSSPLACE_CHECK(cond, ErrorType, message parts...): throws when cond is false.
#define MSSPLACE_CHECK(cond, E, ...)                 \
  do {                                               \
    if (!(cond)) ::mssplace::fail<E>(__VA_ARGS__);   \
  } while (0)
