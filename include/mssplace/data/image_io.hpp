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

/// Limits on the dimensions an image file may claim (docs/reliability.md), checked
/// before stb allocates anything: a few bytes can otherwise ask for gigabytes.
inline constexpr int max_image_side = 1 << 15;                 // pixels per row or column
inline constexpr std::int64_t max_image_pixels = std::int64_t{1} << 26;  // 64 Mpx
/// deflate expands at most ~1032:1, so a PNG cannot hold more raw scanline bytes than this per file byte.
inline constexpr std::int64_t max_png_expansion = 1032;

namespace detail {
/// For JPEG input (other bytes pass through): marker segments must lie inside the file and every Huffman table (DHT)
/// may hold at most 256 codes and a scan may only use tables defined before it.
/// stb_image 2.27 (Debian's) trusts the counts and writes past its 257-entry
/// tables, and decodes with never-defined (uninitialised) tables (both found by
/// tests/fuzz/fuzz_image.cpp), so the segments are checked before stb sees the bytes.
inline void check_jpeg_segments(const std::string& b, const std::string& path) {
  const auto at = [&](std::size_t k) { return static_cast<unsigned>(static_cast<unsigned char>(b[k])); };
  const std::size_t n = b.size();
  std::size_t i = 0;
  while (i < n && at(i) == 0xFF) ++i;  // stb, like libjpeg, skips fill bytes before SOI
  if (i == 0 || i >= n || at(i) != 0xD8) return;  // not a JPEG
  ++i;
  bool defined[2][4] = {};  // [DC, AC][table id]: stb leaves undefined tables uninitialised
  bool progressive = false;
  while (i + 1 < n) {
    if (at(i) != 0xFF) {  // entropy-coded data between markers
      ++i;
      continue;
    }
    const unsigned m = at(i + 1);
    if (m == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (m == 0x00 || m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {  // stuffed 0xFF, TEM, RSTn: no length
      i += 2;
      continue;
    }
    if (m == 0xD9) return;  // EOI
    MSSPLACE_CHECK(i + 3 < n, IoError, path, ": truncated JPEG (marker 0x", std::hex, m, std::dec, " at byte ", i, ")");
    const std::size_t len = (at(i + 2) << 8) | at(i + 3), end = i + 2 + len;
    MSSPLACE_CHECK(len >= 2 && end <= n, IoError, path, ": corrupt JPEG (segment at byte ", i,
                   " runs past the end of the file)");
    if (m == 0xC4) {  // DHT: one or more tables of 1 + 16 + sum(counts) bytes
      std::size_t p = i + 4;
      while (p < end) {
        MSSPLACE_CHECK(p + 17 <= end && (at(p) >> 4) <= 1 && (at(p) & 15) <= 3, IoError, path,
                       ": corrupt JPEG (bad Huffman table header at byte ", p, ")");
        std::size_t codes = 0;
        for (std::size_t k = 1; k <= 16; ++k) codes += at(p + k);
        MSSPLACE_CHECK(codes <= 256 && p + 17 + codes <= end, IoError, path, ": corrupt JPEG (Huffman table at byte ",
                       p, " claims ", codes, " codes)");
        defined[at(p) >> 4][at(p) & 15] = true;
        p += 17 + codes;
      }
    } else if (m == 0xC2) {
      progressive = true;
    } else if (m == 0xDA && len >= 3) {  // SOS: the scan may only use tables defined before it
      const std::size_t ns = at(i + 4), q = i + 5 + 2 * ns;
      MSSPLACE_CHECK(q + 3 <= end, IoError, path, ": corrupt JPEG (truncated scan header at byte ", i, ")");
      const unsigned ss = at(q), ah = at(q + 2) >> 4;
      const bool dc = !progressive || (ss == 0 && ah == 0), ac = !progressive || ss > 0;
      for (std::size_t k = 0; k < ns; ++k) {
        const unsigned t = at(i + 6 + 2 * k);
        MSSPLACE_CHECK((!dc || ((t >> 4) <= 3 && defined[0][t >> 4])) && (!ac || ((t & 15) <= 3 && defined[1][t & 15])), IoError, path,
                       ": corrupt JPEG (scan at byte ", i, " uses an undefined Huffman table)");
      }
    }
    i = end;
  }
}
/// For PNG input: every chunk length must fit inside the file. stb_image 2.27
/// grows its IDAT buffer to the claimed length before reading (a 77-byte file
/// asked for 1.6 GB, found by tests/fuzz/fuzz_image.cpp).
inline void check_png_chunks(const std::string& b, const std::string& path) {
  if (b.size() < 8 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return;
  const auto at = [&](std::size_t k) { return std::uint32_t{static_cast<unsigned char>(b[k])}; };
  std::size_t p = 8;
  while (p + 8 <= b.size()) {
    const std::uint64_t len = (at(p) << 24) | (at(p + 1) << 16) | (at(p + 2) << 8) | at(p + 3);
    MSSPLACE_CHECK(p + 12 + len <= b.size(), IoError, path, ": corrupt PNG (chunk '", b.substr(p + 4, 4), "' at byte ",
                   p, " claims ", len, " bytes, the file has ", b.size());
    if (b.compare(p + 4, 4, "IEND") == 0) return;
    p += 12 + len;
  }
}
}  // namespace detail

/// Decodes an encoded image held in memory. `path` is only used in messages.
inline Image8 decode_image(const std::string& bytes, const std::string& path, ImageSpec spec = {},
                           ColorOrder order = ColorOrder::rgb) {
  MSSPLACE_CHECK(!bytes.empty(), IoError, path, ": empty image file");
  detail::check_jpeg_segments(bytes, path);
  detail::check_png_chunks(bytes, path);
  const auto* buf = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int len = static_cast<int>(bytes.size());
  int w = 0, h = 0, c = 0;
  MSSPLACE_CHECK(stbi_info_from_memory(buf, len, &w, &h, &c), IoError, path,
                 ": unreadable image (", stbi_failure_reason(), ")");
  MSSPLACE_CHECK(!stbi_is_16_bit_from_memory(buf, len), IoError, path, ": 16-bit image, expected 8-bit");
  MSSPLACE_CHECK(w > 0 && h > 0, IoError, path, ": image has zero size (", w, "x", h, ")");
  MSSPLACE_CHECK(w <= max_image_side && h <= max_image_side && std::int64_t{w} * h <= max_image_pixels, IoError, path,
                 ": image claims ", w, "x", h, " pixels, above the limit (", max_image_side, " per side, ",
                 max_image_pixels, " in all)");
  const bool png = bytes.size() >= 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
  MSSPLACE_CHECK(!png || (std::int64_t{w} * c + 1) * h <= max_png_expansion * static_cast<std::int64_t>(bytes.size()),
                 IoError, path, ": PNG claims ", w, "x", h, "x", c, " pixels but holds only ", bytes.size(),
                 " bytes (truncated or corrupt)");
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
