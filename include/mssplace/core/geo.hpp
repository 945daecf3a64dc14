#pragma once
// Geographic positions: every place record (mining's Position, evaluation's
// Place, a dataset row) carries metric `northing` and `easting`; the distance
// between two places is the 2-D Euclidean distance in double (reference §8.3,
// §10), computed by this one function for all of them.
#include <cmath>
#include <concepts>

namespace mssplace {

/// Anything with metric `northing` and `easting` members.
template <class P>
concept GeoPosition = requires(const P& p) {
  { p.northing } -> std::convertible_to<double>;
  { p.easting } -> std::convertible_to<double>;
};

/// The bare position used by the miner and the sampler.
struct Position {
  double northing = 0;
  double easting = 0;
};

template <GeoPosition A, GeoPosition B>
double geo_distance(const A& a, const B& b) {
  return std::hypot(static_cast<double>(a.northing) - static_cast<double>(b.northing),
                    static_cast<double>(a.easting) - static_cast<double>(b.easting));
}

}  // namespace mssplace
