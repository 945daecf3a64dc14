// mssplace prepare: turn a raw benchmark layout into OpenPlaceRecognition-style CSVs.
//   mssplace prepare pointnetvlad --root BENCHMARK_DATASETS --out DIR
// writes DIR/test.csv (the 23 evaluation runs, in_query from the region boxes P1-P4) and
// DIR/train.csv (out-of-box submaps of the training runs); works with a partial copy.
#include <iostream>
#include <memory>
#include <mssplace/eval/pointnetvlad.hpp>
#include <string>

#include "command.hpp"

namespace mssplace::cli {
namespace {

void run_pointnetvlad(const std::string& root, const std::string& out) {
  const auto s = eval::make_pointnetvlad_split(root);
  std::cout << "evaluation runs: " << s.eval_runs_found.size() << " of " << eval::pointnetvlad_eval_runs().size()
            << " found; test rows " << s.test_rows.size() << ", queries (in a region box) " << s.num_queries << "\n";
  if (!s.eval_runs_missing.empty()) {
    std::cout << "missing evaluation runs:";
    for (const auto& r : s.eval_runs_missing) std::cout << " " << r;
    std::cout << "\n";
  }
  std::cout << "training runs: " << s.train_runs.size() << "; train rows (outside the boxes) " << s.train_rows.size()
            << "\n";
  if (!s.runs_without_train_csv.empty())
    std::cout << "runs without pointcloud_locations_20m_10overlap.csv: " << s.runs_without_train_csv.size() << "\n";
  if (s.missing_test_clouds || s.missing_train_clouds)
    std::cout << "note: " << s.missing_test_clouds << " test and " << s.missing_train_clouds
              << " train submaps listed in the CSVs have no .bin file under the root\n";
  for (const auto& f : eval::write_pointnetvlad_split(s, out)) std::cout << "wrote " << f << "\n";
}

void setup(CLI::App& app) {
  app.require_subcommand(1);
  auto* p = app.add_subcommand("pointnetvlad", "PointNetVLAD Oxford benchmark (benchmark_datasets/oxford/<run>/...)");
  struct Args {
    std::string root, out;
  };
  auto a = std::make_shared<Args>();
  p->add_option("--root", a->root, "BENCHMARK_DATASETS folder (holding oxford/) or the oxford folder itself")
      ->required()
      ->check(CLI::ExistingDirectory);
  p->add_option("--out", a->out, "output folder for test.csv and train.csv")->required();
  p->callback([a] { run_pointnetvlad(a->root, a->out); });
}

Register reg{{"prepare", "build train/test CSVs from a raw benchmark layout", setup}};

}  // namespace
}  // namespace mssplace::cli
