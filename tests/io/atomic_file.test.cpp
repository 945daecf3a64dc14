// Crash-safe outputs (docs/reliability.md): a write that fails part-way -- a full
// disk, a file-size limit -- throws an IoError naming the file and leaves the
// previous file intact under the final name, with no temporary left behind.
#include <doctest/doctest.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <functional>
#include <mssplace/io/atomic_file.hpp>
#include <mssplace/io/safetensors.hpp>
#include <string>

using namespace mssplace;
namespace fs = std::filesystem;

namespace {
struct Scratch {
  fs::path dir = fs::temp_directory_path() / ("mssplace_atomic_" + std::to_string(::getpid()));
  Scratch() { fs::create_directories(dir); }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  return "no error";
}
int files_in(const fs::path& d) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(d)) n += e.is_regular_file();
  return n;
}
}  // namespace

TEST_SUITE("io") {
  TEST_CASE("atomic write: an injected full disk at every point keeps the previous file, leaves no temporary") {
    Scratch s;
    const std::string path = (s.dir / "weights.safetensors").string();
    io::SafeTensors v1;
    v1.put<float>("w", Shape{64}, std::vector<float>(64, 1.0f));
    v1.save(path);
    const std::string before = io::read_file(path);
    io::SafeTensors v2;
    v2.put<float>("w", Shape{512}, std::vector<float>(512, 2.0f));
    const std::size_t size = v2.serialize().size();
    for (std::int64_t budget : {std::int64_t{0}, std::int64_t{1}, std::int64_t{100}, static_cast<std::int64_t>(size) - 1}) {
      io::WriteFaultScope fault(budget);
      const std::string e = error_of([&] { v2.save(path); });
      CHECK(e.find(path + ": write failed: No space left on device (the previous file, if any, is unchanged)") == 0);
      CHECK(io::write_faults().failures >= 1);
      CHECK(io::read_file(path) == before);
      CHECK(files_in(s.dir) == 1);
    }
    {
      io::WriteFaultScope fault(static_cast<std::int64_t>(size), EIO);  // exactly enough
      v2.save(path);
    }
    CHECK(io::SafeTensors::load(path).at("w").numel() == 512);
    CHECK(io::write_faults().budget == -1);  // the scope disarmed the hook
  }

  TEST_CASE("atomic write: a file-size limit (RLIMIT_FSIZE, EFBIG) is a clear error, the old file stays") {
    Scratch s;
    const std::string path = (s.dir / "out.json").string();
    io::write_file_atomic(path, "{\"old\": 1}\n");
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {  // child: limit the file size to 4 KiB, ignore SIGXFSZ so write() returns EFBIG
      std::signal(SIGXFSZ, SIG_IGN);
      rlimit lim{4096, 4096};
      ::setrlimit(RLIMIT_FSIZE, &lim);
      const std::string e = error_of([&] { io::write_file_atomic(path, std::string(100000, 'x')); });
      ::_exit(e.find(path + ": write failed: File too large") == 0 ? 0 : 1);
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    CHECK((WIFEXITED(st) && WEXITSTATUS(st) == 0));
    CHECK(io::read_file(path) == "{\"old\": 1}\n");
    CHECK(files_in(s.dir) == 1);
  }

  TEST_CASE("atomic write: a real full file system (64 KiB tmpfs, when this process may mount one)") {
    Scratch s;
    const fs::path mnt = s.dir / "mnt";
    fs::create_directories(mnt);
    if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=64k") != 0) {
      MESSAGE("skipped: cannot mount a tmpfs here (not root or no CAP_SYS_ADMIN); the injected-fault cases cover it");
      return;
    }
    const std::string path = (mnt / "ckpt.safetensors").string();
    io::write_file_atomic(path, std::string(20000, 'a'));
    const std::string e = error_of([&] { io::write_file_atomic(path, std::string(200000, 'b')); });
    CHECK(e.find(path + ": write failed: No space left on device") == 0);
    CHECK(io::read_file(path) == std::string(20000, 'a'));
    CHECK(files_in(mnt) == 1);
    io::write_file_atomic(path, std::string(30000, 'c'));  // space was given back
    CHECK(io::read_file(path).size() == 30000);
    ::umount(mnt.c_str());
  }

  TEST_CASE("limits: read_file refuses files above max_file_bytes before reading them") {
    CHECK(io::max_file_bytes == std::uint64_t{16} << 30);
    Scratch s;
    const fs::path p = s.dir / "sparse.bin";
    { std::FILE* f = std::fopen(p.c_str(), "wb"); REQUIRE(f); std::fclose(f); }
    fs::resize_file(p, io::max_file_bytes + 1);  // a sparse file: no disk space used
    CHECK(error_of([&] { (void)io::read_file(p.string()); }).find("above the 17179869184-byte limit") != std::string::npos);
  }
}
