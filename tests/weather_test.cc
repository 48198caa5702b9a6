// Gridded fields, uniform weather and the synthetic generator.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/units.h"
#include "core/weather/gridded_field.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/synthetic_weather.h"
#include "core/weather/weather_spec.h"

namespace wxroute {
namespace {

// A field whose value is a linear function of lat, lon and time: bilinear and linear
// interpolation must reproduce it exactly (up to float storage).
GriddedField LinearField(LatLonGrid g, std::vector<double> times) {
  std::vector<float> v;
  for (double t : times)
    for (int c = 0; c < 2; ++c)
      for (int r = 0; r < g.nlat; ++r)
        for (int k = 0; k < g.nlon; ++k) {
          const double lat = g.lat0_deg + r * g.dlat_deg, col = k;
          v.push_back(static_cast<float>((c + 1) * (0.5 * lat + 0.25 * col + 0.1 * t)));
        }
  return *GriddedField::Create("linear", g, times, 2, std::move(v));
}

TEST(GriddedField, BilinearAndLinearInTimeAreExactOnALinearField) {
  LatLonGrid g{-20, 1, 11, 170, 1, 21};  // lat -20..-10, lon 170..190 (crosses 180)
  const GriddedField f = LinearField(g, {0, 6, 12});
  double out[2];
  ASSERT_TRUE(f.Sample(-14.5, 175.25, 3.0, TimeInterpolation::kLinear, out));
  EXPECT_NEAR(out[0], 0.5 * -14.5 + 0.25 * 5.25 + 0.3, 1e-5);
  EXPECT_NEAR(out[1], 2 * (0.5 * -14.5 + 0.25 * 5.25 + 0.3), 1e-5);
  // East of the antimeridian, written as -175: column 15.
  ASSERT_TRUE(f.Sample(-12, -175, 12.0, TimeInterpolation::kLinear, out));
  EXPECT_NEAR(out[0], 0.5 * -12 + 0.25 * 15 + 1.2, 1e-5);
  // Nearest in time: 3.1 h takes the 6 h step, 2.9 h the 0 h step.
  ASSERT_TRUE(f.Sample(-12, 171, 3.1, TimeInterpolation::kNearest, out));
  EXPECT_NEAR(out[0], 0.5 * -12 + 0.25 + 0.6, 1e-5);
  ASSERT_TRUE(f.Sample(-12, 171, 2.9, TimeInterpolation::kNearest, out));
  EXPECT_NEAR(out[0], 0.5 * -12 + 0.25, 1e-5);
}

TEST(GriddedField, NoDataOutsideSpaceAndTimeNeverTheLastStep) {
  LatLonGrid g{-20, 1, 11, 170, 1, 21};
  const GriddedField f = LinearField(g, {0, 6, 12});
  double out[2];
  EXPECT_TRUE(f.Sample(-15, 175, 12.0, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f.Sample(-15, 175, 12.001, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f.Sample(-15, 175, 12.001, TimeInterpolation::kNearest, out));
  EXPECT_FALSE(f.Sample(-15, 175, -0.001, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f.Sample(-20.01, 175, 1, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f.Sample(-9.99, 175, 1, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f.Sample(-15, 169.9, 1, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f.Sample(-15, -169.9, 1, TimeInterpolation::kLinear, out));  // 190.1 E
  EXPECT_TRUE(f.Sample(-15, -170, 1, TimeInterpolation::kLinear, out));     // 190 E, last column
  EXPECT_FALSE(f.Sample(-15, 175, std::nan(""), TimeInterpolation::kLinear, out));
}

TEST(GriddedField, MissingValuesAreMaskedNotInterpolated) {
  LatLonGrid g{0, 1, 3, 0, 1, 3};
  std::vector<float> v(9, 1.0f);
  v[4] = std::nanf("");  // the centre point
  auto f = GriddedField::Create("masked", g, {0.0}, 1, v);
  ASSERT_TRUE(f.ok());
  double out[1];
  EXPECT_FALSE(f->Sample(0.5, 0.5, 0, TimeInterpolation::kLinear, out));
  EXPECT_FALSE(f->Sample(1.0, 1.0, 0, TimeInterpolation::kLinear, out));
  // On a grid point next to the masked one: the masked value has no weight.
  ASSERT_TRUE(f->Sample(0.0, 0.0, 0, TimeInterpolation::kLinear, out));
  EXPECT_EQ(out[0], 1.0);
  ASSERT_TRUE(f->Sample(0.0, 0.5, 0, TimeInterpolation::kLinear, out));
  EXPECT_EQ(out[0], 1.0);
}

TEST(GriddedField, GlobalGridWrapsAndDescendingLatitudes) {
  LatLonGrid g{90, -10, 19, 0, 10, 36};  // 90 N to 90 S, 0..350 E
  std::vector<float> v;
  for (int r = 0; r < 19; ++r)
    for (int k = 0; k < 36; ++k)
      v.push_back(static_cast<float>(k == 0 ? 0.0 : (k == 35 ? 10.0 : 5.0)));
  auto f = GriddedField::Create("global", g, {0.0}, 1, v);
  ASSERT_TRUE(f.ok());
  double out[1];
  ASSERT_TRUE(f->Sample(45, 355, 0, TimeInterpolation::kLinear, out));  // between 350 and 360=0
  EXPECT_NEAR(out[0], 5.0, 1e-6);
  ASSERT_TRUE(f->Sample(-45, -5, 0, TimeInterpolation::kLinear, out));
  EXPECT_NEAR(out[0], 5.0, 1e-6);
}

// Find + SampleAt of some components is Sample's answer for them, bit for bit.
TEST(GriddedField, FindThenSampleAtIsSample) {
  const LatLonGrid g{-20, 0.5, 9, 170, 0.5, 11};
  const GriddedField f = LinearField(g, {0, 6, 12});
  for (double t : {0.0, 2.5, 6.0, 11.9, 12.0}) {
    for (double lat = -20; lat <= -16; lat += 0.37) {
      for (double lon = 170; lon <= 175; lon += 0.41) {
        for (TimeInterpolation interp : {TimeInterpolation::kLinear, TimeInterpolation::kNearest}) {
          double whole[2], second = 0;
          FieldPoint p;
          ASSERT_TRUE(f.Sample(lat, lon, t, interp, whole));
          ASSERT_TRUE(f.Find(lat, lon, t, interp, &p));
          ASSERT_TRUE(f.SampleAt(p, 1, 1, &second));
          EXPECT_EQ(second, whole[1]);
        }
      }
    }
  }
  FieldPoint p;
  EXPECT_FALSE(f.Find(-21, 171, 1, TimeInterpolation::kLinear, &p));   // outside the grid
  EXPECT_FALSE(f.Find(-18, 171, 13, TimeInterpolation::kLinear, &p));  // after the last step
  EXPECT_TRUE(f.SameAxes(LinearField(g, {0, 6, 12})));
  EXPECT_FALSE(f.SameAxes(LinearField(g, {0, 6, 13})));
  EXPECT_FALSE(f.SameAxes(LinearField({-20, 0.5, 9, 170.25, 0.5, 11}, {0, 6, 12})));
}

// Wind, waves and currents sampled together (sharing the wind's location where a field is on
// the wind's axes) give each field's own answer; without the wave direction Hs is the same and
// the direction NaN.
TEST(GriddedWeather, FieldsOnAndOffTheWindsAxesSampleAsTheirOwn) {
  const LatLonGrid g{-20, 0.5, 9, 170, 0.5, 11};
  const std::vector<double> times{0, 6, 12};
  for (bool waves_on_wind_axes : {true, false}) {
    const LatLonGrid wave_grid = waves_on_wind_axes ? g : LatLonGrid{-20.5, 1.0, 6, 169.5, 1.0, 8};
    // Waves: Hs and a direction 10..100 degrees; one Hs missing.
    std::vector<float> wv;
    for (size_t t = 0; t < times.size(); ++t)
      for (int c = 0; c < 2; ++c)
        for (int r = 0; r < wave_grid.nlat; ++r)
          for (int k = 0; k < wave_grid.nlon; ++k)
            wv.push_back(c == 0 ? float(0.5 + 0.1 * r + 0.05 * k + 0.01 * t)
                                : float(10 + 10 * ((r + k + t) % 10)));
    wv[size_t(2) * wave_grid.nlon + 3] = std::nanf("");  // Hs at step 0, row 2, column 3
    const GriddedField wind = LinearField(g, times);
    const GriddedField current = LinearField(g, times);
    const GriddedField waves = *GriddedField::Create("waves", wave_grid, times, 2, wv);
    auto w = GriddedWeather::Create("test", wind, waves, current);
    ASSERT_TRUE(w.ok()) << w.status();
    int samples = 0, missing = 0;
    for (double t : {0.0, 3.0, 6.0, 12.0}) {
      for (double lat = -19.9; lat <= -16.1; lat += 0.29) {
        for (double lon = 170.1; lon <= 174.9; lon += 0.31) {
          WeatherSample with_dir, without;
          const bool a = w->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &with_dir);
          const bool b =
              w->Sample(lat, lon, t, TimeInterpolation::kLinear,
                        {.waves = true, .currents = true, .wave_direction = false}, &without);
          double wind_uv[2], hs_dir[2], cur_uv[2];
          const bool own = wind.Sample(lat, lon, t, TimeInterpolation::kLinear, wind_uv) &&
                           waves.Sample(lat, lon, t, TimeInterpolation::kLinear, hs_dir) &&
                           current.Sample(lat, lon, t, TimeInterpolation::kLinear, cur_uv);
          ASSERT_EQ(a, own);
          ASSERT_EQ(b, own);
          if (!own) {
            ++missing;
            continue;
          }
          ++samples;
          EXPECT_EQ(with_dir.wind_u_mps, wind_uv[0]);
          EXPECT_EQ(with_dir.wind_v_mps, wind_uv[1]);
          EXPECT_EQ(with_dir.hs_m, std::max(0.0, hs_dir[0]));
          EXPECT_EQ(without.hs_m, with_dir.hs_m);
          EXPECT_EQ(with_dir.current_u_mps, cur_uv[0]);
          EXPECT_EQ(without.current_v_mps, cur_uv[1]);
          EXPECT_TRUE(std::isfinite(with_dir.wave_from_deg));
          EXPECT_TRUE(std::isnan(without.wave_from_deg));
        }
      }
    }
    EXPECT_GT(samples, 500);
    EXPECT_GT(missing, 0);  // around the missing Hs
  }
}

TEST(GriddedField, RejectsBadShapes) {
  EXPECT_FALSE(GriddedField::Create("x", {0, 1, 1, 0, 1, 3}, {0.0}, 1, std::vector<float>(3)).ok());
  EXPECT_FALSE(
      GriddedField::Create("x", {0, 1, 2, 0, 1, 2}, {1.0, 0.0}, 1, std::vector<float>(8)).ok());
  EXPECT_FALSE(GriddedField::Create("x", {0, 1, 2, 0, 1, 2}, {0.0}, 1, std::vector<float>(5)).ok());
}

TEST(Conventions, WindFromAndCurrentTowards) {
  double u = 0, v = 0;
  // A wind from the east blows towards the west: u < 0.
  WindComponentsFromSpeedDirection(10, 90, &u, &v);
  EXPECT_NEAR(u, -10 / kKnotsPerMps, 1e-12);
  EXPECT_NEAR(v, 0, 1e-12);
  EXPECT_NEAR(FromDirectionDeg(u, v), 90, 1e-9);
  // A north wind (from 0) blows towards the south.
  WindComponentsFromSpeedDirection(10, 0, &u, &v);
  EXPECT_NEAR(v, -10 / kKnotsPerMps, 1e-12);
  EXPECT_NEAR(TowardsDirectionDeg(0, 1), 0, 1e-12);
  EXPECT_NEAR(TowardsDirectionDeg(1, 0), 90, 1e-12);
  EXPECT_NEAR(kKnotsPerMps, 1.943844, 1e-6);
}

TEST(UniformWeather, SamplesEverywhereAndAlways) {
  UniformWeather w(12, 270, 1.5, 0.5, 0);
  WeatherSample s;
  ASSERT_TRUE(w.Sample(-80, 200, 1e6, TimeInterpolation::kLinear, {}, &s));
  EXPECT_NEAR(s.wind_u_mps, 12 / kKnotsPerMps, 1e-12);  // from the west: towards east
  EXPECT_TRUE(s.has_waves);
  EXPECT_EQ(s.hs_m, 1.5);
  EXPECT_TRUE(s.has_current);
  // The same sample at the poles, on both sides of the antimeridian, in either longitude
  // convention, long before and long after.
  for (double lat : {-90.0, -45.5, 0.0, 33.3, 90.0}) {
    for (double lon : {-180.0, -0.5, 0.0, 179.99, 180.0, 359.9}) {
      for (double t : {-1e6, 0.0, 12.5, 1e6}) {
        WeatherSample x;
        ASSERT_TRUE(w.Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &x))
            << lat << " " << lon << " " << t;
        EXPECT_EQ(x.wind_u_mps, s.wind_u_mps) << lat << " " << lon << " " << t;
        EXPECT_EQ(x.wind_v_mps, s.wind_v_mps) << lat << " " << lon << " " << t;
        EXPECT_EQ(x.hs_m, s.hs_m);
        EXPECT_EQ(x.has_current, s.has_current);
      }
    }
  }
  ASSERT_TRUE(w.Sample(0, 0, 0, TimeInterpolation::kLinear, {false, false}, &s));
  EXPECT_FALSE(s.has_waves);
  EXPECT_FALSE(s.has_current);
}

SyntheticWeatherSpec Spec(uint64_t seed) {
  SyntheticWeatherSpec s;
  s.seed = seed;
  s.region = {-25, -5, -178, -145};
  s.begin_hours = 0;
  s.end_hours = 240;
  return s;
}

TEST(SyntheticWeather, DeterministicPerSeedAndPlausible) {
  auto a = MakeSyntheticWeather(Spec(7));
  auto b = MakeSyntheticWeather(Spec(7));
  auto c = MakeSyntheticWeather(Spec(8));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  WeatherSample sa, sb, sc;
  double max_tws = 0, min_tws = 1e9, max_hs = 0;
  int differ = 0;
  for (double t = 0; t <= 240; t += 7.3) {
    for (double lat = -24; lat <= -6; lat += 3.1) {
      for (double lon = -177; lon <= -146; lon += 4.7) {
        ASSERT_TRUE((*a)->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &sa));
        ASSERT_TRUE((*b)->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &sb));
        ASSERT_TRUE((*c)->Sample(lat, lon, t, TimeInterpolation::kLinear, {}, &sc));
        EXPECT_EQ(sa.wind_u_mps, sb.wind_u_mps);
        EXPECT_EQ(sa.hs_m, sb.hs_m);
        differ += sa.wind_u_mps != sc.wind_u_mps;
        const double tws = std::hypot(sa.wind_u_mps, sa.wind_v_mps) * kKnotsPerMps;
        max_tws = std::max(max_tws, tws);
        min_tws = std::min(min_tws, tws);
        max_hs = std::max(max_hs, sa.hs_m);
        EXPECT_TRUE(sa.has_waves && sa.has_current);
        EXPECT_GT(sa.hs_m, 0.5);
        EXPECT_LT(std::hypot(sa.current_u_mps, sa.current_v_mps) * kKnotsPerMps, 1.0);
      }
    }
  }
  EXPECT_GT(differ, 100);
  EXPECT_GT(max_tws, 12);  // trades with disturbances: a real range of wind
  EXPECT_LT(max_tws, 45);
  EXPECT_LT(min_tws, 12);
  EXPECT_LT(max_hs, 8);
  // No data after the end of the period.
  EXPECT_FALSE((*a)->Sample(-15, -160, 241, TimeInterpolation::kLinear, {}, &sa));
}

TEST(WeatherSpec, ParsesAndRefusesClearly) {
  const BoundingBox box{-20, -10, -175, -150};
  EXPECT_TRUE(MakeWeatherFromSpec("uniform:tws=10,twd=90", box, 0).ok());
  EXPECT_TRUE(MakeWeatherFromSpec("uniform:tws=10,twd=90,hs=2,cu=0.5,cv=-0.2", box, 0).ok());
  EXPECT_TRUE(MakeWeatherFromSpec("synthetic:seed=3,days=5", box, 0).ok());
  EXPECT_THAT(MakeWeatherFromSpec("uniform:tws=10", box, 0).status().message(),
              testing::HasSubstr("needs tws and twd"));
  EXPECT_THAT(MakeWeatherFromSpec("uniform:tws=x,twd=1", box, 0).status().message(),
              testing::HasSubstr("not a number"));
  EXPECT_THAT(MakeWeatherFromSpec("uniform:tws=1,twd=1,cu=1", box, 0).status().message(),
              testing::HasSubstr("both cu and cv"));
  EXPECT_THAT(MakeWeatherFromSpec("grib:foo", box, 0).status().message(),
              testing::HasSubstr("not recognised"));
  EXPECT_THAT(MakeWeatherFromSpec("synthetic:seed=1,colour=2", box, 0).status().message(),
              testing::HasSubstr("unknown parameter"));
}

}  // namespace
}  // namespace wxroute
