// mssplace train: trains one MSSPlace branch (lidar, image, semantic or text)
// on a dataset in the OpenPlaceRecognition Oxford layout, writing
// OUT/log.jsonl (one JSON object per epoch), OUT/best.safetensors and
// OUT/last.safetensors (weights loadable by `mssplace infer`), and
// OUT/last.train.safetensors (weights, optimiser state and run position, for
// --resume). Under `mpirun -np N` (built with MSSPLACE_WITH_MPI) the N processes
// train one data-parallel run (docs/distributed.md).
#include <mssplace/core/parallel.hpp>
#include <mssplace/data/cameras.hpp>
#include <mssplace/train/mpi_collective.hpp>
#include <mssplace/train/unimodal.hpp>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <thread>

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
  long chunk = -1, checkpoint_every = 0;  // -1: by modality (docs/distributed.md, memory model)
};

void train(const Args& a, mssplace::Collective* comm) {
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
  // LiDAR: ~105 MB of tape per sample, so chunks of 16 keep a step near 2 GB at any batch;
  // images ~15 MB per sample (chunks of 128); text needs none.
  c.chunk = a.chunk >= 0 ? a.chunk : c.modality == Modality::lidar ? 16 : c.modality == Modality::text ? 0 : 128;
  c.checkpoint_every = a.checkpoint_every;
  c.collective = comm;
  c.progress = c.progress && (!comm || comm->rank() == 0);
  auto r = train_unimodal(c);
  if (comm && comm->rank() != 0) return;
  std::printf("trained %s (%d epochs): best validation AR@1 %.4f; weights %s\n", a.modality.c_str(), r.epochs,
              r.best_val_ar_at_1, r.best_weights.c_str());
}

// Under mpirun (Open MPI sets OMPI_COMM_WORLD_SIZE) each process is a rank of
// one data-parallel run; an error on any rank is printed with the rank and ends
// every rank (MPI_Abort), so no rank waits in a collective forever.
void run(const Args& a) {
#ifdef MSSPLACE_HAS_MPI
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK")) {
    static int argc = 0;
    static char** argv = nullptr;
    mssplace::MpiSession session(&argc, &argv);
    mssplace::MpiCollective comm;
    if (comm.size() > 1) {
      try {
        train(a, &comm);
      } catch (const std::exception& e) {
        const std::string msg = "mssplace train: rank " + std::to_string(comm.rank()) + " of " + std::to_string(comm.size()) +
                                " failed: " + e.what() + "\n";
        std::fwrite(msg.data(), 1, msg.size(), stderr);  // one write: ranks' lines do not interleave
        std::fflush(stderr);
        std::this_thread::sleep_for(std::chrono::seconds(1));  // lets ranks that failed the same way say so too
        comm.abort(1);
      }
      return;
    }
  }
#endif
  train(a, nullptr);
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
                               app.add_option("--chunk", a->chunk,
                                              "multi-stage step when a batch (or a rank's slice) exceeds this many samples; "
                                              "bounds memory (0 = never; default: lidar 16, image/semantic 128, text 0)");
                               app.add_option("--checkpoint-every", a->checkpoint_every,
                                              "also checkpoint OUT/last every STEPS batches, for --resume mid-epoch (0 = epoch ends only)")
                                   ->capture_default_str();
                               app.callback([a] { run(*a); });
                             }}};

}  // namespace
