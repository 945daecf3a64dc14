#pragma once
// Atomic file writes: write to a temporary file in the same folder, fsync it,
// then rename over the destination. A reader (or a run killed mid-write) sees
// either the old file or the complete new one, never a torn file. A failed
// write (a full disk, EFBIG, EIO) removes the temporary and throws IoError
// naming the file; the previous file under the final name is left untouched.
//
// Fault injection (tests only, docs/reliability.md): write_faults() makes the
// writes of this header fail with a chosen errno once a byte budget is spent,
// so a test can simulate a full disk at any moment of any writer built on
// write_file_atomic (checkpoints, eval --json, synth outputs).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

#include "mssplace/core/error.hpp"

namespace mssplace::io {

/// Test hook: once `budget` (bytes, < 0 = off) is used up, writes fail with `error`.
struct WriteFaults {
  std::atomic<std::int64_t> budget{-1};
  int error = ENOSPC;
  std::atomic<std::int64_t> failures{0};  ///< writes refused so far
};
inline WriteFaults& write_faults() {
  static WriteFaults f;
  return f;
}
/// Arms the hook for one scope: `WriteFaultScope s(1000);` fails writes after 1000 more bytes.
class WriteFaultScope {
 public:
  explicit WriteFaultScope(std::int64_t budget, int error = ENOSPC) {
    write_faults().error = error;
    write_faults().failures = 0;
    write_faults().budget = budget;
  }
  ~WriteFaultScope() { write_faults().budget = -1; }
  WriteFaultScope(const WriteFaultScope&) = delete;
  WriteFaultScope& operator=(const WriteFaultScope&) = delete;
};

namespace detail {
// ::write through the fault hook: a short write up to the budget, then -1/errno.
inline ssize_t write_some(int fd, const char* p, std::size_t n) {
  auto& f = write_faults();
  std::int64_t b = f.budget.load();
  if (b >= 0) {
    if (b == 0) {
      ++f.failures;
      errno = f.error;
      return -1;
    }
    n = std::min<std::size_t>(n, static_cast<std::size_t>(b));
    f.budget.fetch_sub(static_cast<std::int64_t>(n));
  }
  return ::write(fd, p, n);
}
}  // namespace detail

struct AtomicWriteOptions {
  /// fsync the file before the rename. synth turns it off for its thousands of
  /// files and syncs the file system once at the end.
  bool fsync = true;
};

inline void write_file_atomic(const std::string& path, std::string_view bytes, AtomicWriteOptions o = {}) {
  // pid + a counter: unique among the processes and threads writing into one folder.
  static std::atomic<std::uint64_t> seq{0};
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(seq++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  MSSPLACE_CHECK(fd >= 0, IoError, path, ": cannot create temporary file ", tmp, ": ", std::strerror(errno));
  auto give_up = [&](const char* what, int e) {
    ::close(fd);
    ::unlink(tmp.c_str());
    fail<IoError>(path, ": ", what, " failed: ", std::strerror(e), " (the previous file, if any, is unchanged)");
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = detail::write_some(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) give_up("write", n < 0 ? errno : EIO);
    done += static_cast<std::size_t>(n);
  }
  if (o.fsync && ::fsync(fd) != 0) give_up("fsync", errno);
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail<IoError>(path, ": close failed: ", std::strerror(e), " (the previous file, if any, is unchanged)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail<IoError>(path, ": rename from ", tmp, " failed: ", std::strerror(e));
  }
}

/// Largest file read_file accepts (documented in docs/reliability.md): inputs are
/// point clouds, images, CSVs and weights, all far below this.
inline constexpr std::uint64_t max_file_bytes = std::uint64_t{16} << 30;

/// Whole file as bytes; IoError naming the path when it cannot be read.
inline std::string read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  MSSPLACE_CHECK(f, IoError, path, ": cannot open: ", std::strerror(errno));
  std::string data;
  struct stat sb {};
  if (::fstat(::fileno(f), &sb) == 0 && S_ISREG(sb.st_mode)) {
    if (static_cast<std::uint64_t>(sb.st_size) > max_file_bytes) {
      std::fclose(f);
      fail<IoError>(path, ": file is ", sb.st_size, " bytes, above the ", max_file_bytes, "-byte limit");
    }
    data.reserve(static_cast<std::size_t>(sb.st_size));
  }
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) data.append(buf, n);
  const bool err = std::ferror(f);
  std::fclose(f);
  MSSPLACE_CHECK(!err, IoError, path, ": read error");
  return data;
}

}  // namespace mssplace::io
