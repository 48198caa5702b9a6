// Physical constants and unit conversions used everywhere (docs/paper-method.md §0).
#pragma once

#include <cmath>
#include <numbers>

namespace wxroute {

// Mean Earth radius: 6371.0088 km expressed in nautical miles.
inline constexpr double kEarthRadiusNm = 3440.065;
// 1 m/s in knots (1 kn = 1852 m / 3600 s).
inline constexpr double kKnotsPerMps = 3600.0 / 1852.0;
inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;

inline constexpr double DegToRad(double deg) { return deg * kRadPerDeg; }
inline constexpr double RadToDeg(double rad) { return rad * kDegPerRad; }

// Wraps an angle in degrees to [0, 360).
inline double Wrap360(double deg) {
  // Angles already in [0, 360) or one turn below it (the common cases), without fmod: there
  // fmod(deg, 360) is deg itself, so the answer is the same bit for bit.
  if (deg >= 0.0 && deg < 360.0) return deg;
  if (deg < 0.0 && deg > -360.0) {
    const double r = deg + 360.0;
    return r >= 360.0 ? 0.0 : r;
  }
  double r = std::fmod(deg, 360.0);
  if (r < 0) r += 360.0;
  return r >= 360.0 ? 0.0 : r;
}

// Wraps an angle in degrees to [-180, 180).
inline double Wrap180(double deg) { return Wrap360(deg + 180.0) - 180.0; }

}  // namespace wxroute
