#pragma once
// Text descriptions of a camera view, built from what the camera actually
// sees (entities covering enough pixels), with varied phrasing, e.g.
//   "a red three-storey building on the left, two trees and a parked white car"
// Buildings are described by colour, storeys and side; trees by count (and
// season: bare in winter, autumn colours); cars by colour; signs by colour;
// poles as street lamps. Phrasing is drawn from the sample's Rng.
// `vagueness` in [0, 1] makes descriptions less specific, like real captions:
// each detail (a building's colour, storeys or side, the second building, an
// exact count, a car's colour, a sign or lamp) is left out with probability
// proportional to it; 0 mentions everything (and draws no extra numbers).
#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "mssplace/core/rng.hpp"
#include "mssplace_app/synth/render.hpp"

namespace mssplace::synth {

namespace detail {
inline const char* number_word(int n) {
  static const char* w[] = {"no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine"};
  return n >= 0 && n < 10 ? w[n] : "many";
}
inline const char* count_word(int n) {
  static const char* w[] = {"no", "a", "two", "three", "four", "five", "six", "seven", "eight", "nine"};
  return n >= 0 && n < 10 ? w[n] : "many";
}
inline const char* side_word(double u, Rng& rng) {
  if (u < 0.36) return rng.bernoulli(0.5) ? "on the left" : "to the left";
  if (u > 0.64) return rng.bernoulli(0.5) ? "on the right" : "to the right";
  return rng.bernoulli(0.5) ? "ahead" : "in front";
}
/// "a" or "an" for the word that follows.
inline std::string article(const std::string& next) {
  return (!next.empty() && std::string("aeiou").find(next[0]) != std::string::npos) ? "an " : "a ";
}
inline std::string join_list(const std::vector<std::string>& parts) {
  std::string s;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i) s += (i + 1 == parts.size()) ? " and " : ", ";
    s += parts[i];
  }
  return s;
}
}  // namespace detail

/// Description of one camera frame. min_share: fraction of the image an entity must cover.
inline std::string describe_view(const CameraFrame& f, const std::vector<Entity>& entities, int season, Rng& rng,
                                 double min_share = 0.012, double vagueness = 0) {
  using namespace detail;
  auto mention = [&](double weight) { return vagueness <= 0 || !rng.bernoulli(vagueness * weight); };
  const int total = f.image.width * f.image.height;
  const int min_px = std::max(2, static_cast<int>(min_share * total));
  struct B {
    int e, px;
    double u;
  };
  std::vector<B> buildings;
  int trees = 0, poles = 0;
  std::map<int, int> cars, signs;  // colour -> count
  for (const auto& [e, v] : f.visible) {
    if (v.pixels < min_px && !(v.pixels >= 2 && v.nearest < 12)) continue;
    const Entity& en = entities[static_cast<std::size_t>(e)];
    switch (en.kind) {
      case Kind::building:
        if (v.pixels >= min_px) buildings.push_back({e, v.pixels, v.mean_u});
        break;
      case Kind::trunk:
      case Kind::crown: ++trees; break;
      case Kind::pole: ++poles; break;
      case Kind::sign: ++signs[en.color]; break;
      case Kind::car: ++cars[en.color]; break;
    }
  }
  std::sort(buildings.begin(), buildings.end(), [](const B& a, const B& b) { return a.px != b.px ? a.px > b.px : a.e < b.e; });
  std::vector<std::string> parts;
  const std::size_t described = std::min<std::size_t>(buildings.size(), mention(1.0) ? 2 : 1);
  for (std::size_t k = 0; k < described; ++k) {
    const Entity& en = entities[static_cast<std::size_t>(buildings[k].e)];
    const bool say_colour = mention(0.8), say_storeys = mention(1.0);
    const char* col = say_colour ? building_palette()[static_cast<std::size_t>(en.color)].name : "";
    const std::string st = std::string(number_word(en.storeys)) + "-storey";
    const char* noun = rng.bernoulli(0.3) ? (en.storeys >= 4 ? "block" : "house") : "building";
    std::string s;
    if (!say_colour && !say_storeys) {
      s = article(noun) + noun;
    } else if (!say_colour) {
      s = article(st) + st + " " + noun;
    } else if (!say_storeys) {
      s = article(col) + col + " " + noun;
    } else {
      const int form = static_cast<int>(rng.below(3));
      s = form == 0   ? article(col) + col + " " + st + " " + noun
          : form == 1 ? article(st) + st + " " + col + " " + noun
                      : article(col) + col + " " + noun + " with " + number_word(en.storeys) +
                            (en.storeys == 1 ? " floor" : " floors");
    }
    if (mention(0.8)) s += std::string(" ") + side_word(buildings[k].u, rng);
    parts.push_back(s);
  }
  if (buildings.size() > described) parts.push_back(rng.bernoulli(0.5) ? "more buildings behind" : "other houses");
  if (trees) {
    const char* adj = season == 2 ? "bare " : season == 1 ? "autumn " : "";
    const bool exact = mention(1.0);
    const std::string lead_word = trees == 1 ? article(std::string(adj) + "tree")
                                  : exact    ? std::string(count_word(trees)) + " "
                                             : std::string("some ");
    parts.push_back(lead_word + adj + (trees == 1 ? "tree" : "trees"));
  }
  for (const auto& [col, n] : cars) {
    if (!mention(0.5)) continue;
    const std::string cn = mention(0.8) ? std::string(car_palette()[static_cast<std::size_t>(col)].name) + " " : "";
    parts.push_back(std::string(count_word(n)) + " parked " + cn + (n == 1 ? "car" : "cars"));
  }
  for (const auto& [col, n] : signs)
    if (mention(0.6))
      parts.push_back(std::string(count_word(n)) + " " + sign_palette()[static_cast<std::size_t>(col)].name +
                      (n == 1 ? " road sign" : " road signs"));
  if (poles && mention(0.6)) parts.push_back(std::string(count_word(poles)) + (poles == 1 ? " street lamp" : " street lamps"));
  if (parts.empty()) return rng.bernoulli(0.5) ? "an empty road with grass on both sides" : "an open street and the sky";
  const int lead = static_cast<int>(rng.below(4));
  std::string body = join_list(parts);
  if (lead == 1) return "a street with " + body;
  if (lead == 2) return "view of " + body;
  if (lead == 3) return "there is " + body;
  return body;
}

}  // namespace mssplace::synth
