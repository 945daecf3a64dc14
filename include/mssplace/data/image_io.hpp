#pragma once
// PNG (and JPEG/BMP) input and deterministic PNG output through stb
// (Debian libstb-dev), plus the MSSPlace input conversions of reference §2.4 / §3:
//   image: uint8 RGB HWC -> (x/255 - mean)/std with ImageNet mean/std -> float32 CHW [3, H, W]
//   mask:  uint8 class ids -> id / 255 -> float32 [1, H, W]
// stb is compiled into each translation unit with static linkage (STB_*_STATIC),
// so this header needs no separate .cpp and cannot clash between TUs.
// Colour order: PNG stores RGB and stb returns it as stored. OpenCV-based
// pipelines read BGR and convert to RGB, which gives the same RGB result, so
// ColorOrder::rgb is right for ordinary files; ColorOrder::bgr is for files whose
// channels were written in BGR order (e.g. raw OpenCV buffers saved without
// conversion): it swaps channels 0 and 2 on load.
#include <cstdint>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/io/atomic_file.hpp"

#include "mssplace/io/stb.hpp"

namespace mssplace::data {

/// An 8-bit image, rows top to bottom, channels interleaved (HWC).
struct Image8 {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;

  Image8() = default;
  Image8(int w, int h, int c) : width(w), height(h), channels(c), pixels(static_cast<std::size_t>(w) * h * c, 0) {}
  std::uint8_t& at(int y, int x, int c = 0) {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
  std::uint8_t at(int y, int x, int c = 0) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

enum class ColorOrder { rgb, bgr };

/// What a reader requires of an image file; 0 means "any".
struct ImageSpec {
  int channels = 0;  ///< 3 for camera images, 1 for masks; other counts are an error (never converted)
  int width = 0, height = 0;
};

/// Decodes an encoded image held in memory. `path` is only used in messages.
inline Image8 decode_image(const std::string& bytes, const std::string& path, ImageSpec spec = {},
                           ColorOrder order = ColorOrder::rgb) {
  MSSPLACE_CHECK(!bytes.empty(), IoError, path, ": empty image file");
  const auto* buf = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int len = static_cast<int>(bytes.size());
  int w = 0, h = 0, c = 0;
  MSSPLACE_CHECK(stbi_info_from_memory(buf, len, &w, &h, &c), IoError, path,
                 ": unreadable image (", stbi_failure_reason(), ")");
  MSSPLACE_CHECK(!stbi_is_16_bit_from_memory(buf, len), IoError, path, ": 16-bit image, expected 8-bit");
  if (spec.channels) {
    // A grey+alpha or RGBA file is accepted only by dropping alpha; anything else is a wrong kind of file.
    const bool ok = c == spec.channels || (spec.channels == 3 && c == 4) || (spec.channels == 1 && c == 2);
    MSSPLACE_CHECK(ok, IoError, path, ": image has ", c, " channels, expected ", spec.channels);
  }
  MSSPLACE_CHECK((spec.width == 0 || w == spec.width) && (spec.height == 0 || h == spec.height), IoError, path,
                 ": image is ", w, "x", h, " (WxH), expected ", spec.width, "x", spec.height);
  const int want = spec.channels ? spec.channels : c;
  int w2, h2, c2;
  stbi_uc* px = stbi_load_from_memory(buf, len, &w2, &h2, &c2, want);
  MSSPLACE_CHECK(px, IoError, path, ": cannot decode image (", stbi_failure_reason(), ")");
  Image8 img(w2, h2, want);
  std::copy(px, px + img.pixels.size(), img.pixels.begin());
  stbi_image_free(px);
  if (order == ColorOrder::bgr && want >= 3)
    for (std::size_t i = 0; i < img.pixels.size(); i += static_cast<std::size_t>(want))
      std::swap(img.pixels[i], img.pixels[i + 2]);
  return img;
}

/// Reads an image file; IoError naming the path when missing, unreadable or not matching spec.
inline Image8 read_image(const std::string& path, ImageSpec spec = {}, ColorOrder order = ColorOrder::rgb) {
  return decode_image(io::read_file(path), path, spec, order);
}

/// PNG bytes of an image. Deterministic: the same pixels always give the same bytes.
inline std::string encode_png(const Image8& img) {
  MSSPLACE_CHECK(img.width > 0 && img.height > 0 && img.channels >= 1 && img.channels <= 4 &&
                     img.pixels.size() == static_cast<std::size_t>(img.width) * img.height * img.channels,
                 ValueError, "encode_png: bad image ", img.width, "x", img.height, "x", img.channels);
  int len = 0;
  unsigned char* png = stbi_write_png_to_mem(img.pixels.data(), img.width * img.channels, img.width, img.height,
                                             img.channels, &len);
  MSSPLACE_CHECK(png, IoError, "encode_png: stb failed");
  std::string out(reinterpret_cast<const char*>(png), static_cast<std::size_t>(len));
  STBIW_FREE(png);
  return out;
}

inline void write_png(const std::string& path, const Image8& img) { io::write_file_atomic(path, encode_png(img)); }

inline constexpr float imagenet_mean[3] = {0.485f, 0.456f, 0.406f};
inline constexpr float imagenet_std[3] = {0.229f, 0.224f, 0.225f};

/// uint8 RGB HWC -> float32 [3, H, W], (x/255 - mean)/std (reference §2.4).
inline Tensor<float> image_to_tensor(const Image8& img) {
  MSSPLACE_CHECK(img.channels == 3, ShapeError, "image_to_tensor: image has ", img.channels, " channels, expected 3");
  const index_t H = img.height, W = img.width, HW = H * W;
  auto t = Tensor<float>::empty({3, H, W});
  float* d = t.data();
  for (int c = 0; c < 3; ++c) {
    const float s = 1.0f / (255.0f * imagenet_std[c]), m = imagenet_mean[c] / imagenet_std[c];
    for (index_t i = 0; i < HW; ++i) d[c * HW + i] = static_cast<float>(img.pixels[static_cast<std::size_t>(i * 3 + c)]) * s - m;
  }
  return t;
}

/// uint8 class ids [H, W] -> float32 [1, H, W] = id / 255 (reference §3).
inline Tensor<float> mask_to_tensor(const Image8& img) {
  MSSPLACE_CHECK(img.channels == 1, ShapeError, "mask_to_tensor: mask has ", img.channels, " channels, expected 1");
  auto t = Tensor<float>::empty({1, img.height, img.width});
  for (std::size_t i = 0; i < img.pixels.size(); ++i) t[static_cast<index_t>(i)] = img.pixels[i] / 255.0f;
  return t;
}

}  // namespace mssplace::data
