// mssplace: command-line entry point. Subcommands register themselves.
#include <algorithm>
#include <iostream>
#include <mssplace/core/error.hpp>
#include <mssplace/core/isa.hpp>
#include <mssplace/kernels/blas.hpp>
#include <mssplace/version.hpp>
#include <string>

#include "mssplace_app/platform/blas_reexec.hpp"

#include "command.hpp"

namespace mssplace::cli {
std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace mssplace::cli

int main(int argc, char** argv) {
  // OpenBLAS's AVX-512 kernels on CPUs its table does not know (re-executes once)
  mssplace::apps::prefer_avx512_blas(argv);
  CLI::App app{"mssplace: multimodal place recognition (MSSPlace) on the CPU"};
  app.require_subcommand(1);
  // which kernels run: the instruction-set path (core/isa.hpp, MSSPLACE_ISA) and OpenBLAS's set
  app.set_version_flag("--version", [] {
    std::string v = std::string("mssplace ") + mssplace::version + "\ninstruction set: " + mssplace::isa_summary() +
                    "\nblas kernels: " + mssplace::kernels::blas_kernels();
    if (!mssplace::isa_note().empty()) v += "\nnote: " + mssplace::isa_note();
    return v;
  });
  auto& cmds = mssplace::cli::registry();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (auto& c : cmds) c.setup(*app.add_subcommand(c.name, c.help));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const mssplace::Error& e) {
    std::cerr << "mssplace: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "mssplace: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
