#include "core/geodesy/great_circle.h"

#include <algorithm>
#include <cmath>

#include "core/common/units.h"

namespace wxroute {

Vec3 VecFromLatLon(const LatLon& p) {
  const double lat = DegToRad(p.lat_deg);
  const double lon = DegToRad(p.lon_deg);
  return {std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
}

LatLon LatLonFromVec(const Vec3& v) {
  const double horizontal = std::hypot(v[0], v[1]);
  return {RadToDeg(std::atan2(v[2], horizontal)),
          NormalizeLonDeg(RadToDeg(std::atan2(v[1], v[0])))};
}

double NormalizeLonDeg(double lon_deg) { return Wrap180(lon_deg); }

double HaversineNm(const LatLon& a, const LatLon& b) {
  const double lat1 = DegToRad(a.lat_deg);
  const double lat2 = DegToRad(b.lat_deg);
  const double dlat = lat2 - lat1;
  const double dlon = DegToRad(Wrap180(b.lon_deg - a.lon_deg));
  const double sdlat = std::sin(dlat / 2);
  const double sdlon = std::sin(dlon / 2);
  const double h = sdlat * sdlat + std::cos(lat1) * std::cos(lat2) * sdlon * sdlon;
  return 2.0 * kEarthRadiusNm * std::asin(std::min(1.0, std::sqrt(h)));
}

double InitialBearingDeg(const LatLon& a, const LatLon& b) {
  const double lat1 = DegToRad(a.lat_deg);
  const double lat2 = DegToRad(b.lat_deg);
  const double dlon = DegToRad(Wrap180(b.lon_deg - a.lon_deg));
  const double y = std::sin(dlon) * std::cos(lat2);
  const double x =
      std::cos(lat1) * std::sin(lat2) - std::sin(lat1) * std::cos(lat2) * std::cos(dlon);
  return Wrap360(RadToDeg(std::atan2(y, x)));
}

LatLon DestinationPoint(const LatLon& from, double bearing_deg, double distance_nm) {
  const double lat1 = DegToRad(from.lat_deg);
  const double lon1 = DegToRad(from.lon_deg);
  const double brg = DegToRad(bearing_deg);
  const double delta = distance_nm / kEarthRadiusNm;
  const double sin_lat2 =
      std::sin(lat1) * std::cos(delta) + std::cos(lat1) * std::sin(delta) * std::cos(brg);
  const double lat2 = std::asin(std::clamp(sin_lat2, -1.0, 1.0));
  const double lon2 = lon1 + std::atan2(std::sin(brg) * std::sin(delta) * std::cos(lat1),
                                        std::cos(delta) - std::sin(lat1) * sin_lat2);
  return {RadToDeg(lat2), NormalizeLonDeg(RadToDeg(lon2))};
}

}  // namespace wxroute
