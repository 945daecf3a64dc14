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
  MSSPLACE_CHECK(o.subset == "train" || o.subset == "val" || o.subset == "test", ValueError,
                 "open_nclt: subset '", o.subset, "' (expected train, val or test)");
  for (const auto& c : o.cameras) check_camera(c, DatasetKind::nclt);
  const std::string csv_path = root + "/" + o.subset + ".csv";
  const CsvTable t = read_csv(csv_path);
  const int c_track = t.column("track"), c_pc = t.column("pointcloud"), c_n = t.column("northing"),
            c_e = t.column("easting");
  const bool need_cams = o.images || o.masks || o.texts || !o.text_embeddings.empty();
  const int c_img = need_cams && !o.cameras.empty() ? t.column("image") : t.find("image");
  std::vector<PlaceRow> rows;
  rows.reserve(t.size());
  for (std::size_t r = 0; r < t.size(); ++r) {
    PlaceRow row;
    row.csv_row = static_cast<index_t>(r);
    row.track = t.at(r, c_track);
    row.northing = t.number(r, c_n);
    row.easting = t.number(r, c_e);
    row.in_query = true;
    row.cloud_path = root + "/" + row.track + "/velodyne_data/" + t.at(r, c_pc) + ".bin";
    if (c_img >= 0)
      for (const auto& cam : o.cameras) row.image_ts[cam] = t.at(r, c_img);
    rows.push_back(std::move(row));
  }
  return PlaceDataset(DatasetKind::nclt, root, csv_path, std::move(rows), std::move(o), CloudFormat::f32_xyz, 0);
}

}  // namespace mssplace::data
