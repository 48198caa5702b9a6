// GRIB reader: real GRIB1/GRIB2 files (tests/data/weather/README.md says where each comes from).
//
// Every expected value below was read with ecCodes' own command-line tools (ecCodes 2.28.0),
// never with the reader under test:
//   grib_ls -l LAT,LON,1 -F %.10g -p shortName[,step] FILE   the value at the nearest grid point
//   grib_get_data -m NaN -F %.10g FILE                       every point with its lat/lon
// Off-grid values are bilinear (or, on reduced rows, linear) interpolations of those numbers
// worked out by hand (awk), shown next to each.
#include "core/weather/grib_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "core/common/time_utc.h"
#include "core/weather/weather_units.h"
#include "tests/temp_dir.h"
#include "tests/weather_test_support.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

std::string Data(const std::string& name) {
  return std::string(WXROUTE_TEST_DATA_DIR) + "/weather/" + name;
}

using testing_support::Hours;

// Samples a field at a time; fails the test when there is no data.
std::vector<double> At(const GriddedField& f, double lat, double lon, double t) {
  std::vector<double> out(size_t(f.components()), std::nan(""));
  EXPECT_TRUE(f.Sample(lat, lon, t, TimeInterpolation::kLinear, out.data()))
      << f.name() << " at " << lat << ", " << lon;
  return out;
}

bool HasData(const GriddedField& f, double lat, double lon, double t) {
  double out[8];
  return f.Sample(lat, lon, t, TimeInterpolation::kLinear, out);
}

const GribVariable* Find(const std::vector<GribVariable>& vars, const std::string& name,
                         const std::string& level) {
  for (const GribVariable& v : vars)
    if (v.short_name == name && v.level == level) return &v;
  return nullptr;
}

// Float storage: values agree with the tools to about 1e-6 relative.
constexpr double kTol = 1e-5;

TEST(GribReader, Gfs1DegreeWindAtNamedPointsMatchesGribLs) {
  auto c = ReadGribFile(Data("gfs_1p00_2023060112_f000.grib2"));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->format, "grib2");
  ASSERT_TRUE(c->fields.wind.has_value());
  EXPECT_FALSE(c->fields.waves.has_value());
  EXPECT_FALSE(c->fields.currents.has_value());
  const GriddedField& w = *c->fields.wind;
  EXPECT_EQ(w.components(), 2);
  const LatLonGrid& g = w.grid();
  EXPECT_EQ(g.nlat, 181);
  EXPECT_EQ(g.nlon, 360);
  EXPECT_DOUBLE_EQ(g.lat0_deg, 90);
  EXPECT_DOUBLE_EQ(g.dlat_deg, -1);  // the file scans north to south
  EXPECT_DOUBLE_EQ(g.lon0_deg, 0);
  EXPECT_DOUBLE_EQ(g.dlon_deg, 1);
  EXPECT_TRUE(g.IsGlobal());
  const double t = Hours("2023-06-01T12:00Z");
  ASSERT_EQ(w.times_hours().size(), 1u);
  EXPECT_DOUBLE_EQ(w.times_hours()[0], t);

  // grib_ls -l 50,340,1 -F %.10g -p shortName gfs_1p00_2023060112_f000.grib2
  //   10u -4.630461426, 10v -2.968254395 (grid point, distance 0)
  auto v = At(w, 50, 340, t);
  EXPECT_NEAR(v[0], -4.630461426, kTol);
  EXPECT_NEAR(v[1], -2.968254395, kTol);
  EXPECT_NEAR(w.value(0, 0, 40, 340), -4.630461426, kTol);  // row 40 = 50N, column 340
  // The same point written west of Greenwich.
  v = At(w, 50, -20, t);
  EXPECT_NEAR(v[0], -4.630461426, kTol);
  // grib_ls -l -40,170,1 ...: 10u 11.80953857, 10v -6.898254395
  v = At(w, -40, 170, t);
  EXPECT_NEAR(v[0], 11.80953857, kTol);
  EXPECT_NEAR(v[1], -6.898254395, kTol);
  // grib_ls -l 0,0,1 ...: 10u 0.1595385742, 10v 3.381745605
  v = At(w, 0, 0, t);
  EXPECT_NEAR(v[0], 0.1595385742, kTol);
  EXPECT_NEAR(v[1], 3.381745605, kTol);

  // Off the grid, near Tahiti: (-17.4, 210.7). grib_get_data -F %.10g -w shortName=10u (and
  // 10v) gives at (-17,210) (-17,211) (-18,210) (-18,211):
  //   10u 0.1995385742 0.2495385742 1.719538574 2.529538574
  //   10v 4.281745605  3.731745605  3.611745605 3.321745605
  // Bilinear, 0.4 of the way from -17 to -18 and 0.7 from 210 to 211:
  //   u = 0.6 * (0.3 * 0.1995385742 + 0.7 * 0.2495385742) + 0.4 * (0.3 * 1.719538574 +
  //       0.7 * 2.529538574) = 1.05533857;   v likewise = 3.70154561
  v = At(w, -17.4, 210.7, t);
  EXPECT_NEAR(v[0], 1.05533857, kTol);
  EXPECT_NEAR(v[1], 3.70154561, kTol);
  v = At(w, -17.4, -149.3, t);  // the same point, longitude written negative
  EXPECT_NEAR(v[0], 1.05533857, kTol);
}

TEST(GribReader, MultiFieldMessageYieldsBothComponents) {
  // One GRIB2 message holds 10u and 10v; without multi-field support 10v would be lost.
  auto c = ReadGribFile(Data("gfs_2p5_10uv_multifield.grib2"));
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->fields.wind.has_value());
  const GriddedField& w = *c->fields.wind;
  EXPECT_EQ(w.grid().nlat, 73);
  EXPECT_EQ(w.grid().nlon, 144);
  EXPECT_TRUE(w.grid().IsGlobal());
  // dataDate 20110110 1200 + step 120 h = validity 2011-01-15 12Z (grib_ls -p validityDate,...)
  const double t = Hours("2011-01-15T12:00Z");
  ASSERT_EQ(w.times_hours().size(), 1u);
  EXPECT_DOUBLE_EQ(w.times_hours()[0], t);
  // grib_ls -l LAT,LON,1 -F %.10g -p shortName gfs_2p5_10uv_multifield.grib2
  //   50,340: 10u 9.5  10v 15.65;  -40,170: 10u 3.52 10v -6.53;  0,0: 10u -1.26 10v 2.57
  auto v = At(w, 50, 340, t);
  EXPECT_NEAR(v[0], 9.5, kTol);
  EXPECT_NEAR(v[1], 15.65, kTol);
  v = At(w, -40, 170, t);
  EXPECT_NEAR(v[0], 3.52, kTol);
  EXPECT_NEAR(v[1], -6.53, kTol);
  v = At(w, 0, 0, t);
  EXPECT_NEAR(v[0], -1.26, kTol);
  EXPECT_NEAR(v[1], 2.57, kTol);

  auto vars = ListGribVariables(Data("gfs_2p5_10uv_multifield.grib2"));
  ASSERT_TRUE(vars.ok()) << vars.status();
  ASSERT_EQ(vars->size(), 2u);
  EXPECT_EQ((*vars)[0].short_name, "10u");
  EXPECT_EQ((*vars)[1].short_name, "10v");
}

TEST(GribReader, MultiFieldSupportIsSwitchedOffAgainAndReadsAreSerialised) {
  // Several threads at once: each read must see both fields of the multi-field message.
  std::vector<std::thread> threads;
  std::vector<int> components(8, 0);
  for (size_t i = 0; i < components.size(); ++i) {
    threads.emplace_back([i, &components] {
      auto c = ReadGribFile(
          Data(i % 2 ? "gfs_2p5_10uv_multifield.grib2" : "gfs_1p00_2023060112_f000.grib2"));
      if (c.ok() && c->fields.wind) components[i] = c->fields.wind->components();
    });
  }
  for (auto& th : threads) th.join();
  for (int n : components) EXPECT_EQ(n, 2);
}

TEST(GribReader, EcmwfReducedLatLonWavesAreRegriddedAndLandIsMasked) {
  auto c = ReadGribFile(Data("ecmwf_wave_swh_reduced_ll.grib2"));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->format, "grib2");
  EXPECT_FALSE(c->fields.wind.has_value());
  EXPECT_FALSE(c->fields.currents.has_value());
  ASSERT_TRUE(c->fields.waves.has_value());
  const GriddedField& f = *c->fields.waves;
  EXPECT_EQ(f.components(), 1);  // Hs only: the file has no direction
  // Regular: 501 rows 90 -> -90 by 0.36, 1000 columns (the longest row) 0 -> 359.64.
  const LatLonGrid& g = f.grid();
  EXPECT_EQ(g.nlat, 501);
  EXPECT_EQ(g.nlon, 1000);
  EXPECT_DOUBLE_EQ(g.lat0_deg, 90);
  EXPECT_NEAR(g.dlat_deg, -0.36, 1e-12);
  EXPECT_DOUBLE_EQ(g.lon0_deg, 0);
  EXPECT_DOUBLE_EQ(g.dlon_deg, 0.36);
  EXPECT_TRUE(g.IsGlobal());
  EXPECT_THAT(c->notes, testing::Contains(HasSubstr("reduced lat/lon grid of 501 rows")));
  EXPECT_THAT(c->notes, testing::Contains(HasSubstr("Hs only")));
  const double t = Hours("2008-02-06T12:00Z");

  // Sea, a full row (1000 points at the equator) so no interpolation at all:
  // grib_ls -l 0,180,1 -F %.10g -p shortName ecmwf_wave_swh_reduced_ll.grib2 -> swh 2.109311171
  EXPECT_NEAR(At(f, 0, 180, t)[0], 2.109311171, kTol);
  EXPECT_NEAR(f.value(0, 0, 250, 500), 2.109311171, kTol);
  // Land, the Sahara: grib_ls -l 25,10,1 ... -> swh 9999 (the missing value) at (24.84, 9.91),
  // and grib_get_data -m NaN shows every point of rows 25.20 and 24.84 near 10E missing.
  EXPECT_FALSE(HasData(f, 25, 10, t));
  EXPECT_TRUE(std::isnan(f.value(0, 0, 181, 28)));  // 24.84N, 10.08E

  // Row 125 is 45N, which has 708 points (spacing 360/708 deg); grib_get_data -m NaN gives
  //   12.203 NaN, 12.712 0.2193111706, 13.220 0.2693111706, 180.000 7.339311171,
  //   329.492 3.179311171, 330.000 3.199311171, 330.508 3.269311171
  // Column 500 (180E) is a point of the row: 7.339311171 unchanged.
  EXPECT_NEAR(f.value(0, 0, 125, 500), 7.339311171, kTol);
  // Column 916 (329.76E): 0.528 of the way from 329.4915 to 330.0 -> 3.189871171.
  EXPECT_NEAR(f.value(0, 0, 125, 916), 3.189871171, kTol);
  // Column 917 (330.12E): 0.236 of the way from 330.0 to 330.508 -> 3.215831171.
  EXPECT_NEAR(f.value(0, 0, 125, 917), 3.215831171, kTol);
  // Columns 34 and 35 (12.24E, 12.60E) lie between the missing 12.203 and 12.712: missing,
  // never an interpolation with the missing value. Column 36 (12.96E): 0.488 of the way from
  // 12.712 to 13.220 -> 0.2437111706.
  EXPECT_TRUE(std::isnan(f.value(0, 0, 125, 34)));
  EXPECT_TRUE(std::isnan(f.value(0, 0, 125, 35)));
  EXPECT_NEAR(f.value(0, 0, 125, 36), 0.2437111706, kTol);
  // The first 25 rows (90N to 81.36N) have no points (pl = 0): all missing.
  EXPECT_TRUE(std::isnan(f.value(0, 0, 0, 0)));
  EXPECT_TRUE(std::isnan(f.value(0, 0, 24, 500)));
  // No value anywhere is the 9999 missing value or anything like it.
  int finite = 0;
  for (int r = 0; r < g.nlat; ++r)
    for (int k = 0; k < g.nlon; ++k) {
      const float x = f.value(0, 0, r, k);
      if (std::isnan(x)) continue;
      ++finite;
      ASSERT_LT(x, 30.0f) << r << " " << k;
      ASSERT_GE(x, 0.0f) << r << " " << k;
    }
  // 214661 of the 313362 points have a value; the regular grid has more points in the rows that
  // are shorter than 1000, and 443 rows with points.
  EXPECT_GT(finite, 214661);
  EXPECT_LT(finite, 443 * 1000);
}

TEST(GribReader, Grib1IsobaricWindHasFourSixHourlyStepsInOrder) {
  GribReadOptions o;
  o.wind_level = "1000hPa";
  auto c = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"), o);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->format, "grib1");
  ASSERT_TRUE(c->fields.wind.has_value());
  const GriddedField& w = *c->fields.wind;
  EXPECT_EQ(w.grid().nlat, 37);
  EXPECT_EQ(w.grid().nlon, 72);
  EXPECT_DOUBLE_EQ(w.grid().dlat_deg, -5);
  EXPECT_TRUE(w.grid().IsGlobal());
  // grib_ls -p step,validityDate,validityTime: 20190508 1200, 1800, 20190509 0000, 0600.
  const double t0 = Hours("2019-05-08T12:00Z");
  ASSERT_EQ(w.times_hours().size(), 4u);
  for (size_t i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(w.times_hours()[i], t0 + 6.0 * double(i));
  EXPECT_THAT(c->notes, testing::Contains(HasSubstr("ignored: u (500hPa), v (500hPa)")));

  // grib_ls -l 45,330,1 -w level=1000 -F %.10g -p shortName,step ecmwf_uv_5deg_4steps.grib1
  const double u45[4] = {-2.219116211, -4.835739136, -1.267578125, 5.540618896};
  const double v45[4] = {2.365112305, 1.866378784, 0.6312713623, 4.159729004};
  // grib_ls -l -40,170,1 -w level=1000 ...
  const double um40[4] = {-2.272827148, -1.751754761, -0.455078125, 7.525970459};
  const double vm40[4] = {-12.25500488, -12.74690247, -15.34040833, -9.643005371};
  for (int i = 0; i < 4; ++i) {
    auto v = At(w, 45, 330, t0 + 6 * i);
    EXPECT_NEAR(v[0], u45[i], kTol) << i;
    EXPECT_NEAR(v[1], v45[i], kTol) << i;
    v = At(w, -40, 170, t0 + 6 * i);
    EXPECT_NEAR(v[0], um40[i], kTol) << i;
    EXPECT_NEAR(v[1], vm40[i], kTol) << i;
  }
  // Half-way between steps 2 and 3, linear in time.
  auto v = At(w, 45, 330, t0 + 15);
  EXPECT_NEAR(v[0], 0.5 * (u45[2] + u45[3]), kTol);

  // 500 hPa: grib_ls -l 45,330,1 -w level=500 ...: u 23.44206238 (step 0), 33.99395752 (18)
  o.wind_level = "500hPa";
  auto c500 = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"), o);
  ASSERT_TRUE(c500.ok()) << c500.status();
  EXPECT_NEAR(At(*c500->fields.wind, 45, 330, t0)[0], 23.44206238, kTol);
  EXPECT_NEAR(At(*c500->fields.wind, 45, 330, t0 + 18)[0], 33.99395752, kTol);
}

TEST(GribReader, DefaultWindLevelOnAnIsobaricFileSaysThereIsNo10mWind) {
  auto c = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string m(c.status().message());
  EXPECT_THAT(m, HasSubstr("ecmwf_uv_5deg_4steps.grib1"));
  EXPECT_THAT(m, HasSubstr("no 10 m wind (10u/10v)"));
  EXPECT_THAT(m, HasSubstr("u (500hPa, 1000hPa), v (500hPa, 1000hPa)"));
  EXPECT_THAT(m, HasSubstr("wind level"));

  GribReadOptions o;
  o.wind_level = "850hPa";  // not in the file
  c = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"), o);
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("no 850hPa wind"));
  o.wind_level = "1000.0hPa";  // written the way the listing writes it: "1000hPa"
  c = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"), o);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->fields.wind->times_hours().size(), 4u);
  o.wind_level = "ground";
  c = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"), o);
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("wind level 'ground'"));
}

TEST(GribReader, SouthToNorthAndEastToWestScanningGiveTheSameValues) {
  // Derived from the 1000 hPa step-0 fields with grib_set -s swapScanningLat=1 (and, for the
  // GRIB2 copy, swapScanningLon=1): the data are reordered, so the values at a point do not
  // change. grib_ls -l 45,330,1 on either file: u -2.219116211, v 2.365112305.
  const double t = Hours("2019-05-08T12:00Z");
  GribReadOptions o;
  o.wind_level = "1000hPa";
  auto sn = ReadGribFile(Data("ecmwf_uv1000_5deg_south_north.grib1"), o);
  ASSERT_TRUE(sn.ok()) << sn.status();
  const LatLonGrid& g = sn->fields.wind->grid();
  EXPECT_DOUBLE_EQ(g.lat0_deg, -90);
  EXPECT_DOUBLE_EQ(g.dlat_deg, 5);
  EXPECT_DOUBLE_EQ(g.lon0_deg, 0);
  EXPECT_DOUBLE_EQ(g.dlon_deg, 5);
  EXPECT_TRUE(g.IsGlobal());
  auto v = At(*sn->fields.wind, 45, 330, t);
  EXPECT_NEAR(v[0], -2.219116211, kTol);
  EXPECT_NEAR(v[1], 2.365112305, kTol);
  EXPECT_NEAR(sn->fields.wind->value(0, 0, 27, 66), -2.219116211, kTol);  // row 27 = 45N

  auto snew = ReadGribFile(Data("ecmwf_uv1000_5deg_south_north_east_west.grib2"), o);
  ASSERT_TRUE(snew.ok()) << snew.status();
  EXPECT_EQ(snew->format, "grib2");
  const LatLonGrid& g2 = snew->fields.wind->grid();
  EXPECT_DOUBLE_EQ(g2.dlat_deg, 5);
  EXPECT_DOUBLE_EQ(g2.dlon_deg, 5);  // columns west to east although the file runs east to west
  EXPECT_DOUBLE_EQ(g2.lon0_deg, 0);
  v = At(*snew->fields.wind, 45, 330, t);
  EXPECT_NEAR(v[0], -2.219116211, kTol);
  EXPECT_NEAR(v[1], 2.365112305, kTol);
  // Every grid value of either file agrees with the north-to-south original.
  auto orig = ReadGribFile(Data("ecmwf_uv_5deg_4steps.grib1"), o);
  ASSERT_TRUE(orig.ok());
  const GriddedField& a = *orig->fields.wind;
  for (const GriddedField* b : {&*sn->fields.wind, &*snew->fields.wind}) {
    for (int comp = 0; comp < 2; ++comp)
      for (int r = 0; r < 37; ++r)
        for (int k = 0; k < 72; ++k)
          ASSERT_NEAR(a.value(0, comp, r, k), b->value(0, comp, 36 - r, k), 1e-4)
              << (b == &*sn->fields.wind ? "south-north" : "south-north east-west") << " " << r
              << " " << k;
  }
}

TEST(GribReader, WavesWithDirectionAndBitmapOnARegularGrid) {
  // Derived fixture: swh (GRIB2 10/0/3) and wvdir (10/0/4, NCEP's WVDIR) with a bitmap (a
  // "land" box 40-55N 0-30E), the 6 h step first in the file.
  auto c = ReadGribFile(Data("derived_waves_hs_wvdir_5deg_bitmap.grib2"));
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->fields.waves.has_value());
  const GriddedField& f = *c->fields.waves;
  EXPECT_EQ(f.components(), 2);
  const double t0 = Hours("2019-05-08T12:00Z");
  ASSERT_EQ(f.times_hours().size(), 2u);
  EXPECT_DOUBLE_EQ(f.times_hours()[0], t0);  // sorted although the file has step 6 first
  EXPECT_DOUBLE_EQ(f.times_hours()[1], t0 + 6);
  EXPECT_THAT(c->notes, testing::Contains(HasSubstr("direction of wind waves")));
  // grib_ls -l 45,330,1 -F %.10g -p shortName,step derived_waves_hs_wvdir_5deg_bitmap.grib2
  //   swh 0.5103050768 (0) 0.8373093605 (6); wvdir 136.82425 (0) 111.1011249 (6)
  auto v = At(f, 45, 330, t0);
  EXPECT_NEAR(v[0], 0.5103050768, kTol);
  EXPECT_NEAR(v[1], 136.82425, 1e-3);
  v = At(f, 45, 330, t0 + 6);
  EXPECT_NEAR(v[0], 0.8373093605, kTol);
  EXPECT_NEAR(v[1], 111.1011249, 1e-3);
  // grib_ls -l -40,170,1 ...: swh 3.407033592 (0), wvdir 10.5039375 (0)
  v = At(f, -40, 170, t0);
  EXPECT_NEAR(v[0], 3.407033592, kTol);
  EXPECT_NEAR(v[1], 10.5039375, 1e-3);
  // grib_ls -l 50,10,1 ...: 9999 (missing) for both, at both steps.
  EXPECT_FALSE(HasData(f, 50, 10, t0));
  EXPECT_FALSE(HasData(f, 52, 12, t0 + 3));
  EXPECT_TRUE(std::isnan(f.value(0, 0, 8, 2)));  // 50N 10E
  EXPECT_TRUE(std::isnan(f.value(1, 1, 8, 2)));
  // A point whose bilinear square touches the box has no data either; one clear of it does.
  EXPECT_FALSE(HasData(f, 57, 2, t0));
  EXPECT_TRUE(HasData(f, 61, 2, t0));
}

TEST(GribReader, SurfaceCurrentsDiscipline10Category1) {
  // Derived fixture: ocu/ocv (GRIB2 10/1/2 and 10/1/3, NCEP UOGRD/VOGRD) at the ocean surface,
  // with a bitmap, messages out of time order.
  auto c = ReadGribFile(Data("derived_currents_5deg_bitmap.grib2"));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_FALSE(c->fields.wind.has_value());
  ASSERT_TRUE(c->fields.currents.has_value());
  EXPECT_THAT(c->notes, testing::Contains(HasSubstr("no wind at 10m")));
  const GriddedField& f = *c->fields.currents;
  const double t0 = Hours("2019-05-08T12:00Z");
  ASSERT_EQ(f.times_hours().size(), 2u);
  // grib_ls -l 45,330,1 -F %.10g -p shortName,step derived_currents_5deg_bitmap.grib2
  //   ocu -0.1109647155 (0) -0.2418025732 (6); ocv 0.1182590127 (0) 0.09330534935 (6)
  auto v = At(f, 45, 330, t0);
  EXPECT_NEAR(v[0], -0.1109647155, kTol);
  EXPECT_NEAR(v[1], 0.1182590127, kTol);
  v = At(f, 45, 330, t0 + 6);
  EXPECT_NEAR(v[0], -0.2418025732, kTol);
  EXPECT_NEAR(v[1], 0.09330534935, kTol);
  // grib_ls -l -40,170,1 ...: ocu -0.1136502624 (0), ocv -0.6373465061 (6)
  EXPECT_NEAR(At(f, -40, 170, t0)[0], -0.1136502624, kTol);
  EXPECT_NEAR(At(f, -40, 170, t0 + 6)[1], -0.6373465061, kTol);
  EXPECT_FALSE(HasData(f, 50, 10, t0));
}

TEST(GribReader, MixedEditionsInOneFile) {
  // GRIB1 wind then GRIB2 waves, concatenated: format "grib1+grib2", both fields.
  const wxroute::testing_support::ScopedTempDir tmp;
  const std::string path = tmp.File("grib_reader_mixed.grib");
  {
    std::ofstream out(path, std::ios::binary);
    for (const char* name :
         {"ecmwf_uv1000_5deg_south_north.grib1", "derived_waves_hs_wvdir_5deg_bitmap.grib2"}) {
      std::ifstream in(Data(name), std::ios::binary);
      out << in.rdbuf();
    }
  }
  GribReadOptions o;
  o.wind_level = "1000hPa";
  auto c = ReadGribFile(path, o);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->format, "grib1+grib2");
  EXPECT_TRUE(c->fields.wind.has_value());
  EXPECT_TRUE(c->fields.waves.has_value());
}

TEST(GribReader, ListGribVariablesOnEachFile) {
  auto gfs = ListGribVariables(Data("gfs_1p00_2023060112_f000.grib2"));
  ASSERT_TRUE(gfs.ok()) << gfs.status();
  ASSERT_EQ(gfs->size(), 2u);
  const GribVariable* u = Find(*gfs, "10u", "10m");
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(u->edition, 2);
  EXPECT_EQ(u->grid_type, "regular_ll");
  EXPECT_EQ(u->nlat, 181);
  EXPECT_EQ(u->nlon, 360);
  EXPECT_EQ(u->units, "m s**-1");
  EXPECT_THAT(u->times_hours, testing::ElementsAre(Hours("2023-06-01T12:00Z")));
  EXPECT_NE(Find(*gfs, "10v", "10m"), nullptr);

  auto wave = ListGribVariables(Data("ecmwf_wave_swh_reduced_ll.grib2"));
  ASSERT_TRUE(wave.ok()) << wave.status();
  ASSERT_EQ(wave->size(), 1u);
  EXPECT_EQ((*wave)[0].short_name, "swh");
  EXPECT_EQ((*wave)[0].level, "meanSea");
  EXPECT_EQ((*wave)[0].grid_type, "reduced_ll");
  EXPECT_EQ((*wave)[0].nlat, 501);
  EXPECT_EQ((*wave)[0].nlon, 1000);
  EXPECT_EQ((*wave)[0].units, "m");

  auto uv = ListGribVariables(Data("ecmwf_uv_5deg_4steps.grib1"));
  ASSERT_TRUE(uv.ok()) << uv.status();
  ASSERT_EQ(uv->size(), 4u);
  EXPECT_EQ((*uv)[0].short_name, "u");
  EXPECT_EQ((*uv)[0].level, "500hPa");
  EXPECT_EQ((*uv)[0].edition, 1);
  const GribVariable* u1000 = Find(*uv, "u", "1000hPa");
  ASSERT_NE(u1000, nullptr);
  const double t0 = Hours("2019-05-08T12:00Z");
  EXPECT_THAT(u1000->times_hours, testing::ElementsAre(t0, t0 + 6, t0 + 12, t0 + 18));
  EXPECT_NE(Find(*uv, "v", "500hPa"), nullptr);
  EXPECT_NE(Find(*uv, "v", "1000hPa"), nullptr);

  auto waves = ListGribVariables(Data("derived_waves_hs_wvdir_5deg_bitmap.grib2"));
  ASSERT_TRUE(waves.ok());
  ASSERT_NE(Find(*waves, "wvdir", "surface"), nullptr);
  EXPECT_EQ(Find(*waves, "wvdir", "surface")->units, "Degree true");
  auto cur = ListGribVariables(Data("derived_currents_5deg_bitmap.grib2"));
  ASSERT_TRUE(cur.ok());
  EXPECT_NE(Find(*cur, "ocu", "oceanSurface"), nullptr);
  EXPECT_NE(Find(*cur, "ocv", "oceanSurface"), nullptr);

  // Any grid type is listed, even one ReadGribFile refuses.
  auto gg = ListGribVariables(Data("reduced_gg_10uv.grib2"));
  ASSERT_TRUE(gg.ok()) << gg.status();
  ASSERT_EQ(gg->size(), 2u);
  EXPECT_EQ((*gg)[0].grid_type, "reduced_gg");
  EXPECT_EQ((*gg)[0].nlat, 64);
}

TEST(GribReader, ReducedGaussianIsRefusedNamingTheGridAndFile) {
  auto c = ReadGribFile(Data("reduced_gg_10uv.grib2"));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(c.status().message(), HasSubstr("reduced_gg_10uv.grib2"));
  EXPECT_THAT(c.status().message(), HasSubstr("'reduced_gg' grid"));
}

// Bad input: a clear error naming the file and the problem, never a crash.
struct BadCase {
  const char* file;
  const char* wind_level;
  absl::StatusCode code;
  const char* says;
  bool listing_fails;  // ListGribVariables fails too (the file cannot be read at all)
};

class GribBadInput : public testing::TestWithParam<BadCase> {};

TEST_P(GribBadInput, IsAClearError) {
  const BadCase& b = GetParam();
  GribReadOptions o;
  o.wind_level = b.wind_level;
  auto c = ReadGribFile(Data(b.file), o);
  ASSERT_FALSE(c.ok()) << b.file;
  EXPECT_EQ(c.status().code(), b.code) << c.status();
  EXPECT_THAT(c.status().message(), HasSubstr(b.file));
  EXPECT_THAT(c.status().message(), HasSubstr(b.says));
  auto vars = ListGribVariables(Data(b.file));
  EXPECT_EQ(vars.ok(), !b.listing_fails) << b.file;
  if (b.listing_fails) {
    EXPECT_EQ(vars.status().code(), b.code);
    EXPECT_THAT(vars.status().message(), HasSubstr(b.file));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Files, GribBadInput,
    testing::Values(
        BadCase{"no_such_file.grib2", "10m", absl::StatusCode::kNotFound, "does not exist", true},
        BadCase{"bad_empty.grib2", "10m", absl::StatusCode::kInvalidArgument, "is empty", true},
        BadCase{"bad_not_grib.grib2", "10m", absl::StatusCode::kInvalidArgument, "not a GRIB file",
                true},
        // head -c 30000 of ecmwf_uv_5deg_4steps.grib1: five whole messages, the sixth cut.
        BadCase{"bad_truncated.grib1", "1000hPa", absl::StatusCode::kInvalidArgument, "truncated",
                true},
        // head -c 3000 of a 5524-byte GRIB2 message.
        BadCase{"bad_truncated_first_message.grib2", "1000hPa", absl::StatusCode::kInvalidArgument,
                "truncated", true},
        BadCase{"bad_no_usable_variables.grib1", "1000hPa", absl::StatusCode::kInvalidArgument,
                "t (1000hPa), r (1000hPa)", false},
        BadCase{"bad_duplicate_step.grib1", "1000hPa", absl::StatusCode::kInvalidArgument,
                "u (1000hPa) appears more than once for 2019-05-08T12:00Z", false},
        BadCase{"bad_uv_different_grids.grib1", "10m", absl::StatusCode::kInvalidArgument,
                "different grids", false},
        BadCase{"bad_uv_different_times.grib1", "10m", absl::StatusCode::kInvalidArgument,
                "different time axes", false}),
    [](const testing::TestParamInfo<BadCase>& param_info) {
      std::string n = param_info.param.file;
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

TEST(GribReader, NoUsableVariablesListsWhatTheFileHolds) {
  auto c = ReadGribFile(Data("bad_no_usable_variables.grib1"));
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("holds nothing usable"));
  EXPECT_THAT(c.status().message(), HasSubstr("it holds t (1000hPa), r (1000hPa)"));
  // A directory is not a GRIB file.
  c = ReadGribFile(std::string(WXROUTE_TEST_DATA_DIR) + "/weather");
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(), HasSubstr("is a directory"));
}

TEST(GribUnits, KnownUnitsConvertUnknownOnesAreRefused) {
  // The table both readers use (core/weather/weather_units.h), with GRIB's own spellings.
  using Q = WeatherQuantity;
  EXPECT_DOUBLE_EQ(*WeatherUnitFactorOrError(Q::kSpeed, "m s**-1"), 1.0);
  EXPECT_DOUBLE_EQ(*WeatherUnitFactorOrError(Q::kSpeed, "m/s"), 1.0);
  EXPECT_NEAR(*WeatherUnitFactorOrError(Q::kSpeed, "knots"), 0.514444, 1e-6);
  EXPECT_NEAR(*WeatherUnitFactorOrError(Q::kSpeed, " kt "), 0.514444, 1e-6);
  EXPECT_DOUBLE_EQ(*WeatherUnitFactorOrError(Q::kLength, "m"), 1.0);
  EXPECT_DOUBLE_EQ(*WeatherUnitFactorOrError(Q::kLength, "cm"), 0.01);
  EXPECT_DOUBLE_EQ(*WeatherUnitFactorOrError(Q::kDirection, "Degree true"), 1.0);
  EXPECT_DOUBLE_EQ(*WeatherUnitFactorOrError(Q::kDirection, "degree true"), 1.0);
  EXPECT_NEAR(*WeatherUnitFactorOrError(Q::kDirection, "radians"), 57.29578, 1e-4);
  auto bad = WeatherUnitFactorOrError(Q::kSpeed, "furlongs per fortnight");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("furlongs per fortnight"));
  EXPECT_FALSE(WeatherUnitFactorOrError(Q::kLength, "m s**-1").ok());  // a speed is not a height
  EXPECT_FALSE(WeatherUnitFactorOrError(Q::kDirection, "m").ok());
}

TEST(GribRegrid, ReducedRowInterpolatesLinearlyAndNeverThroughMissing) {
  using grib_internal::RegridReducedRow;
  const float nan = std::nanf("");
  // A global row of 4 points (0, 90, 180, 270) onto 8 columns of 45 degrees.
  const double lons[4] = {0, 90, 180, 270};
  const float vals[4] = {0, 10, nan, 30};
  float out[8];
  RegridReducedRow(lons, vals, 4, true, 0, 45, 8, out);
  EXPECT_FLOAT_EQ(out[0], 0);
  EXPECT_FLOAT_EQ(out[1], 5);
  EXPECT_FLOAT_EQ(out[2], 10);
  EXPECT_TRUE(std::isnan(out[3]));  // between 10 and missing
  EXPECT_TRUE(std::isnan(out[4]));  // the missing point itself
  EXPECT_TRUE(std::isnan(out[5]));
  EXPECT_FLOAT_EQ(out[6], 30);
  EXPECT_FLOAT_EQ(out[7], 15);  // wraps: half-way from 30 (270) to 0 (360)
  // A regional row from 10 to 20 (3 points) onto 5 columns 8..24 by 4: outside is missing.
  const double rl[3] = {10, 15, 20};
  const float rv[3] = {1, 2, 3};
  float ro[5];
  RegridReducedRow(rl, rv, 3, false, 8, 4, 5, ro);
  EXPECT_TRUE(std::isnan(ro[0]));  // 8
  EXPECT_FLOAT_EQ(ro[1], 1.4f);    // 12
  EXPECT_FLOAT_EQ(ro[2], 2.2f);    // 16
  EXPECT_FLOAT_EQ(ro[3], 3.0f);    // 20, the last point
  EXPECT_TRUE(std::isnan(ro[4]));  // 24
  // Empty row and a one-point (polar) row.
  RegridReducedRow(lons, vals, 0, true, 0, 45, 8, out);
  for (float x : out) EXPECT_TRUE(std::isnan(x));
  RegridReducedRow(lons, vals + 1, 1, true, 0, 45, 8, out);
  for (float x : out) EXPECT_FLOAT_EQ(x, 10);
}

}  // namespace
}  // namespace wxroute
