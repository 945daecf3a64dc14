// train/checkpoint.hpp: the stale temporaries a writer killed mid-write leaves
// (NAME.tmp.PID.SEQ) are removed when their process is gone, and only those.
#include <doctest/doctest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <mssplace/train/checkpoint.hpp>

namespace fs = std::filesystem;

TEST_SUITE("train") {
  TEST_CASE("remove_stale_temporaries: removes a dead writer's temporaries, keeps a live one's and every other file") {
    const fs::path dir = fs::temp_directory_path() / ("mssplace_stale_tmp_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    // PID 4194305 is above Linux's pid_max limit (2^22), so no process has it
    const std::string dead = "last.train.safetensors.tmp.4194305.0", live = "log.jsonl.tmp." + std::to_string(::getpid()) + ".3";
    for (const std::string& n : {dead, live, std::string("last.train.safetensors"), std::string("notes.tmp.x.1"),
                                std::string("best.safetensors.tmp.4194305")})
      std::ofstream(dir / n) << "x";
    CHECK(mssplace::remove_stale_temporaries(dir.string()) == 1);
    CHECK_FALSE(fs::exists(dir / dead));
    CHECK(fs::exists(dir / live));  // a process still writing (here: this test)
    CHECK(fs::exists(dir / "last.train.safetensors"));
    CHECK(fs::exists(dir / "notes.tmp.x.1"));                  // not the atomic writer's pattern
    CHECK(fs::exists(dir / "best.safetensors.tmp.4194305"));   // no sequence number: not ours either
    CHECK(mssplace::remove_stale_temporaries((dir / "missing").string()) == 0);
    fs::remove_all(dir);
  }
}
