// mssplace train: trains one MSSPlace branch (lidar, image, semantic or text)
// on a dataset in the OpenPlaceRecognition Oxford layout, or the bev branch on
// KITTI-BEV sequences (--dataset kitti-bev) or raw KITTI odometry scans rasterised to
// BEV images first (--dataset kitti), with the bev recipe's defaults, all through
// the same generic recipe, writing
// OUT/log.jsonl (one JSON object per epoch), OUT/best.safetensors and
// OUT/last.safetensors (weights loadable by `mssplace infer`), and
// OUT/last.train.safetensors (weights, optimiser state and run position, for
// --resume). Under `mpirun -np N` (built with MSSPLACE_WITH_MPI) the N processes
// train one data-parallel run (docs/distributed.md).
#include <mssplace/core/parallel.hpp>
#include <mssplace/data/cameras.hpp>
#include <mssplace/train/mpi_collective.hpp>
#include <mssplace_app/progress/terminal.hpp>
#include <mssplace_app/recipes/bev.hpp>
#include <mssplace_app/recipes/unimodal.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <thread>

#include "command.hpp"

namespace {

std::vector<std::string> parse_cameras(const std::string& s, mssplace::data::DatasetKind kind) {
  using namespace mssplace;
  if (s == "F" || s == "F+B" || s == "L+R" || s == "A") return data::camera_set(s, kind);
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
  // --dataset / kitti-bev (the bev modality)
  std::string dataset = "oxford", sequences = "02,05,06";
  mssplace::BevTrainConfig bev{};
  long chunk = -1, checkpoint_every = 0;  // -1: by modality (docs/distributed.md, memory model)
  int prefetch = 1;
};

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string c; std::getline(ss, c, ',');)
    if (!c.empty()) out.push_back(c);
  return out;
}

// kitti-bev: the bev recipe (BevTrainConfig's defaults unless a flag was given).
void run_bev(const Args& a, const CLI::App& app, mssplace::Collective* comm) {
  using namespace mssplace;
  MSSPLACE_CHECK(!app.count("--modality") || a.modality == "bev" || a.modality == "bev-netvlad", ValueError,
                 "train --dataset ", a.dataset, " trains the bev modality, not --modality ", a.modality);
  if (a.threads > 0) set_num_threads(a.threads);
  BevTrainConfig c = a.bev;
  if (a.modality == "bev-netvlad") c.head = "netvlad";
  c.root = a.data;
  c.dataset = a.dataset;
  c.sequences = split_list(a.sequences);
  c.out_dir = a.out;
  c.progress = !a.quiet && (!comm || comm->rank() == 0);
  TerminalProgress bar;
  c.progress_sink = &bar;
  c.seed = a.seed;
  c.use_augment = !a.no_augment;
  c.dynamic_batch = !a.fixed;
  c.max_batches_per_epoch = a.max_batches;
  if (app.count("--epochs")) c.epochs = a.epochs;
  if (app.count("--milestones")) c.milestones = a.milestones;
  if (app.count("--lr")) c.lr = a.lr;
  if (app.count("--weight-decay")) c.weight_decay = a.wd;
  if (app.count("--batch-size")) c.batch_size = a.batch;
  if (app.count("--batch-limit")) c.batch_limit = a.limit;
  c.resume = a.resume;
  c.chunk = a.chunk >= 0 ? a.chunk : 0;  // bev frames are small: one pass unless --chunk
  c.checkpoint_every = a.checkpoint_every;
  if (app.count("--prefetch")) c.prefetch = a.prefetch;
  c.collective = comm;
  auto r = train_bev(c);
  if (comm && comm->rank() != 0) return;
  std::printf("trained bev on %s (%d epochs): best held-out Recall@1 %.4f; weights %s\n", a.sequences.c_str(), r.epochs,
              r.best_val_recall_at_1, r.best_weights.c_str());
}

void train(const Args& a, const CLI::App& app, mssplace::Collective* comm) {
  using namespace mssplace;
  if (a.dataset == "kitti-bev" || a.dataset == "kitti") {  // kitti: raw scans rasterised to BEV images first
    return run_bev(a, app, comm);
  }
  MSSPLACE_CHECK(a.dataset == "oxford" || a.dataset == "nclt", ValueError, "train --dataset ", a.dataset,
                 ": unknown dataset (expected oxford, nclt, kitti or kitti-bev)");
  if (a.threads > 0) set_num_threads(a.threads);
  UnimodalConfig c;
  c.modality = a.modality;
  c.root = a.data;
  c.cameras = parse_cameras(a.cameras, a.dataset == "nclt" ? data::DatasetKind::nclt : data::DatasetKind::oxford);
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
  c.dataset = a.dataset;
  // the task's default: memory per sample (lidar 16, image/semantic 128, text 0; docs/distributed.md)
  c.chunk = a.chunk >= 0 ? a.chunk
                         : with_task(BuiltinTasks{}, a.modality, []<class Tk>(std::type_identity<Tk>) { return Tk::default_chunk; });
  c.checkpoint_every = a.checkpoint_every;
  c.prefetch = a.prefetch;
  c.collective = comm;
  c.progress = c.progress && (!comm || comm->rank() == 0);
  TerminalProgress bar;
  c.progress_sink = &bar;
  auto r = train_unimodal(c);
  if (comm && comm->rank() != 0) return;
  std::printf("trained %s (%d epochs): best validation AR@1 %.4f; weights %s\n", a.modality.c_str(), r.epochs,
              r.best_val_ar_at_1, r.best_weights.c_str());
}

// Under mpirun (Open MPI sets OMPI_COMM_WORLD_SIZE) each process is a rank of
// one data-parallel run; an error on any rank is printed with the rank and ends
// every rank (MPI_Abort), so no rank waits in a collective forever.
void run(const Args& a, const CLI::App& app) {
#ifdef MSSPLACE_HAS_MPI
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK")) {
    static int argc = 0;
    static char** argv = nullptr;
    mssplace::MpiSession session(&argc, &argv);
    mssplace::MpiCollective comm;
    if (comm.size() > 1) {
      try {
        train(a, app, &comm);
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
  train(a, app, nullptr);
}

mssplace::cli::Register reg{{"train", "Train one branch (lidar, image, semantic, text) with the MSSPlace recipe",
                             [](CLI::App& app) {
                               auto a = std::make_shared<Args>();
                               app.add_option("--data,-d", a->data, "dataset root (train.csv, test.csv, tracks)")->required();
                               const std::vector<std::string> modalities = mssplace::task_names(mssplace::BuiltinTasks{});
                               std::string help;
                               for (const auto& n : mssplace::task_names(mssplace::BuiltinTasks{}, false))
                                 help += (help.empty() ? "" : " | ") + n;
                               app.add_option("--modality,-m", a->modality, help + " (bev: with --dataset kitti-bev or kitti)")
                                   ->check(CLI::IsMember(modalities));
                               app.add_option("--cameras", a->cameras, "camera set F, F+B, L+R, A or a comma list of names")
                                   ->capture_default_str();
                               app.add_option("--epochs", a->epochs, "epochs (kitti-bev, kitti: 30 unless given)")->capture_default_str();
                               app.add_option("--milestones", a->milestones, "MultiStepLR milestones (lr x0.1 after each; kitti-bev, kitti: 20 unless given)")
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
                               app.add_option("--dataset", a->dataset, "oxford | nclt | kitti | kitti-bev")
                                   ->check(CLI::IsMember({"oxford", "nclt", "kitti", "kitti-bev"}))->capture_default_str();
                               app.add_option("--sequences", a->sequences, "kitti-bev, kitti: training sequences (comma list)")
                                   ->capture_default_str();
                               auto& b = a->bev;
                               app.add_option("--head", b.head, "bev: gem | netvlad")->check(CLI::IsMember({"gem", "netvlad"}))->capture_default_str();
                               app.add_option("--pool", b.input.pool, "bev: average pool x pool pixel blocks first")->capture_default_str();
                               app.add_option("--polar-rings", b.input.polar_rings, "bev: polar input rings (0 = Cartesian, then --pool)")->capture_default_str();
                               app.add_option("--polar-sectors", b.input.polar_sectors, "bev: polar input sectors")->capture_default_str();
                               app.add_option("--rotations", b.input.rotations,
                                              "bev: run the trunk over 1, 2 or 4 turns of the (Cartesian) input and keep the maximum")
                                   ->check(CLI::IsMember({1, 2, 4}))->capture_default_str();
                               app.add_option("--polar-wrap", b.input.polar_wrap,
                                              "bev: polar sectors wrapped around each side of the trunk's input, so it sees the sectors as a circle "
                                              "(a multiple of 16; 0 = none; -1 = a quarter of the sectors in multiples of 16: 32 of 128, 0 for Cartesian input)")
                                   ->check(CLI::Validator(
                                       [](std::string& v) {
                                         char* end = nullptr;
                                         const long k = std::strtol(v.c_str(), &end, 10);
                                         return end != v.c_str() && *end == 0 && k >= -1 ? std::string() : "must be -1 or a number of sectors >= 0";
                                       },
                                       "-1 | SECTORS"))
                                   ->capture_default_str();
                               app.add_option("--rotation", b.augment.rotation_deg, "bev: random rotation +- degrees")->capture_default_str();
                               app.add_option("--shift", b.augment.shift_px, "bev: random shift +- pixels")->capture_default_str();
                               app.add_option("--point-dropout", b.augment.dropout, "bev: probability of dropping a point (pixel)")->capture_default_str();
                               app.add_option("--frame-stride", b.frame_stride, "bev: train on every k-th frame")->capture_default_str();
                               app.add_option("--val-stride", b.val_stride, "bev: validate on every k-th held-out frame")->capture_default_str();
                               app.add_option("--holdout-block", b.holdout_block,
                                              "bev: hold out only every other block of N protocol-query frames per sequence, "
                                              "the rest train (0 = hold out the whole query range)")
                                   ->check(CLI::NonNegativeNumber)->capture_default_str();
                               app.add_option("--validate-every", b.validate_every, "bev: validate every k epochs")->capture_default_str();
                               app.add_option("--chunk", a->chunk,
                                              "multi-stage step when a batch (or a rank's slice) exceeds this many samples; "
                                              "bounds memory (0 = never; default: lidar 16, image/semantic 128, text 0)");
                               app.add_option("--checkpoint-every", a->checkpoint_every,
                                              "also checkpoint OUT/last every STEPS batches, for --resume mid-epoch (0 = epoch ends only)")
                                   ->capture_default_str();
                               app.add_option("--prefetch", a->prefetch,
                                              "batches loaded ahead on a background thread while the step runs (0 = none)")
                                   ->check(CLI::Range(0, 64))
                                   ->capture_default_str();
                               auto* self = &app;
                               app.callback([a, self] { run(*a, *self); });
                             }}};

}  // namespace
