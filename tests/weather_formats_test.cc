// The same weather in two formats: the CDS-layout NetCDF was made from the GFS GRIB2 file by
// ecCodes' grib_to_netcdf, so both readers must give the same field (to the NetCDF's packing
// precision), and the datasets built on them must sample alike.
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/time_utc.h"
#include "core/weather/dataset.h"

namespace wxroute {
namespace {

const std::string kDir = std::string(WXROUTE_TEST_DATA_DIR) + "/weather/";

TEST(Formats, CdsNetcdfAndItsGribAgreeEverywhere) {
  auto grib = ReadWeatherFile(kDir + "gfs_1p00_2023060112_f000.grib2");
  auto nc = ReadWeatherFile(kDir + "gfs_1p00_10uv_cds_layout.nc");
  ASSERT_TRUE(grib.ok()) << grib.status();
  ASSERT_TRUE(nc.ok()) << nc.status();
  EXPECT_EQ(grib->format, "grib2");
  EXPECT_EQ(nc->format, "netcdf3");
  const GriddedField& g = *grib->fields.wind;
  const GriddedField& n = *nc->fields.wind;
  ASSERT_EQ(g.times_hours(), n.times_hours());
  EXPECT_EQ(g.times_hours()[0], *ParseUtcHours("2023-06-01T12:00Z"));
  ASSERT_EQ(g.grid().nlat, n.grid().nlat);
  ASSERT_EQ(g.grid().nlon, n.grid().nlon);
  // Packed shorts: u10 scale 7.157e-4, v10 scale 7.297e-4 (ncdump -h): half a step each.
  const double tolerance[2] = {0.5 * 0.000715669967802481 + 1e-6,
                               0.5 * 0.000729708696381976 + 1e-6};
  double worst[2] = {0, 0};
  for (int c = 0; c < 2; ++c) {
    for (int r = 0; r < g.grid().nlat; ++r) {
      // Both files run north to south; compare by latitude all the same.
      const double lat = g.grid().lat0_deg + r * g.grid().dlat_deg;
      const int rn = static_cast<int>(std::lround((lat - n.grid().lat0_deg) / n.grid().dlat_deg));
      for (int k = 0; k < g.grid().nlon; ++k) {
        const double d = std::fabs(double(g.value(0, c, r, k)) - double(n.value(0, c, rn, k)));
        worst[c] = std::max(worst[c], d);
      }
    }
    EXPECT_LE(worst[c], tolerance[c]) << "component " << c;
  }
  // Interpolated samples agree too, across the antimeridian and in either longitude convention.
  auto gd = Dataset::FromFiles({kDir + "gfs_1p00_2023060112_f000.grib2"});
  auto nd = Dataset::FromFiles({kDir + "gfs_1p00_10uv_cds_layout.nc"});
  ASSERT_TRUE(gd.ok() && nd.ok());
  const double t = g.times_hours()[0];
  for (auto [lat, lon] : {std::pair{-17.4, -149.3}, std::pair{-17.4, 210.7}, std::pair{0.3, 179.6},
                          std::pair{0.3, -180.0}, std::pair{51.2, -3.1}}) {
    WeatherSample a, b;
    ASSERT_TRUE((*gd)->weather()->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &a));
    ASSERT_TRUE((*nd)->weather()->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &b));
    EXPECT_NEAR(a.wind_u_mps, b.wind_u_mps, 0.001) << lat << "," << lon;
    EXPECT_NEAR(a.wind_v_mps, b.wind_v_mps, 0.001) << lat << "," << lon;
  }
}

}  // namespace
}  // namespace wxroute
