#include <doctest/doctest.h>

#include <filesystem>
#include <functional>
#include <mssplace/data/image_io.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::data;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}
Image8 pattern(int w, int h, int c) {
  Image8 img(w, h, c);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>((i * 37 + 11) % 256);
  return img;
}
}  // namespace

TEST_SUITE("data") {
  TEST_CASE("image_io: PNG round trip, RGB and grey, deterministic bytes") {
    for (int c : {1, 3}) {
      Image8 img = pattern(13, 7, c);
      const std::string png = encode_png(img);
      CHECK(png == encode_png(img));
      Image8 back = decode_image(png, "mem.png", {c, 13, 7});
      CHECK(back.width == 13);
      CHECK(back.height == 7);
      CHECK(back.channels == c);
      CHECK(back.pixels == img.pixels);
    }
  }
  TEST_CASE("image_io: ImageNet normalisation to CHW, BGR swap, masks / 255") {
    Image8 img(2, 1, 3);
    img.pixels = {255, 0, 128, 10, 20, 30};
    Tensor<float> t = image_to_tensor(img);
    CHECK(t.shape() == Shape{3, 1, 2});
    CHECK(t.at(0, 0, 0) == doctest::Approx((1.0 - 0.485) / 0.229));
    CHECK(t.at(1, 0, 0) == doctest::Approx((0.0 - 0.456) / 0.224));
    CHECK(t.at(2, 0, 1) == doctest::Approx((30 / 255.0 - 0.406) / 0.225));
    Image8 bgr = decode_image(encode_png(img), "m.png", {3}, ColorOrder::bgr);
    CHECK(bgr.pixels == std::vector<std::uint8_t>{128, 0, 255, 30, 20, 10});
    Image8 m(3, 1, 1);
    m.pixels = {0, 17, 55};
    Tensor<float> mt = mask_to_tensor(m);
    CHECK(mt.shape() == Shape{1, 1, 3});
    CHECK(mt[1] == doctest::Approx(17 / 255.0));
    CHECK(mt[2] == doctest::Approx(55 / 255.0));
  }
  TEST_CASE("image_io: bad images are errors naming the path") {
    const auto dir = std::filesystem::temp_directory_path() / ("mssplace_img_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string p = (dir / "x.png").string();
    write_png(p, pattern(8, 4, 3));
    CHECK(read_image(p, {3, 8, 4}).pixels == pattern(8, 4, 3).pixels);
    CHECK(error_of([&] { read_image(p, {3, 16, 4}); }).find(p + ": image is 8x4 (WxH), expected 16x4") != std::string::npos);
    CHECK(error_of([&] { read_image(p, {1}); }).find(p + ": image has 3 channels, expected 1") != std::string::npos);
    io::write_file_atomic(p, "not a png at all");
    CHECK(error_of([&] { read_image(p); }).find(p + ": unreadable image") != std::string::npos);
    io::write_file_atomic(p, "");
    CHECK(error_of([&] { read_image(p); }).find(p + ": empty image file") != std::string::npos);
    CHECK(error_of([&] { read_image((dir / "missing.png").string()); }).find("missing.png: cannot open") != std::string::npos);
    std::filesystem::remove_all(dir);
  }

  TEST_CASE("bad data and limits: zero-size, oversized and corrupt images are rejected before decoding") {
    // A PNG whose IHDR claims W x H (the rest of the file is one valid pixel row of the real image).
    auto with_size = [](std::uint32_t w, std::uint32_t h) {
      std::string png = encode_png(pattern(1, 1, 3));
      for (int i = 0; i < 4; ++i) {
        png[static_cast<std::size_t>(16 + i)] = static_cast<char>((w >> (24 - 8 * i)) & 0xff);
        png[static_cast<std::size_t>(20 + i)] = static_cast<char>((h >> (24 - 8 * i)) & 0xff);
      }
      return png;
    };
    CHECK(error_of([&] { decode_image(with_size(0, 5), "zero.png"); }).find("zero.png: ") == 0);
    CHECK(error_of([&] { decode_image(with_size(100000, 100000), "huge.png"); }).find("huge.png: ") == 0);
    const std::string big = error_of([&] { decode_image(with_size(4000, 4000), "big.png"); });
    CHECK(big.find("big.png: PNG claims 4000x4000x3 pixels but holds only") != std::string::npos);
    CHECK(max_image_side == 32768);
    // a PNG chunk longer than the file (stb would allocate the claimed length)
    std::string chunk = encode_png(pattern(2, 2, 3));
    chunk[33] = '\x7f';  // the first chunk after IHDR: length 0x7fxxxxxx
    CHECK(error_of([&] { decode_image(chunk, "chunk.png"); }).find("chunk.png: corrupt PNG (chunk") != std::string::npos);
    // JPEG: a Huffman table with more than 256 codes (stb 2.27 overflows its tables)
    const std::string dht = std::string("\xFF\xD8\xFF\xC4\x00\x13\x00", 7) + std::string(16, '\x20') + "\xFF\xD9";
    CHECK(error_of([&] { decode_image(dht, "dht.jpg"); }).find("dht.jpg: corrupt JPEG") != std::string::npos);
    // every input that crashed stb under the fuzzer is rejected with an error naming the file
    const std::string corpus = std::string(MSSPLACE_SOURCE_DIR) + "/tests/fuzz/corpus/fuzz_image";
    int crashers = 0;
    for (const auto& e : std::filesystem::directory_iterator(corpus)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("crash-", 0) != 0 && name.rfind("oom-", 0) != 0) continue;
      ++crashers;
      const std::string b = io::read_file(e.path().string()).substr(1);  // byte 0 is the harness's selector
      CHECK(error_of([&] { decode_image(b, name); }).find(name + ": ") == 0);
    }
    CHECK(crashers >= 4);
  }
}
