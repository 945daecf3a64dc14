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
}
