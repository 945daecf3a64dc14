#pragma once
// Subcommand registry of the mssplace tool. A cmd_<name>.cpp file defines
//   static mssplace::cli::Register reg{{"name", "one-line help", setup}};
// where setup(CLI::App&) adds the options and the callback.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace mssplace::cli {

struct Command {
  std::string name;
  std::string help;
  std::function<void(CLI::App&)> setup;
};

std::vector<Command>& registry();

struct Register {
  explicit Register(Command c) { registry().push_back(std::move(c)); }
};

}  // namespace mssplace::cli
