#pragma once
// Camera names and the camera setups of the paper's table (reference §1.1):
//   F   = front only            Oxford stereo_centre             NCLT Cam5
//   F+B = front and back        stereo_centre, mono_rear         Cam5, Cam2
//   L+R = left and right        mono_left, mono_right            Cam1, Cam4
//   A   = all cameras           the 4 Oxford cameras             Cam1..Cam5
// A set may also be given as a comma-separated list of camera names. Unknown
// names are a ValueError listing the valid ones.
#include <cctype>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/error.hpp"

namespace mssplace::data {

enum class DatasetKind { oxford, nclt };

inline const std::vector<std::string>& all_cameras(DatasetKind k) {
  static const std::vector<std::string> oxford{"stereo_centre", "mono_left", "mono_rear", "mono_right"};
  static const std::vector<std::string> nclt{"Cam1", "Cam2", "Cam3", "Cam4", "Cam5"};
  return k == DatasetKind::oxford ? oxford : nclt;
}

inline const char* dataset_kind_name(DatasetKind k) { return k == DatasetKind::oxford ? "Oxford" : "NCLT"; }

/// Throws ValueError when cam is not a camera of the dataset kind.
inline void check_camera(const std::string& cam, DatasetKind k) {
  for (const auto& c : all_cameras(k))
    if (c == cam) return;
  std::string valid;
  for (const auto& c : all_cameras(k)) valid += (valid.empty() ? "" : ", ") + c;
  fail<ValueError>("unknown ", dataset_kind_name(k), " camera '", cam, "' (valid: ", valid, ")");
}

/// Camera list for a setup name (F, F+B, L+R, A; case-insensitive) or a comma-separated list of names.
inline std::vector<std::string> camera_set(std::string_view name, DatasetKind k) {
  std::string u;
  for (char c : name) u += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  const bool ox = k == DatasetKind::oxford;
  if (u == "F" || u == "FRONT") return {ox ? "stereo_centre" : "Cam5"};
  if (u == "F+B" || u == "FB" || u == "FRONT-BACK") return ox ? std::vector<std::string>{"stereo_centre", "mono_rear"}
                                                              : std::vector<std::string>{"Cam5", "Cam2"};
  if (u == "L+R" || u == "LR" || u == "LEFT-RIGHT") return ox ? std::vector<std::string>{"mono_left", "mono_right"}
                                                              : std::vector<std::string>{"Cam1", "Cam4"};
  if (u == "A" || u == "ALL") return all_cameras(k);
  if (u == "NONE" || u.empty()) return {};
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (cur.empty()) return;
    check_camera(cur, k);
    out.push_back(cur);
    cur.clear();
  };
  for (char c : name) {
    if (c == ',') flush();
    else if (c != ' ') cur += c;
  }
  flush();
  MSSPLACE_CHECK(!out.empty(), ValueError, "camera set '", name, "': expected F, F+B, L+R, A or camera names");
  return out;
}

}  // namespace mssplace::data
