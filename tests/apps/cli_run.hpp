#pragma once
// Running the built `mssplace` CLI from tests/apps: a scratch folder per test binary
// run (removed at exit) and cli(args) -> exit status + everything it printed.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace apps_testing {

namespace fs = std::filesystem;

struct Run {
  int rc = -1;
  std::string log;  // stdout and stderr together
};

/// p in double quotes, for a command line.
inline std::string q(const fs::path& p) { return "\"" + p.string() + "\""; }

/// A scratch folder per test binary run (removed at exit).
inline const fs::path& scratch() {
  static const struct Dir {
    fs::path p = fs::temp_directory_path() / ("mssplace_apps_" + std::to_string(::getpid()));
    Dir() { fs::create_directories(p); }
    ~Dir() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } dir;
  return dir.p;
}

/// Runs the built `mssplace` with args (already quoted where needed), with
/// environment assignments env ("NAME=value ...", may be empty) in front.
inline Run cli_env(const std::string& env, const std::string& args) {
  const fs::path log = scratch() / "cli.log";
  const std::string cmd =
      env + (env.empty() ? "" : " ") + "\"" + MSSPLACE_CLI + "\" " + args + " > \"" + log.string() + "\" 2>&1";
  Run r;
  const int st = std::system(cmd.c_str());
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  r.log = ss.str();
  return r;
}

/// Runs the built `mssplace` with args (already quoted where needed).
inline Run cli(const std::string& args) { return cli_env("", args); }

}  // namespace apps_testing
