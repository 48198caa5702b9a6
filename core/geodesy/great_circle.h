// Geodesy on the sphere of radius kEarthRadiusNm (docs/paper-method.md §0).
// Angles in degrees, distances in nautical miles, bearings clockwise from true north in
// [0, 360). All functions are pure and thread safe; they are correct across the antimeridian
// and near the poles (where a bearing from the pole itself is taken along the meridian of the
// longitude given).
#pragma once

#include <array>

namespace wxroute {

struct LatLon {
  double lat_deg = 0;
  double lon_deg = 0;
};

using Vec3 = std::array<double, 3>;

// Unit vector (x towards 0°E on the equator, z towards the north pole) and back. LatLonFromVec
// returns longitude in [-180, 180).
Vec3 VecFromLatLon(const LatLon& p);
LatLon LatLonFromVec(const Vec3& v);

// Longitude normalised to [-180, 180).
double NormalizeLonDeg(double lon_deg);

// Great-circle distance by the haversine formula.
double HaversineNm(const LatLon& a, const LatLon& b);

// Initial bearing (forward azimuth) from a towards b.
double InitialBearingDeg(const LatLon& a, const LatLon& b);

// The point reached from `from` after `distance_nm` on the initial bearing `bearing_deg`.
LatLon DestinationPoint(const LatLon& from, double bearing_deg, double distance_nm);

}  // namespace wxroute
