#include <doctest/doctest.h>

#include <mssplace/io/npy.hpp>

#include <cmath>
#include <filesystem>
#include <mssplace/data/nclt.hpp>
#include <mssplace/data/oxford.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::data;
namespace fs = std::filesystem;

namespace {
struct TempDir {
  std::string path;
  explicit TempDir(const std::string& name)
      : path((fs::temp_directory_path() / ("mssplace_" + name + "_" + std::to_string(::getpid()))).string()) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};
void put(const std::string& p, const std::string& bytes) {
  fs::create_directories(fs::path(p).parent_path());
  io::write_file_atomic(p, bytes);
}
Image8 solid(int w, int h, int c, std::uint8_t v) {
  Image8 img(w, h, c);
  std::fill(img.pixels.begin(), img.pixels.end(), v);
  return img;
}
std::string cloud64(int n, double v) { return encode_cloud_f64(std::vector<double>(static_cast<std::size_t>(n) * 3, v)); }

// A two-row Oxford layout (two tracks) with all modalities for two cameras.
void write_oxford(const std::string& root, const std::string& subset) {
  const std::string dir = oxford_cloud_dir(subset);
  std::string csv = ",track,pointcloud,northing,easting,stereo_centre,mono_rear";
  csv += subset == "test" ? ",in_query\n" : "\n";
  for (int r = 0; r < 2; ++r) {
    const std::string track = "run" + std::to_string(r), pc = std::to_string(100 + r), ts = std::to_string(200 + r);
    csv += std::to_string(r) + "," + track + "," + pc + "," + std::to_string(5735000 + r) + ".5,620000.25," + ts + "," + ts;
    csv += subset == "test" ? (r ? ",False\n" : ",True\n") : "\n";
    put(root + "/" + track + "/" + dir + "/" + pc + ".bin", cloud64(4096, 0.5 * (r + 1)));
    for (const char* cam : {"stereo_centre", "mono_rear"}) {
      put(root + "/" + track + "/images_small/" + cam + "/" + ts + ".png", encode_png(solid(8, 4, 3, 100)));
      put(root + "/" + track + "/segmentation_masks_small/" + cam + "/" + ts + ".png", encode_png(solid(8, 4, 1, 17)));
      put(root + "/" + track + "/descriptions/" + cam + ".csv",
          "timestamp,description\n" + ts + ",\"a red building, " + cam + "\"\n");
      std::vector<float> emb{1, 2, 3, static_cast<float>(r)};
      put(root + "/" + track + "/tfidf_pca/" + cam + "/" + ts + ".bin", encode_cloud_f32(emb));
      put(root + "/" + track + "/clip_npy/" + cam + "/" + ts + ".npy",
          mssplace::io::serialize_npy(Tensor<float>::from({1, 4}, emb)));  // [1, D] as torch saves them: squeezed
    }
  }
  put(root + "/" + subset + ".csv", csv);
}
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST_SUITE("data") {
  TEST_CASE("oxford: every modality of a written layout, then the batch") {
    TempDir d("oxford");
    for (const char* subset : {"train", "test"}) write_oxford(d.path, subset);
    PlaceDatasetOptions o;
    o.subset = "test";
    o.cameras = camera_set("F+B", DatasetKind::oxford);
    o.masks = o.texts = true;
    o.text_embeddings = "tfidf_pca";
    PlaceDataset ds = open_oxford(d.path, o);
    REQUIRE(ds.size() == 2);
    CHECK(ds.row(0).in_query);
    CHECK(!ds.row(1).in_query);
    PlaceSample s = ds.get(1);
    CHECK(s.track == "run1");
    CHECK(s.northing == 5735001.5);
    CHECK(s.easting == 620000.25);
    CHECK(s.cloud.shape() == Shape{4096, 3});
    CHECK(s.cloud[7] == 1.0f);
    CHECK(s.images.at("mono_rear").shape() == Shape{3, 4, 8});
    CHECK(s.images.at("stereo_centre")[0] == doctest::Approx((100 / 255.0 - 0.485) / 0.229));
    CHECK(s.masks.at("stereo_centre")[5] == doctest::Approx(17 / 255.0));
    CHECK(s.texts.at("mono_rear") == "a red building, mono_rear");
    CHECK(s.text_embeddings.at("stereo_centre").numel() == 4);
    CHECK(s.text_embeddings.at("stereo_centre")[3] == 1.0f);
    {  // the same embeddings as .npy files ([1, D], squeezed to [D])
      PlaceDatasetOptions on = o;
      on.text_embeddings = "clip_npy";
      on.text_embedding_ext = ".npy";
      PlaceDataset dn = open_oxford(d.path, on);
      CHECK(dn.get(1).text_embeddings.at("mono_rear").to_vector() == std::vector<float>{1, 2, 3, 1});
    }
    PlaceBatch b = collate({ds.get(0), ds.get(1)});
    CHECK(b.images.at("stereo_centre").shape() == Shape{2, 3, 4, 8});
    CHECK(b.masks.at("mono_rear").shape() == Shape{2, 1, 4, 8});
    CHECK(b.text_embeddings.at("mono_rear").shape() == Shape{2, 4});
    CHECK(b.texts.at("mono_rear").size() == 2);
    CHECK(b.clouds.size() == 2);
    CHECK(b.utms.at(1, 0) == 5735001.5);
    CHECK(b.idxs == std::vector<index_t>{0, 1});
    // the train subset reads pointcloud_20m_10overlap
    o.subset = "train";
    PlaceDataset tr = open_oxford(d.path, o);
    CHECK(tr.row(0).cloud_path.find("/run0/pointcloud_20m_10overlap/100.bin") != std::string::npos);
    CHECK(tr.get(0).cloud.shape() == Shape{4096, 3});
  }
  TEST_CASE("oxford: missing files, wrong sizes, bad values: fail, or skip and report") {
    TempDir d("oxford_bad");
    write_oxford(d.path, "train");
    PlaceDatasetOptions o;
    o.cameras = camera_set("F", DatasetKind::oxford);
    fs::remove(d.path + "/run1/images_small/stereo_centre/201.png");
    const std::string e1 = error_of([&] { open_oxford(d.path, o); });
    CHECK(e1.find("run1/images_small/stereo_centre/201.png: missing file") != std::string::npos);
    CHECK(e1.find("train.csv line 3") != std::string::npos);
    o.on_bad = BadSamplePolicy::skip;
    PlaceDataset ds = open_oxford(d.path, o);
    CHECK(ds.size() == 1);
    REQUIRE(ds.bad_samples().size() == 1);
    CHECK(ds.bad_samples()[0].index == 1);
    CHECK(ds.bad_samples()[0].problem.find("201.png: missing file") != std::string::npos);
    // a cloud of the wrong byte size
    put(d.path + "/run0/pointcloud_20m_10overlap/100.bin", std::string(100, '\0'));
    o.on_bad = BadSamplePolicy::fail;
    CHECK(error_of([&] { open_oxford(d.path, o); }).find("100.bin: size 100 bytes is not a positive multiple of 24") !=
          std::string::npos);
    put(d.path + "/run0/pointcloud_20m_10overlap/100.bin", cloud64(1000, 0.1));
    CHECK(error_of([&] { open_oxford(d.path, o); }).find("100.bin: 1000 points, expected 4096") != std::string::npos);
    // NaN: found when the sample is decoded
    std::vector<double> v(4096 * 3, 0.0);
    v[5] = std::nan("");
    put(d.path + "/run0/pointcloud_20m_10overlap/100.bin", encode_cloud_f64(v));
    o.on_bad = BadSamplePolicy::skip;
    PlaceDataset ds2 = open_oxford(d.path, o);
    CHECK(error_of([&] { ds2.get(0); }).find("100.bin: point 1 has a non-finite value") != std::string::npos);
    // wrongly sized image, unknown camera, missing column
    put(d.path + "/run0/pointcloud_20m_10overlap/100.bin", cloud64(4096, 0.1));
    put(d.path + "/run0/images_small/stereo_centre/200.png", encode_png(solid(9, 4, 3, 1)));
    o.image_width = 8;
    o.image_height = 4;
    CHECK(error_of([&] { ds2.get(0); }).find("no error") != std::string::npos);  // ds2 has no size requirement
    PlaceDataset ds3 = open_oxford(d.path, o);
    CHECK(error_of([&] { ds3.get(0); }).find("200.png: image is 9x4 (WxH), expected 8x4") != std::string::npos);
    o.cameras = {"mono_front"};
    CHECK(error_of([&] { open_oxford(d.path, o); }).find("unknown Oxford camera 'mono_front'") != std::string::npos);
    o.cameras = {"mono_left"};
    CHECK(error_of([&] { open_oxford(d.path, o); }).find("train.csv: missing column 'mono_left'") != std::string::npos);
    o.subset = "val";
    CHECK(error_of([&] { open_oxford(d.path, o); }).find("val.csv: cannot open") != std::string::npos);
  }
  TEST_CASE("nclt: one image timestamp for all cameras, float32 clouds, range filter") {
    TempDir d("nclt");
    std::string csv = ",track,image,pointcloud,northing,easting\n0,2012-01-08,300,400,-260.5,-680.25\n";
    put(d.path + "/test.csv", csv);
    put(d.path + "/2012-01-08/velodyne_data/400.bin", encode_cloud_f32({1, 2, 3, 150, 0, 0, -5, 0, 0}));
    for (const char* cam : {"Cam5", "Cam2"})
      put(d.path + "/2012-01-08/images_small/" + cam + "/300.png", encode_png(solid(4, 5, 3, 50)));
    PlaceDatasetOptions o;
    o.subset = "test";
    o.cameras = camera_set("F+B", DatasetKind::nclt);
    PlaceDataset ds = open_nclt(d.path, o);
    PlaceSample s = ds.get(0);
    CHECK(s.in_query);
    CHECK(s.northing == -260.5);
    CHECK(s.cloud.shape() == Shape{3, 3});
    CHECK(s.images.at("Cam2").shape() == Shape{3, 5, 4});
    o.max_point_distance = 100;
    CHECK(open_nclt(d.path, o).get(0).cloud.shape() == Shape{2, 3});
    o.cameras = {"stereo_centre"};
    CHECK(error_of([&] { open_nclt(d.path, o); }).find("unknown NCLT camera 'stereo_centre'") != std::string::npos);
    put(d.path + "/2012-01-08/velodyne_data/400.bin", std::string(13, '\0'));
    o.cameras = {};
    CHECK(error_of([&] { open_nclt(d.path, o); }).find("400.bin: size 13 bytes is not a positive multiple of 12") !=
          std::string::npos);
  }
  TEST_CASE("nclt: real 2012-01-08 GPS log parses (../shared/data)") {
    const std::string p = testing::shared_data("nclt_2012-01-08_gps/src/visualization/gps.csv");
    if (p.empty()) {
      MESSAGE("skipped: ../shared/data/nclt_2012-01-08_gps is absent");
      return;
    }
    // The log has no header: give it one and parse it as a CSV.
    io::CsvTable t = io::parse_csv("utime,mode,num_satellites,lat,lon,alt,track,speed\n" + io::read_file(p), p);
    CHECK(t.size() == 46447);
    CHECK(t.at(0, "utime") == "1326030975784970");
    const int lat = t.column("lat"), lon = t.column("lon");
    for (std::size_t r = 0; r < t.size(); r += 97) {
      CHECK(t.number(r, lat) * 180 / M_PI == doctest::Approx(42.29).epsilon(0.01));
      CHECK(t.number(r, lon) * 180 / M_PI == doctest::Approx(-83.71).epsilon(0.01));
    }
  }

  TEST_CASE("bad data: duplicated rows and description timestamps, NaN/Inf text embeddings") {
    TempDir d("oxford_dup");
    write_oxford(d.path, "train");
    PlaceDatasetOptions o;
    o.cameras = camera_set("F", DatasetKind::oxford);
    // a third row repeating row 0's cloud
    const std::string csv = io::read_file(d.path + "/train.csv");
    put(d.path + "/train.csv", csv + "2,run0,100,5735002.5,620000.25,200,200\n");
    const std::string e = error_of([&] { open_oxford(d.path, o); });
    CHECK(e.find("train.csv: duplicated sample " + d.path + "/run0/pointcloud_20m_10overlap/100.bin (also on line 2)") !=
          std::string::npos);
    CHECK(e.find("train.csv line 4") != std::string::npos);
    o.on_bad = BadSamplePolicy::skip;
    PlaceDataset ds = open_oxford(d.path, o);
    CHECK(ds.size() == 2);
    REQUIRE(ds.bad_samples().size() == 1);
    CHECK(ds.bad_samples()[0].index == 2);
    CHECK(format_bad_samples(ds.bad_samples()).find("row 2: ") == 0);
    // a description file naming one timestamp twice
    put(d.path + "/train.csv", csv);
    put(d.path + "/run0/descriptions/stereo_centre.csv", "timestamp,description\n200,a\n200,b\n");
    o.texts = true;
    CHECK(error_of([&] { open_oxford(d.path, o); })
              .find("run0/descriptions/stereo_centre.csv: line 3: timestamp 200 is duplicated (first on line 2)") !=
          std::string::npos);
    // a NaN / Inf embedding: the file and the position
    o.texts = false;
    o.text_embeddings = "tfidf_pca";
    put(d.path + "/run1/tfidf_pca/stereo_centre/201.bin", encode_cloud_f32({1, NAN, 3, 4}));
    PlaceDataset de = open_oxford(d.path, o);
    CHECK(error_of([&] { de.get(1); }).find("run1/tfidf_pca/stereo_centre/201.bin: non-finite value at 1") !=
          std::string::npos);
    put(d.path + "/run1/tfidf_pca/stereo_centre/201.bin", encode_cloud_f32({1, 2, 3, -INFINITY}));
    CHECK(error_of([&] { de.get(1); }).find("201.bin: non-finite value at 3") != std::string::npos);
  }
}
