// mssplace demo: the paper's ablation on the synthetic world, end to end:
// generate the `small` world, train each unimodal branch (L, I(F), I(A), S(A),
// T(A)), concatenate their descriptors into the late-fusion variants, evaluate
// everything with the OpenPlaceRecognition protocol, print the table, write
// OUT/results.json, OUT/recall_curves.png and per-row curves, and the
// late-fusion checkpoints (OUT/checkpoints/*.safetensors) for `mssplace infer`.
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <mssplace/core/parallel.hpp>
#include <mssplace/data/cameras.hpp>
#include <mssplace/io/run_config.hpp>
#include <mssplace_app/progress/terminal.hpp>
#include <mssplace_app/recipes/unimodal.hpp>
#include <mssplace_app/synth/generate.hpp>
#include <mssplace_app/viz/plot.hpp>

#include "command.hpp"

namespace {

using namespace mssplace;

struct Args {
  std::string out = "demo_out", preset = "small";
  unsigned long long seed = 1;
  int threads = 0;
  double epoch_scale = 1.0;
  index_t max_batches = 0;  ///< per epoch, 0 = all (a quick run for tests)
  bool regenerate = false, quiet = false;
};

// One branch's recipe. The budget (docs/synthetic-world.md, "The demo's recipe"): the
// whole demo in under 15 minutes on 2 cores, LiDAR assumed only ~2x faster than today.
struct Branch {
  std::string name;
  std::string modality;  ///< a task name (BuiltinTasks)
  std::string cameras;
  int epochs;
  int validate_every;
  index_t batch_limit;      ///< dynamic batch size cap (LiDAR steps grow superlinearly with the batch)
  double voxel = 0.02;      ///< LiDAR quantisation (0.5 m in a 25 m-scaled submap)
};

/// 1 / (RMS distance of the rows to their centroid): multiplying a branch's
/// descriptors by it gives every branch the same spread, so no branch's
/// arbitrary scale dominates a concatenation. Label-free (no poses used), and
/// a single positive factor per branch, so the branch's own ranking is unchanged.
double balance_scale(const Tensor<float>& d) {
  const index_t n = d.dim(0), k = d.dim(1);
  std::vector<double> mean(static_cast<std::size_t>(k), 0.0);
  for (index_t i = 0; i < n; ++i)
    for (index_t j = 0; j < k; ++j) mean[static_cast<std::size_t>(j)] += d.at(i, j) / static_cast<double>(n);
  double ss = 0;
  for (index_t i = 0; i < n; ++i)
    for (index_t j = 0; j < k; ++j) {
      const double t = d.at(i, j) - mean[static_cast<std::size_t>(j)];
      ss += t * t;
    }
  const double rms = std::sqrt(ss / static_cast<double>(std::max<index_t>(n, 1)));
  return rms > 0 && std::isfinite(rms) ? 1.0 / rms : 1.0;
}

struct Row {
  std::string name;
  std::vector<std::string> parts;  // branch names, concatenated in MSSPlace order
};

/// [N, sum D_m] = concat_m(scale_m * t_m).
Tensor<float> concat_cols(const std::vector<const Tensor<float>*>& ts, const std::vector<double>& scales) {
  index_t n = ts[0]->dim(0), d = 0;
  for (auto* t : ts) d += t->dim(1);
  Tensor<float> out = Tensor<float>::empty({n, d});
  for (index_t i = 0; i < n; ++i) {
    index_t o = 0;
    for (std::size_t m = 0; m < ts.size(); ++m) {
      const Tensor<float>& t = *ts[m];
      const float s = static_cast<float>(scales[m]);
      for (index_t k = 0; k < t.dim(1); ++k) out.data()[i * d + o + k] = s * t.data()[i * t.dim(1) + k];
      o += t.dim(1);
    }
  }
  return out;
}

void run(const Args& a) {
  namespace fs = std::filesystem;
  if (a.threads > 0) set_num_threads(a.threads);
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(a.out);
  const std::string world = a.out + "/world";
  if (a.regenerate || !fs::exists(world + "/test.csv")) {
    std::printf("== generating the '%s' synthetic world into %s\n", a.preset.c_str(), world.c_str());
    auto st = synth::generate_dataset(world, synth::preset_config(a.preset), a.seed, true);
    (void)st;
  } else {
    std::printf("== reusing the synthetic world in %s (--regenerate to make it again)\n", world.c_str());
  }
  auto ep = [&](int e) { return std::max(1, static_cast<int>(e * a.epoch_scale + 0.5)); };
  // Sized on a quiet 2-core machine (about 9 minutes in all): a LiDAR epoch is
  // ~17 s, an I(F) epoch ~8 s, an I(A) or S(A) epoch (four cameras) ~30 s.
  const std::vector<Branch> branches{{"L", "lidar", "F", ep(10), 2, 32},
                                     {"I(F)", "image", "F", ep(8), 2, 32},
                                     {"I(A)", "image", "A", ep(10), 2, 32},
                                     {"S(A)", "semantic", "A", ep(2), 1, 32},
                                     {"T(A)", "text", "A", ep(30), 5, 128}};
  std::map<std::string, Tensor<float>> desc;
  std::map<std::string, std::string> weights;
  std::map<std::string, double> train_seconds, scale;
  // process CPU time (all threads) next to wall time: wall time on a shared machine says little
  auto cpu_now = [] { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  data::PlaceDataset test_meta = data::open_oxford(world, {.subset = "test", .cameras = {}, .clouds = false, .images = false}, 0);
  const auto places = detail::places_of(test_meta);
  TerminalProgress bar;
  for (const auto& b : branches) {
    UnimodalConfig c;
    c.modality = b.modality;
    c.root = world;
    c.cameras = data::camera_set(b.cameras, data::DatasetKind::oxford);
    c.epochs = b.epochs;
    c.milestones = {std::max(1, b.epochs * 3 / 4)};
    c.seed = a.seed + 17;
    c.out_dir = a.out + "/" + b.name;
    c.progress = !a.quiet;
    c.progress_sink = &bar;
    c.validate_every = b.validate_every;
    c.batch_limit = b.batch_limit;
    c.voxel = b.voxel;
    c.max_batches_per_epoch = a.max_batches;
    const auto tb = std::chrono::steady_clock::now();
    const double cb = cpu_now();
    std::printf("== training %s (%s, cameras %s, %d epochs)\n", b.name.c_str(), b.modality.c_str(),
                b.cameras.c_str(), b.epochs);
    auto r = train_unimodal(c);
    train_seconds[b.name] = std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count();
    std::printf("   best test AR@1 during training: %.4f (%.0f s wall, %.0f s CPU)\n", r.best_val_ar_at_1,
                train_seconds[b.name], cpu_now() - cb);
    // descriptors of the test split with the best checkpoint (the trainer validates on test)
    if (r.best_val_descriptors.numel() > 0) {
      desc[b.name] = r.best_val_descriptors;
    } else {
      const auto test_ds = data::open_oxford(world, dataset_options(c, "test"), 0);
      desc[b.name] = with_task(BuiltinTasks{}, b.modality, [&]<class Tk>(std::type_identity<Tk>) {
        if constexpr (!reads_place_dataset<Tk>) {
          fail<ValueError>("demo: the ", Tk::name, " modality does not read the synthetic world");
          return Tensor<float>();
        } else {
          Rng rng(0);
          Tk task(c.task_settings(), rng);
          io::load_state_dict(task.model, r.best_weights);
          if constexpr (requires { task.load_extra(r.best_weights, ""); }) task.load_extra(r.best_weights, "");
          return describe(task, test_ds);
        }
      });
    }
    weights[b.name] = r.best_weights;
    // The reference concatenates raw descriptors; separately trained branches
    // here end with very different scales (e.g. I(A) sums four cameras), so
    // the fused rows balance them first (balance_scale; docs/synthetic-world.md).
    scale[b.name] = balance_scale(desc[b.name]);
    std::printf("   descriptor spread on test: %.3f (fusion scale %.4f)\n", 1.0 / scale[b.name], scale[b.name]);
  }
  // the paper's rows; concatenation order image | semantic | cloud | text (LateFusionModel)
  const std::vector<Row> rows{{"L", {"L"}},
                              {"I(F)", {"I(F)"}},
                              {"I(A)", {"I(A)"}},
                              {"S(A)", {"S(A)"}},
                              {"T(A)", {"T(A)"}},
                              {"L+I(F)", {"I(F)", "L"}},
                              {"L+I(A)", {"I(A)", "L"}},
                              {"L+I(A)+S(A)", {"I(A)", "S(A)", "L"}},
                              {"L+I(A)+T(A)", {"I(A)", "L", "T(A)"}},
                              {"L+I(A)+S(A)+T(A)", {"I(A)", "S(A)", "L", "T(A)"}}};
  nlohmann::ordered_json results = nlohmann::ordered_json::array();
  std::vector<viz::Series> curves;
  std::printf("\n%-20s %6s %9s %9s\n", "model", "dim", "AR@1", "AR@1%");
  std::printf("%-20s %6s %9s %9s\n", "--------------------", "------", "---------", "---------");
  for (const auto& row : rows) {
    std::vector<const Tensor<float>*> ts;
    std::vector<double> scales;
    nlohmann::ordered_json row_scales = nlohmann::ordered_json::object();
    for (const auto& p : row.parts) {
      ts.push_back(&desc.at(p));
      scales.push_back(ts.size() == 1 && row.parts.size() == 1 ? 1.0 : scale.at(p));
      row_scales[p] = scales.back();
    }
    const Tensor<float> d = ts.size() == 1 ? *ts[0] : concat_cols(ts, scales);
    const auto res = eval::evaluate(places, d);
    std::printf("%-20s %6lld %8.2f%% %8.2f%%\n", row.name.c_str(), static_cast<long long>(d.dim(1)),
                100 * res.ar_at(1), 100 * res.ar_at_1_percent);
    results.push_back({{"name", row.name}, {"dim", d.dim(1)}, {"ar_at_1", res.ar_at(1)},
                       {"ar_at_1_percent", res.ar_at_1_percent}, {"ar_at_n", res.ar_at_n}, {"num_pairs", res.num_pairs},
                       {"train_seconds", row.parts.size() == 1 ? train_seconds[row.name] : 0.0},
                       {"scales", row_scales}});
    viz::Series s;
    s.label = row.name;
    for (std::size_t n = 0; n < res.ar_at_n.size(); ++n) {
      s.x.push_back(static_cast<double>(n + 1));
      s.y.push_back(100 * res.ar_at_n[n]);
    }
    curves.push_back(s);
  }
  io::write_file_atomic(a.out + "/results.json", results.dump(2) + "\n");
  viz::PlotOptions po;
  po.title = "MSSPlace ablation on the synthetic world: AR@N";
  po.x_label = "N";
  po.y_label = "average recall (%)";
  viz::line_plot(curves, po).save_png(a.out + "/recall_curves.png");
  viz::line_plot({curves[0], curves[2], curves[6]}, po).save_png(a.out + "/recall_curves_L_I_LI.png");
  // late-fusion checkpoints from the separately trained branches
  fs::create_directories(a.out + "/checkpoints");
  // Each branch's weights carry its configuration (io::RunConfig); the late-fusion file
  // merges them: the image branch's cameras and image size, the LiDAR branch's voxel, and
  // the fusion scales (each module's descriptor is multiplied by its scale before the
  // concatenation), so `mssplace infer` on it gives the demo's fused rows.
  auto assemble = [&](const std::string& name, const std::vector<std::pair<std::string, std::string>>& parts) {
    io::SafeTensors st;
    io::RunConfig cfg;
    cfg.modality = name;
    cfg.dataset = "oxford";
    cfg.protocol = "opr-ar@n (test split, 25 m)";
    cfg.extra["world"] = "synthetic '" + a.preset + "', seed " + std::to_string(a.seed);
    for (const auto& [branch, prefix] : parts) {
      const auto w = io::SafeTensors::load(weights.at(branch));
      for (const auto& [k, e] : w.tensors) st.tensors[prefix + k] = e;
      cfg.fusion_scales.push_back(scale.at(branch));
      const auto bc = io::RunConfig::read(w);
      MSSPLACE_CHECK(bc.has_value(), IoError, w.source, ": branch weights without a configuration");
      if (bc->voxel) cfg.voxel = bc->voxel;
      if (prefix == "image_module.") cfg.cameras = bc->cameras, cfg.image = bc->image;
    }
    cfg.write(st);
    st.metadata["format"] = "mssplace-weights";
    st.save(a.out + "/checkpoints/" + name + ".safetensors");
  };
  assemble("mssplace-li", {{"I(A)", "image_module."}, {"L", "cloud_module."}});
  assemble("mssplace-lis", {{"I(A)", "image_module."}, {"S(A)", "semantic_module."}, {"L", "cloud_module."}});
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\nresults: %s/results.json, curves: %s/recall_curves.png, checkpoints: %s/checkpoints/ (%.1f min wall, %.0f s CPU)\n",
              a.out.c_str(), a.out.c_str(), a.out.c_str(), secs / 60, cpu_now());
}

mssplace::cli::Register reg{{"demo", "Synthetic world -> train every branch -> the paper's ablation table",
                             [](CLI::App& app) {
                               auto a = std::make_shared<Args>();
                               app.add_option("--out,-o", a->out, "output folder")->capture_default_str();
                               app.add_option("--preset", a->preset, "synthetic world preset (tiny, small, full)")
                                   ->capture_default_str();
                               app.add_option("--seed", a->seed, "seed")->capture_default_str();
                               app.add_option("--epoch-scale", a->epoch_scale, "multiply every branch's epochs")
                                   ->capture_default_str();
                               app.add_option("--max-batches", a->max_batches,
                                              "batches per epoch (0 = all; a quick smoke run)");
                               app.add_option("--threads", a->threads, "threads (0 = OpenMP default)");
                               app.add_flag("--regenerate", a->regenerate, "generate the world even if it exists");
                               app.add_flag("--quiet,-q", a->quiet, "no progress bars");
                               app.callback([a] { run(*a); });
                             }}};

}  // namespace
