#pragma once
// OpenPlaceRecognition Oxford layout (reference §9.2), as used by MSSPlace:
//   <root>/{train,val,test}.csv  columns: track, pointcloud, northing, easting,
//        stereo_centre, mono_left, mono_rear, mono_right (image timestamps), in_query (test)
//   <root>/<track>/pointcloud_20m_10overlap/<pointcloud>.bin   (train, val)
//   <root>/<track>/pointcloud_20m/<pointcloud>.bin             (test)
//   4096 x 3 float64 in [-1, 1] (PointNetVLAD), cast to float32.
// `mssplace synth` writes exactly this layout.
#include <string>

#include "mssplace/data/place_dataset.hpp"

namespace mssplace::data {

/// Cloud folder for a subset: test -> pointcloud_20m, otherwise pointcloud_20m_10overlap.
inline std::string oxford_cloud_dir(const std::string& subset) {
  return subset == "test" ? "pointcloud_20m" : "pointcloud_20m_10overlap";
}

/// Opens <root>/<subset>.csv. expected_points: required points per file (0 = any).
inline PlaceDataset open_oxford(const std::string& root, PlaceDatasetOptions o = {}, index_t expected_points = 4096) {
  const PlaceCsv csv("open_oxford", root, o, DatasetKind::oxford);
  const io::CsvTable& t = csv.table;
  const int c_q = t.find("in_query");
  std::map<std::string, int> cam_col;
  if (o.per_camera_inputs())
    for (const auto& cam : o.cameras) cam_col[cam] = t.column(cam);
  const std::string dir = oxford_cloud_dir(o.subset);
  auto rows = csv.rows([&](PlaceRow& row, std::size_t r) {
    row.in_query = c_q >= 0 ? t.boolean(r, c_q) : true;
    row.cloud_path = root + "/" + row.track + "/" + dir + "/" + t.at(r, csv.pointcloud) + ".bin";
    for (const auto& [cam, c] : cam_col) row.image_ts[cam] = t.at(r, c);
  });
  return PlaceDataset(DatasetKind::oxford, root, csv.path, std::move(rows), std::move(o), CloudFormat::f64_xyz,
                      expected_points);
}

}  // namespace mssplace::data
