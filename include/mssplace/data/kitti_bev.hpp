#pragma once
// KITTI odometry as BEVPlace's bird's-eye-view images (zjuluolun/BEVPlace data/KITTI):
//   <root>/<seq>/imgs/NNNNNN.png   8-bit grey point-density image per scan, frame order (151 x 151)
//   <root>/<seq>/pose.txt          one 3x4 row-major pose per frame, LiDAR frame of the first scan
// The place position is (column 3, column 7) = (x, y) in metres, as BEVPlace's dataset.py reads it
// (northing = x, easting = y in mssplace's Position terms).
// open_kitti_bev checks the whole layout up front (every image file present, one pose line per
// image, no extra images), so a bad sequence fails before any training; load_all decodes every
// image (checked against the expected size and one channel) into memory: 4,661 frames of 151 x 151
// are 106 MB, and training then never touches the disk.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/data/image_io.hpp"
#include "mssplace/data/kitti.hpp"

namespace mssplace::data {

/// BEVPlace's pose.txt text: one 3x4 row-major pose per frame (12 numbers a line; one
/// trailing empty line allowed); the place position is (column 3, column 7) = (x, y) in metres.
/// `path` names the file in messages.
inline std::vector<Position> parse_bevplace_poses(const std::string& text, const std::string& path) {
  std::vector<Position> out;
  const auto lines = detail::lines_of_text(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto v = detail::parse_numbers(lines[i], path, i + 1);
    if (v.empty()) {
      MSSPLACE_CHECK(i + 1 == lines.size(), IoError, path, ": line ", i + 1, " is empty (one pose per frame)");
      continue;
    }
    MSSPLACE_CHECK(v.size() == 12, IoError, path, ": line ", i + 1, " has ", v.size(), " numbers, expected 12");
    out.push_back(Position{v[3], v[7]});
  }
  MSSPLACE_CHECK(!out.empty(), IoError, path, ": no poses");
  return out;
}

struct KittiBevOptions {
  int width = 151, height = 151;  ///< expected image size (0 = any, but every image of a sequence must agree)
};

class KittiBevSequence {
 public:
  KittiBevSequence(std::string root, std::string sequence, KittiBevOptions o = {})
      : root_(std::move(root)), seq_(std::move(sequence)), opt_(o) {
    namespace fs = std::filesystem;
    dir_ = root_ + "/" + seq_;
    MSSPLACE_CHECK(fs::is_directory(dir_), IoError, dir_, ": no such sequence directory (kitti-bev layout: ",
                   "<root>/<seq>/imgs/NNNNNN.png and <root>/<seq>/pose.txt)");
    const std::string pose_path = dir_ + "/pose.txt";
    MSSPLACE_CHECK(fs::is_regular_file(pose_path), IoError, pose_path, ": missing pose file");
    MSSPLACE_CHECK(fs::is_directory(dir_ + "/imgs"), IoError, dir_, "/imgs: missing image directory");
    pos_ = parse_bevplace_poses(io::read_file(pose_path), pose_path);
    index_t images = 0;
    for (const auto& e : fs::directory_iterator(dir_ + "/imgs"))
      if (e.path().extension() == ".png") ++images;
    for (index_t i = 0; i < size(); ++i)
      MSSPLACE_CHECK(fs::is_regular_file(image_path(i)), IoError, image_path(i), ": missing image (", pose_path,
                     " has ", size(), " poses, so frames 000000..", size() - 1, " are expected)");
    MSSPLACE_CHECK(images == size(), IoError, dir_, "/imgs: ", images, " images but ", pose_path, " has ", size(),
                   " pose lines (one pose per image expected)");
  }

  const std::string& sequence() const { return seq_; }
  const std::string& dir() const { return dir_; }
  index_t size() const { return static_cast<index_t>(pos_.size()); }
  const std::vector<Position>& positions() const { return pos_; }
  std::string image_path(index_t i) const {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(i));
    return dir_ + "/imgs/" + name;
  }
  /// Frame i as an 8-bit grey image (IoError naming the file when it has another size or channel count).
  Image8 load(index_t i) const { return read_image(image_path(i), {.channels = 1, .width = opt_.width, .height = opt_.height}); }
  /// Every frame, decoded in parallel (the first bad file's error is rethrown).
  std::vector<Image8> load_all() const {
    std::vector<Image8> out(static_cast<std::size_t>(size()));
    std::vector<std::string> errors(out.size());
    parallel_for(0, size(), [&](index_t i) {
      try {
        out[static_cast<std::size_t>(i)] = load(i);
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(i)] = e.what();
      }
    }, 16);
    for (const auto& e : errors) MSSPLACE_CHECK(e.empty(), IoError, e);
    if (!opt_.width)
      for (const auto& img : out)
        MSSPLACE_CHECK(img.width == out[0].width && img.height == out[0].height, IoError, dir_,
                       "/imgs: images of different sizes (", out[0].width, "x", out[0].height, " and ", img.width,
                       "x", img.height, ")");
    return out;
  }

 private:
  std::string root_, seq_, dir_;
  KittiBevOptions opt_;
  std::vector<Position> pos_;
};

/// uint8 BEV image [H, W] -> float32 [1, H / pool, W / pool]: the mean of each pool x pool block,
/// divided by 255 (pool = 1: the pixels / 255). A partial last row or column of blocks is dropped.
inline Tensor<float> bev_to_tensor(const Image8& img, int pool = 1) {
  MSSPLACE_CHECK(img.channels == 1, ShapeError, "bev_to_tensor: BEV image has ", img.channels, " channels, expected 1");
  MSSPLACE_CHECK(pool >= 1 && pool <= img.width && pool <= img.height, ValueError, "bev_to_tensor: pool ", pool,
                 " does not fit a ", img.width, "x", img.height, " image");
  const int H = img.height / pool, W = img.width / pool;
  auto t = Tensor<float>::empty({1, H, W});
  const float scale = 1.0f / (255.0f * static_cast<float>(pool * pool));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int acc = 0;
      for (int j = 0; j < pool; ++j)
        for (int i = 0; i < pool; ++i) acc += img.at(y * pool + j, x * pool + i);
      t[static_cast<index_t>(y) * W + x] = static_cast<float>(acc) * scale;
    }
  return t;
}

/// Opens <root>/<sequence> (IoError naming the file and the problem when the layout is broken).
inline KittiBevSequence open_kitti_bev(const std::string& root, const std::string& sequence, KittiBevOptions o = {}) {
  return KittiBevSequence(root, sequence, o);
}

}  // namespace mssplace::data
