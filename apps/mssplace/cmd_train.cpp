// mssplace train: trains one MSSPlace branch (lidar, image, semantic or text)
// on a dataset in the OpenPlaceRecognition Oxford layout, writing
// OUT/log.jsonl (one JSON object per epoch), OUT/best.safetensors and
// OUT/last.safetensors (weights loadable by `mssplace infer`), and
// OUT/last.train.safetensors (optimiser state, for --resume).
#include <mssplace/core/parallel.hpp>
#include <mssplace/data/cameras.hpp>
#include <mssplace/train/unimodal.hpp>
#include <sstream>

#include "command.hpp"

namespace {

std::vector<std::string> parse_cameras(const std::string& s) {
  using namespace mssplace;
  if (s == "F" || s == "F+B" || s == "L+R" || s == "A") return data::camera_set(s, data::DatasetKind::oxford);
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string c; std::getline(ss, c, ',');)
    if (!c.empty()) out.push_back(c);
  return out;
}

struct Args {
  std::string data, modality = "lidar", cameras = "F", out = "train_out", val = "test", resume;
  int epochs = 40, threads = 0;
  std::vector<int> milestones{40, 60};
  double lr = 1e-3, wd = 1e-4, voxel = 0.01;
  long batch = 16, limit = 128, max_batches = 0;
  bool fixed = false, no_augment = false, quiet = false;
  unsigned long long seed = 3121999;
};

void run(const Args& a) {
  using namespace mssplace;
  if (a.threads > 0) set_num_threads(a.threads);
  UnimodalConfig c;
  c.modality = parse_modality(a.modality);
  c.root = a.data;
  c.cameras = parse_cameras(a.cameras);
  c.val_subset = a.val;
  c.voxel = a.voxel;
  c.epochs = a.epochs;
  c.milestones = a.milestones;
  c.lr = a.lr;
  c.weight_decay = a.wd;
  c.batch_size = a.batch;
  c.batch_limit = a.limit;
  c.dynamic_batch = !a.fixed;
  c.augment = !a.no_augment;
  c.seed = a.seed;
  c.out_dir = a.out;
  c.max_batches_per_epoch = a.max_batches;
  c.progress = !a.quiet;
  c.resume = a.resume;
  auto r = train_unimodal(c);
  std::printf("trained %s (%d epochs): best validation AR@1 %.4f; weights %s\n", a.modality.c_str(), r.epochs,
              r.best_val_ar_at_1, r.best_weights.c_str());
}

mssplace::cli::Register reg{{"train", "Train one branch (lidar, image, semantic, text) with the MSSPlace recipe",
                             [](CLI::App& app) {
                               auto a = std::make_shared<Args>();
                               app.add_option("--data,-d", a->data, "dataset root (train.csv, test.csv, tracks)")->required();
                               app.add_option("--modality,-m", a->modality, "lidar | image | semantic | text")
                                   ->check(CLI::IsMember({"lidar", "cloud", "image", "semantic", "text"}));
                               app.add_option("--cameras", a->cameras, "camera set F, F+B, L+R, A or a comma list of names")
                                   ->capture_default_str();
                               app.add_option("--epochs", a->epochs, "epochs")->capture_default_str();
                               app.add_option("--milestones", a->milestones, "MultiStepLR milestones (lr x0.1 after each)")
                                   ->capture_default_str();
                               app.add_option("--lr", a->lr, "Adam learning rate")->capture_default_str();
                               app.add_option("--weight-decay", a->wd, "coupled L2 weight decay")->capture_default_str();
                               app.add_option("--batch-size", a->batch, "initial batch size")->capture_default_str();
                               app.add_option("--batch-limit", a->limit, "dynamic batch size limit")->capture_default_str();
                               app.add_flag("--fixed-batch", a->fixed, "keep the batch size fixed (no dynamic expansion)");
                               app.add_flag("--no-augment", a->no_augment, "turn the train-split augmentations off");
                               app.add_option("--voxel", a->voxel, "LiDAR quantisation step")->capture_default_str();
                               app.add_option("--val-split", a->val, "split evaluated each epoch (test or val)")->capture_default_str();
                               app.add_option("--max-batches", a->max_batches, "at most this many batches per epoch (0 = all)");
                               app.add_option("--seed", a->seed, "seed")->capture_default_str();
                               app.add_option("--threads", a->threads, "threads (0 = OpenMP default)");
                               app.add_option("--out,-o", a->out, "output directory")->capture_default_str();
                               app.add_option("--resume", a->resume, "continue the run saved at this prefix (e.g. OUT/last)");
                               app.add_flag("--quiet,-q", a->quiet, "no progress bars");
                               app.callback([a] { run(*a); });
                             }}};

}  // namespace
