#pragma once
// Atomic file writes: write to a temporary file in the same folder, fsync it,
// then rename over the destination. A reader (or a run killed mid-write) sees
// either the old file or the complete new one, never a torn file.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

#include "mssplace/core/error.hpp"

namespace mssplace::io {

inline void write_file_atomic(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  MSSPLACE_CHECK(fd >= 0, IoError, path, ": cannot create temporary file ", tmp, ": ", std::strerror(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      fail<IoError>(path, ": write failed: ", std::strerror(e));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail<IoError>(path, ": fsync/close failed: ", std::strerror(e));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    fail<IoError>(path, ": rename from ", tmp, " failed: ", std::strerror(e));
  }
}

/// Whole file as bytes; IoError naming the path when it cannot be read.
inline std::string read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  MSSPLACE_CHECK(f, IoError, path, ": cannot open: ", std::strerror(errno));
  std::string data;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) data.append(buf, n);
  const bool err = std::ferror(f);
  std::fclose(f);
  MSSPLACE_CHECK(!err, IoError, path, ": read error");
  return data;
}

}  // namespace mssplace::io
