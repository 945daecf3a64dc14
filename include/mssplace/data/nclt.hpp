#pragma once
// OpenPlaceRecognition NCLT layout (reference §9.3):
//   <root>/{train,val,test}.csv  columns: track, image (one timestamp for all cameras),
//        pointcloud, northing, easting (local metric x, y)
//   <root>/<track>/velodyne_data/<pointcloud>.bin   float32 x,y,z (N x 3), metres
//   <root>/<track>/images_small/Cam{1..5}/<image>.png  (256 W x 320 H)
// in_query is true for every row (the OPR dataset class does the same for test).
// Range filter: PlaceDatasetOptions::max_point_distance (training configs: 100 m;
// the released evaluation: none).
#include <string>

#include "mssplace/data/place_dataset.hpp"

namespace mssplace::data {

inline PlaceDataset open_nclt(const std::string& root, PlaceDatasetOptions o = {}) {
  const PlaceCsv csv("open_nclt", root, o, DatasetKind::nclt);
  const io::CsvTable& t = csv.table;
  const int c_img = o.per_camera_inputs() && !o.cameras.empty() ? t.column("image") : t.find("image");
  auto rows = csv.rows([&](PlaceRow& row, std::size_t r) {
    row.in_query = true;
    row.cloud_path = root + "/" + row.track + "/velodyne_data/" + t.at(r, csv.pointcloud) + ".bin";
    if (c_img >= 0)
      for (const auto& cam : o.cameras) row.image_ts[cam] = t.at(r, c_img);
  });
  return PlaceDataset(DatasetKind::nclt, root, csv.path, std::move(rows), std::move(o), CloudFormat::f32_xyz, 0);
}

}  // namespace mssplace::data
