// mssplace synth: renders the synthetic multi-sensor world into the
// OpenPlaceRecognition Oxford layout (docs/synthetic-world.md).
#include <cstdio>
#include <iostream>
#include <memory>
#include <mssplace_app/synth/generate.hpp>

#include "command.hpp"

namespace {
struct SynthArgs {
  std::string out;
  std::string preset = "small";
  std::uint64_t seed = 0;
  bool overwrite = false;
  int threads = 0;
};

void setup(CLI::App& app) {
  auto a = std::make_shared<SynthArgs>();
  app.add_option("--out", a->out, "output folder (created; must be empty unless --overwrite)")->required();
  app.add_option("--preset", a->preset, "world size: tiny (seconds, tests), small (the demo), full (larger, harder)")
      ->check(CLI::IsMember({"tiny", "small", "full"}));
  app.add_option("--seed", a->seed, "world seed; the same seed gives byte-identical files");
  app.add_flag("--overwrite", a->overwrite, "replace the track folders, CSVs and synth_meta.json of an earlier run");
  app.add_option("--threads", a->threads, "render threads (default: OpenMP's)");
  app.callback([a] {
    if (a->threads > 0) mssplace::set_num_threads(a->threads);
    const auto cfg = mssplace::synth::preset_config(a->preset);
    const auto st = mssplace::synth::generate_dataset(a->out, cfg, a->seed, a->overwrite);
    std::printf("synth: preset %s seed %llu -> %s\n", a->preset.c_str(), static_cast<unsigned long long>(a->seed),
                a->out.c_str());
    std::printf("synth: train %lld, val %lld, test %lld rows (%lld queries); %lld files, %.1f MB in %.2f s\n",
                static_cast<long long>(st.train_rows), static_cast<long long>(st.val_rows),
                static_cast<long long>(st.test_rows), static_cast<long long>(st.queries),
                static_cast<long long>(st.files), st.bytes / 1e6, st.seconds);
  });
}

mssplace::cli::Register reg{{"synth", "render the synthetic multi-sensor world (Oxford layout)", setup}};
}  // namespace
