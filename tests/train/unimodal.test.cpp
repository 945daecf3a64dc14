// The unimodal recipe (app/mssplace_app/recipes/unimodal.hpp): a short run on the
// `tiny` synthetic world lifts the test AR@1 well above chance.
#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace_app/recipes/unimodal.hpp>
#include <mssplace_app/synth/generate.hpp>

#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("train") {
  TEST_CASE("train_unimodal on the tiny synthetic world: text AR@1 rises well above chance" * doctest::timeout(600)) {
    const auto dir = std::filesystem::temp_directory_path() / "mssplace_unimodal_test";
    std::filesystem::remove_all(dir);
    synth::generate_dataset((dir / "world").string(), synth::preset_config("tiny"), 3, true);
    UnimodalConfig c;
    c.modality = "text";
    c.root = (dir / "world").string();
    c.cameras = data::camera_set("A", data::DatasetKind::oxford);
    c.epochs = 6;
    c.milestones = {5};
    c.out_dir = (dir / "out").string();
    c.progress = false;
    auto r = train_unimodal(c);
    const auto test = data::open_oxford(c.root, dataset_options(c, "test"), 0);
    const double chance = 1.0 / static_cast<double>(test.size());
    MESSAGE("text branch on the tiny world: best test AR@1 " << r.best_val_ar_at_1 << " after " << r.epochs
                                                              << " epochs (chance about " << chance << ")");
    CHECK(r.epochs == 6);
    CHECK(r.best_val_ar_at_1 > 10 * chance);
    CHECK(std::filesystem::exists(dir / "out" / "best.safetensors"));
    CHECK(std::filesystem::exists(dir / "out" / "tfidf.safetensors"));
    CHECK(std::filesystem::exists(dir / "out" / "log.jsonl"));
    // the saved best weights load strictly into a fresh branch
    Rng rng(9);
    TextTask fresh(c.task_settings(), rng);
    io::load_state_dict(fresh.model, r.best_weights);
    std::filesystem::remove_all(dir);
  }
}
