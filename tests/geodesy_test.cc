// Geodesy on the sphere against values computed outside this code.
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/units.h"
#include "core/geodesy/great_circle.h"

namespace wxroute {
namespace {

constexpr double kNmPerKm = 1.0 / 1.852;
// A distance a reference computed on a sphere of another radius, moved onto this project's
// sphere (3440.065 nm): great-circle distance is proportional to the radius.
double Rescale(double km_on_reference_sphere, double reference_radius_km) {
  return km_on_reference_sphere / reference_radius_km * 3440.065;
}

TEST(Haversine, RosettaCodeNashvilleToLosAngeles) {
  // Rosetta Code "Haversine formula": BNA (36.12, -86.67) to LAX (33.94, -118.40) is
  // 2887.2599506071106 km on a sphere of 6372.8 km; distance scales with the radius.
  const double nm = HaversineNm({36.12, -86.67}, {33.94, -118.40});
  EXPECT_NEAR(nm, Rescale(2887.2599506071106, 6372.8), 1e-6);
}

TEST(Haversine, MovableTypeLandsEndToJohnOGroats) {
  // movable-type.co.uk "Calculate distance, bearing...": 50 03 59N 005 42 53W to 58 38 38N
  // 003 04 12W is 968.9 km (R = 6371 km) with initial bearing 009 07 11.
  const LatLon a{50 + 3 / 60.0 + 59 / 3600.0, -(5 + 42 / 60.0 + 53 / 3600.0)};
  const LatLon b{58 + 38 / 60.0 + 38 / 3600.0, -(3 + 4 / 60.0 + 12 / 3600.0)};
  EXPECT_NEAR(HaversineNm(a, b), Rescale(968.9, 6371.0), 0.05 * kNmPerKm);
  EXPECT_NEAR(InitialBearingDeg(a, b), 9 + 7 / 60.0 + 11 / 3600.0, 1.0 / 3600.0);
}

TEST(Destination, MovableTypeExample) {
  // movable-type.co.uk: from 53 19 14N 001 43 47W on 096 01 18 for 124.8 km reaches
  // 53 11 18N 000 08 00E (R = 6371 km).
  const LatLon from{53 + 19 / 60.0 + 14 / 3600.0, -(1 + 43 / 60.0 + 47 / 3600.0)};
  const LatLon to = DestinationPoint(from, 96 + 1 / 60.0 + 18 / 3600.0, Rescale(124.8, 6371.0));
  EXPECT_NEAR(to.lat_deg, 53 + 11 / 60.0 + 18 / 3600.0, 1.0 / 3600.0);
  EXPECT_NEAR(to.lon_deg, 8 / 60.0, 1.0 / 3600.0);
}

TEST(Haversine, AnalyticalArcs) {
  const double quarter = kPi / 2 * kEarthRadiusNm;
  EXPECT_NEAR(HaversineNm({0, 0}, {0, 90}), quarter, 1e-9);
  EXPECT_NEAR(HaversineNm({0, 0}, {90, 0}), quarter, 1e-9);
  EXPECT_NEAR(HaversineNm({-90, 0}, {90, 123}), 2 * quarter, 1e-6);
  // One degree of arc is 60.04 nm on this sphere.
  EXPECT_NEAR(HaversineNm({10, 20}, {11, 20}), kEarthRadiusNm * kPi / 180, 1e-9);
}

TEST(Antimeridian, DistanceAndBearingAcrossIt) {
  EXPECT_NEAR(HaversineNm({0, 179.5}, {0, -179.5}), kEarthRadiusNm * kPi / 180, 1e-9);
  EXPECT_NEAR(InitialBearingDeg({0, 179.5}, {0, -179.5}), 90.0, 1e-9);
  EXPECT_NEAR(InitialBearingDeg({0, -179.5}, {0, 179.5}), 270.0, 1e-9);
  // The same point written as 190 E and -170.
  EXPECT_NEAR(HaversineNm({-18, 190}, {-18, -170}), 0.0, 1e-9);
  const LatLon p = DestinationPoint({-18.0, 179.9}, 90, 30);
  EXPECT_LT(p.lon_deg, -179.0);
  EXPECT_GE(p.lon_deg, -180.0);
}

TEST(Poles, BearingsNearAndAtThePoles) {
  EXPECT_NEAR(InitialBearingDeg({89.9, 0}, {89.9, 180}), 0.0, 1e-9);  // over the pole
  EXPECT_NEAR(InitialBearingDeg({-89.9, 0}, {-89.9, 180}), 180.0, 1e-9);
  EXPECT_NEAR(InitialBearingDeg({0, 0}, {90, 0}), 0.0, 1e-9);
  EXPECT_NEAR(HaversineNm({89.9, 0}, {89.9, 180}), 0.2 * kPi / 180 * kEarthRadiusNm, 1e-6);
}

TEST(Destination, InvertsDistanceAndBearing) {
  const LatLon pairs[][2] = {{{-13.917, -171.75}, {-17.53, -149.83}},
                             {{-18.0, 178.0}, {-21.2, -175.2}},
                             {{60.0, -30.0}, {-40.0, 100.0}},
                             {{85.0, 10.0}, {80.0, -170.0}}};
  for (const auto& pr : pairs) {
    const double d = HaversineNm(pr[0], pr[1]);
    const LatLon back = DestinationPoint(pr[0], InitialBearingDeg(pr[0], pr[1]), d);
    EXPECT_NEAR(HaversineNm(back, pr[1]), 0.0, 1e-6);
  }
}

TEST(Vectors, RoundTrip) {
  const LatLon p{-17.53, -149.83};
  const LatLon q = LatLonFromVec(VecFromLatLon(p));
  EXPECT_NEAR(q.lat_deg, p.lat_deg, 1e-12);
  EXPECT_NEAR(q.lon_deg, p.lon_deg, 1e-12);
  EXPECT_NEAR(NormalizeLonDeg(190), -170, 1e-12);
  EXPECT_NEAR(NormalizeLonDeg(-180), -180, 1e-12);
  EXPECT_NEAR(NormalizeLonDeg(180), -180, 1e-12);
}

}  // namespace
}  // namespace wxroute
