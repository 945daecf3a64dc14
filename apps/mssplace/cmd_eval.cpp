// mssplace eval: the OpenPlaceRecognition AR@N / AR@1% protocol on precomputed descriptors.
//   mssplace eval --csv TEST.csv --descriptors D.safetensors --json OUT.json [--plot FILE.png]
//                 [--results A.json B.json ...] [--label NAME] [--search exact|hnsw] [--details]
// D.safetensors holds `descriptors` float32 [N, D] in the CSV's row order; the CSV needs the
// columns track, northing, easting and optionally in_query (all rows are queries when absent).
// --plot draws AR@N (%) for N = 1..25: this run's curve and one per --results file (JSON
// written by an earlier `mssplace eval`). With --results and --plot alone it only plots.
// Or with a model and a dataset (descriptors computed on the fly, eval mode):
//   mssplace eval --data DIR --modality lidar|image|semantic|text --weights W.safetensors
//                 [--cameras F|A|...] [--tfidf DIR/tfidf.safetensors] --json OUT.json
// uses DIR/test.csv and a branch trained by `mssplace train` (or converted from PyTorch).
#include <filesystem>
#include <iostream>
#include <memory>
#include <mssplace/eval/hnsw.hpp>
#include <mssplace/eval/report.hpp>
#include <mssplace/io/safetensors.hpp>
#include <mssplace_app/recipes/unimodal.hpp>
#include <mssplace/data/cameras.hpp>
#include <string>
#include <vector>

#include "command.hpp"
#include "frame_sources.hpp"
#include <mssplace/eval/frame_protocol.hpp>
#include <mssplace/models/raw_pixels.hpp>
#include <mssplace_app/viz/plot.hpp>

namespace mssplace::cli {
namespace {

struct EvalArgs {
  std::string csv, descriptors, key = "descriptors", json, plot, label, search = "exact";
  std::vector<std::string> results;
  std::string data, modality, weights, cameras = "F", tfidf;
  bool details = false;
  int hnsw_ef = 128;
  // --dataset kitti | kitti-bev: BEVPlace's frame protocol on one sequence
  std::string dataset = "oxford", sequence;
  bool raw_pixels = false;
  double voxel_flag = 0;
};

Tensor<float> load_descriptors(const std::string& path, const std::string& key) {
  const auto st = io::SafeTensors::load(path);
  MSSPLACE_CHECK(st.contains(key), IoError, path, ": no tensor '", key, "' (use --key to pick another)");
  const auto& e = st.at(key);
  MSSPLACE_CHECK(e.dtype == io::DType::F32 || e.dtype == io::DType::F64, IoError, path, ": tensor '", key,
                 "' has dtype ", io::dtype_name(e.dtype), ", expected F32 (or F64) [N, D]");
  MSSPLACE_CHECK(e.shape.rank() == 2, IoError, path, ": tensor '", key, "' has shape ", e.shape.str(),
                 ", expected [N, D]");
  return e.tensor<float>();
}

viz::Series curve_from_json(const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(io::read_file(path));
  } catch (const nlohmann::json::exception& e) {
    fail<IoError>(path, ": not valid JSON: ", e.what());
  }
  MSSPLACE_CHECK(j.is_object() && j.contains("ar_at_n") && j["ar_at_n"].is_array(), IoError, path,
                 ": no ar_at_n array (not an `mssplace eval` result)");
  viz::Series s;
  s.label = j.contains("label") && j["label"].is_string() ? j["label"].get<std::string>()
                                                           : std::filesystem::path(path).stem().string();
  int n = 1;
  for (const auto& v : j["ar_at_n"]) {
    s.x.push_back(n++);
    s.y.push_back(v.is_number() ? 100.0 * v.get<double>() : NAN);
  }
  return s;
}

viz::Series curve_from_result(const eval::EvalResult& r, const std::string& label) {
  viz::Series s{label, {}, {}};
  for (std::size_t i = 0; i < r.ar_at_n.size(); ++i) {
    s.x.push_back(static_cast<double>(i + 1));
    s.y.push_back(100.0 * r.ar_at_n[i]);
  }
  return s;
}

SourceArgs source_args(const EvalArgs& a) {
  SourceArgs s;
  s.dataset = a.dataset;
  s.data = a.data;
  s.sequence = a.sequence;
  s.weights = a.weights;
  s.modality = a.modality;
  s.tfidf = a.tfidf;
  if (a.cameras != "F") s.cameras = a.cameras;
  if (a.voxel_flag > 0) s.voxel = a.voxel_flag;
  return s;
}

// kitti / kitti-bev: BEVPlace's protocol on --sequence with descriptors from a file, weights or raw pixels.
void run_frame_eval(const EvalArgs& a) {
  MSSPLACE_CHECK(!a.data.empty() && !a.sequence.empty(), ValueError, "eval --dataset ", a.dataset,
                 " needs --data ROOT and --sequence S");
  const eval::FrameProtocol p = eval::bevplace_protocol(a.sequence);  // unknown sequence: refused before any work
  const int given = !a.descriptors.empty() + !a.weights.empty() + a.raw_pixels;
  MSSPLACE_CHECK(given == 1, ValueError, "eval --dataset ", a.dataset,
                 " needs exactly one of --descriptors D.safetensors, --weights W.safetensors or --raw-pixels");
  const auto pos = kitti_positions(a.dataset, a.data, a.sequence);
  Tensor<float> d;
  std::string what;
  if (a.raw_pixels) {
    MSSPLACE_CHECK(a.dataset == "kitti-bev", ValueError, "--raw-pixels describes BEV images: use --dataset kitti-bev");
    d = raw_pixel_descriptors(data::open_kitti_bev(a.data, a.sequence).load_all(), 4);
    what = "raw pixels (4x4 block average, L2-normalised)";
  } else if (!a.weights.empty()) {
    d = describe_source(source_args(a));
    what = a.weights;
  } else {
    d = load_descriptors(a.descriptors, a.key);
    what = a.descriptors;
  }
  MSSPLACE_CHECK(d.dim(0) == static_cast<index_t>(pos.size()), ShapeError, what, ": ", d.dim(0), " descriptors but sequence ",
                 a.sequence, " has ", pos.size(), " frames (one descriptor per frame, frame order)");
  const auto r = eval::evaluate_frames(pos, d, p);
  std::printf("%s %s (%s): %lld queries, %lld database frames, %lld queries without a positive skipped\n",
              a.dataset.c_str(), a.sequence.c_str(), what.c_str(), static_cast<long long>(r.num_queries),
              static_cast<long long>(r.num_database), static_cast<long long>(r.num_skipped));
  for (std::size_t i = 0; i < r.ns.size(); ++i) std::printf("  Recall@%-3lld %.4f\n", static_cast<long long>(r.ns[i]), r.recall[i]);
  if (!a.json.empty()) {
    nlohmann::ordered_json out;
    out["label"] = a.label.empty() ? what : a.label;
    out["dataset"] = a.dataset;
    out["sequence"] = a.sequence;
    out["protocol"] = p.json();
    const auto j = r.json();
    for (auto it = j.begin(); it != j.end(); ++it) out[it.key()] = it.value();
    io::write_file_atomic(a.json, out.dump(1) + "\n");
    std::printf("wrote %s\n", a.json.c_str());
  }
}

void run_eval(EvalArgs a) {
  check_dataset(a.dataset);
  if (a.dataset == "kitti" || a.dataset == "kitti-bev") return run_frame_eval(a);
  MSSPLACE_CHECK(!a.raw_pixels, ValueError, "--raw-pixels is for --dataset kitti-bev");
  std::vector<viz::Series> curves;
  Tensor<float> computed;
  if (!a.data.empty()) {
    MSSPLACE_CHECK(!a.weights.empty(), ValueError, "eval with --data needs --weights");
    computed = describe_source(source_args(a));
    if (a.csv.empty()) a.csv = a.data + "/test.csv";
    if (a.descriptors.empty()) a.descriptors = a.weights;
  }
  const bool evaluating = !a.csv.empty() || !a.descriptors.empty();
  MSSPLACE_CHECK(evaluating || (!a.results.empty() && !a.plot.empty()), ValueError,
                 "eval needs --csv and --descriptors (or --results with --plot to only draw curves)");
  if (evaluating) {
    MSSPLACE_CHECK(!a.csv.empty() && !a.descriptors.empty(), ValueError, "eval needs both --csv and --descriptors");
    const auto table = io::read_csv(a.csv);
    const auto places = eval::load_places(table);
    const auto desc = computed.defined() ? computed : load_descriptors(a.descriptors, a.key);
    MSSPLACE_CHECK(desc.dim(0) == static_cast<index_t>(places.size()), ShapeError, a.descriptors, ": '", a.key,
                   "' has ", desc.dim(0), " rows but ", a.csv, " has ", places.size(),
                   " rows (one descriptor per CSV row, same order)");
    eval::EvalOptions opt;
    if (a.search == "hnsw")
      opt.search = eval::hnsw_search({.ef_search = a.hnsw_ef});
    else
      MSSPLACE_CHECK(a.search == "exact", ValueError, "--search must be exact or hnsw, got '", a.search, "'");
    const auto r = eval::evaluate(places, desc, opt);
    MSSPLACE_CHECK(r.tracks.size() >= 2, ValueError, a.csv, ": only ", r.tracks.size(),
                   " track(s); AR@N averages over ordered pairs of different tracks, so it needs at least two");
    MSSPLACE_CHECK(r.num_pairs > 0, ValueError, a.csv, ": none of the ", r.pairs.size(),
                   " ordered track pairs has a query with a database row within 25 m; nothing to average");
    std::cout << eval::format_table(r);
    const std::string label = a.label.empty() ? std::filesystem::path(a.descriptors).stem().string() : a.label;
    if (!a.json.empty()) {
      auto j = eval::to_json(r, a.details);
      nlohmann::ordered_json out;
      out["label"] = label;
      out["csv"] = a.csv;
      out["descriptors"] = a.descriptors;
      out["search"] = a.search;
      for (auto it = j.begin(); it != j.end(); ++it) out[it.key()] = it.value();
      io::write_file_atomic(a.json, out.dump(1) + "\n");
      std::cout << "wrote " << a.json << "\n";
    }
    curves.push_back(curve_from_result(r, label));
  }
  for (const auto& f : a.results) curves.push_back(curve_from_json(f));
  if (!a.plot.empty()) {
    viz::save_line_plot(a.plot, curves,
                        {.title = "Average Recall@N", .x_label = "N (top-N retrieved)", .y_label = "AR@N (%)",
                         .x_min = 1, .x_max = 25});
    std::cout << "wrote " << a.plot << "\n";
  }
}

void setup(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  app.add_option("--csv", a->csv, "test table (track, northing, easting[, in_query])")->check(CLI::ExistingFile);
  app.add_option("--descriptors", a->descriptors, "descriptors (.safetensors, float32 [N, D] in CSV row order)")
      ->check(CLI::ExistingFile);
  app.add_option("--key", a->key, "tensor name in --descriptors (default: descriptors)");
  app.add_option("--json", a->json, "write the results (ar_at_n, ar_at_1, ar_at_1_percent, num_pairs, pairs)");
  app.add_option("--plot", a->plot, "draw the AR@N curve(s) as a PNG");
  app.add_option("--results", a->results, "earlier result JSON files to add to the plot")->check(CLI::ExistingFile);
  app.add_option("--label", a->label, "name of this run in the JSON and the plot (default: descriptors file stem)");
  app.add_option("--search", a->search, "exact (default) or hnsw (approximate, for very large maps)");
  app.add_option("--hnsw-ef", a->hnsw_ef, "HNSW search list size (default 128)");
  app.add_flag("--details", a->details, "also store per-query retrievals in the JSON");
  app.add_option("--data", a->data, "dataset root: compute the descriptors of DIR/test.csv with a model")
      ->check(CLI::ExistingDirectory);
  app.add_option("--modality", a->modality, "with --weights lacking a stored configuration: lidar | image | semantic | text | bev");
  app.add_option("--weights", a->weights, "with --data: weights (.safetensors; their stored configuration names the model)")->check(CLI::ExistingFile);
  app.add_option("--cameras", a->cameras, "with --data: camera set F, F+B, L+R, A or one camera name");
  app.add_option("--tfidf", a->tfidf, "with --data --modality text: fitted TF-IDF+PCA (default: next to the weights)");
  app.add_option("--voxel", a->voxel_flag, "with --weights: lidar quantisation step (default: the weights' configuration, else 0.01)");
  app.add_option("--dataset", a->dataset, "oxford (default) | nclt | kitti | kitti-bev (BEVPlace's protocol on --sequence)")
      ->check(CLI::IsMember({"oxford", "nclt", "kitti", "kitti-bev"}))->capture_default_str();
  app.add_option("--sequence", a->sequence, "kitti / kitti-bev: the sequence (00, 02, 05 or 06)");
  app.add_flag("--raw-pixels", a->raw_pixels, "kitti-bev: evaluate the raw-pixel reference descriptor (4x4 block average, L2)");
  app.callback([a] { run_eval(*a); });
}

Register reg{{"eval", "AR@N / AR@1% place-recognition evaluation (OpenPlaceRecognition protocol)", setup}};

}  // namespace
}  // namespace mssplace::cli
