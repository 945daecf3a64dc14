#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/io/atomic_file.hpp>
#include <mssplace_app/viz/plot.hpp>

using namespace mssplace;
using namespace mssplace::viz;

TEST_SUITE("viz") {
  TEST_CASE("Image primitives and text") {
    Image img(40, 30);
    CHECK(img.at(0, 0).r == 255);
    img.line(0, 0, 39, 29, {255, 0, 0});
    CHECK(img.at(0, 0).g == 0);
    CHECK(img.at(39, 29).r == 255);
    CHECK(img.at(39, 29).g == 0);
    Image t(60, 20);
    t.text(1, 1, "AR@1", {0, 0, 0}, 1);
    int dark = 0;
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 60; ++x) dark += t.at(x, y).r == 0;
    CHECK(dark > 10);
    CHECK(Image::text_width("AR@1", 2) > Image::text_width("A", 2));
    CHECK_THROWS_AS(Image(0, 10), ValueError);
  }
  TEST_CASE("line plot: PNG bytes, several series, bad input") {
    Series a{"model A", {}, {}}, b{"model B", {}, {}};
    for (int n = 1; n <= 25; ++n) {
      a.x.push_back(n);
      a.y.push_back(90 + 10 * (1 - std::exp(-n / 3.0)));
      b.x.push_back(n);
      b.y.push_back(80 + 15 * (1 - std::exp(-n / 5.0)));
    }
    auto img = line_plot({a, b}, {.title = "AR@N", .x_label = "N", .y_label = "AR@N (%)"});
    const auto png = img.png();
    REQUIRE(png.size() > 8);
    CHECK(png.substr(1, 3) == "PNG");
    const auto path = (std::filesystem::temp_directory_path() / ("mssplace_plot_" + std::to_string(::getpid()) + ".png")).string();
    save_line_plot(path, {a, b});
    CHECK(io::read_file(path).substr(1, 3) == "PNG");
    std::filesystem::remove(path);
    CHECK_THROWS_AS(line_plot({}), ValueError);
    CHECK_THROWS_AS(line_plot({Series{"x", {1, 2}, {1}}}), ValueError);
    CHECK_THROWS_AS(line_plot({Series{"x", {NAN}, {NAN}}}), ValueError);
    CHECK(viz::detail::nice_step(10) == 2);
    CHECK(viz::detail::nice_step(0.3) == doctest::Approx(0.05));
  }
}
