// Beat and run angles stated in a route request (RouteRequest::angles, `--beat-angle`,
// `options.beat_angle_deg`) and the TWA range the answer reports as sailed (RouteResult::
// sailed_twa), docs/polars.md. A request angle is applied exactly as a polar file's stated angle
// (a "# wxroute beat" line): the same route to the last bit. In uniform wind dead upwind the
// exact route tacks at the polar's best VMG angle, found here by hand from the raw table
// (tests/exact_reference.h), so the sailed minimum is the beat angle within the hull tables'
// 0.5 degree step.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "core/polar/polar_hull.h"
#include "core/polar/polar_io.h"
#include "core/router/router.h"
#include "core/weather/gridded_weather.h"
#include "tests/exact_reference.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

const std::string kData = WXROUTE_DATA_DIR;

std::string ShippedText(const std::string& name) {
  std::ifstream in(kData + "/polars/" + name + ".csv", std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_FALSE(s.str().empty()) << name;
  return s.str();
}

Polar Parse(const std::string& text) {
  auto p = ParsePolarText(text, "first40-orgi.csv");
  EXPECT_TRUE(p.ok()) << p.status();
  return *p;
}

// Dead upwind: 120 nm due north into a 12 kn northerly, open sea, one grid.
RouteRequest Upwind(RequestAngles angles = {}) {
  RouteRequest r;
  r.start = {0.0, -30.0};
  r.finish = {2.0, -30.0};
  r.dn_nm = 10;
  r.error_bars = false;
  r.land.reset();
  r.angles = angles;
  return r;
}

const UniformWeather kNortherly(12, 0, std::nullopt, 0, 0);

// The TWA of the best upwind VMG at TWS 12 kn sailing nothing closer than `from_deg`, by hand
// from the raw table in 0.01 degree steps.
double BestUpwindVmgDeg(const Polar& polar, double from_deg) {
  const exact::Table raw{polar.twa_deg(), polar.tws_kn(), polar.speed_kn()};
  double best = -1, best_deg = from_deg;
  for (double t = from_deg; t <= 90; t += 0.01) {
    const double vmg = raw.Speed(t, 12) * std::cos(t * exact::kDeg);
    if (vmg > best) best = vmg, best_deg = t;
  }
  return best_deg;
}

TEST(PolarAngles, UpwindRouteTacksAtTheBeatAngleAndReportsIt) {
  const Polar polar = Parse(ShippedText("first40-orgi"));
  Router router;

  // The polar's own: it tabulates from 52 deg and its VMG falls beyond, so it tacks at 52.
  const double own = BestUpwindVmgDeg(polar, polar.twa_deg().front());
  EXPECT_NEAR(own, 52.0, 1e-9);
  auto plain = router.Solve(Upwind(), polar, kNortherly);
  ASSERT_TRUE(plain.ok()) << plain.status();
  ASSERT_TRUE(plain->route.reachable);
  ASSERT_TRUE(plain->sailed_twa.has_value());
  // The hull's headings come from its 0.5 degree tables.
  EXPECT_NEAR(plain->sailed_twa->min_deg, own, PolarHull::kStepDeg);
  EXPECT_NEAR(plain->sailed_twa->max_deg, own, PolarHull::kStepDeg);
  EXPECT_DOUBLE_EQ(plain->sailed_twa->tws_min_kn, 12);
  EXPECT_DOUBLE_EQ(plain->sailed_twa->tws_max_kn, 12);
  EXPECT_DOUBLE_EQ(plain->sailed_twa->polar_from_deg, 52);
  EXPECT_DOUBLE_EQ(plain->sailed_twa->polar_to_deg, 180);
  EXPECT_EQ(plain->sailed_twa->angles_source, "none");
  // Every leg tacks: both headings are counted.
  for (size_t i = 0; i + 1 < plain->route.waypoints.size(); ++i) {
    EXPECT_LT(plain->route.waypoints[i].share1, 1) << i;
  }

  // A request beat angle of 60 deg: the best VMG at or above it is at 60 (by hand), and the
  // route tacks there.
  const double beat = BestUpwindVmgDeg(polar, 60);
  EXPECT_NEAR(beat, 60.0, 1e-9);
  auto angled = router.Solve(Upwind({60, 0}), polar, kNortherly);
  ASSERT_TRUE(angled.ok()) << angled.status();
  ASSERT_TRUE(angled->route.reachable);
  const SailedTwa& t = *angled->sailed_twa;
  EXPECT_NEAR(t.min_deg, beat, PolarHull::kStepDeg);
  EXPECT_NEAR(t.max_deg, beat, PolarHull::kStepDeg);
  EXPECT_DOUBLE_EQ(t.polar_from_deg, 60);
  EXPECT_EQ(t.angles_source, "request");
  EXPECT_THAT(t.angles_note, HasSubstr("beat 60 deg from the request, at every TWS"));
  // Tacking wider upwind is slower: VMG cos(60) * p(60) against cos(52) * p(52).
  const exact::Table raw{polar.twa_deg(), polar.tws_kn(), polar.speed_kn()};
  const double ratio = (raw.Speed(52, 12) * std::cos(52 * exact::kDeg)) /
                       (raw.Speed(60, 12) * std::cos(60 * exact::kDeg));
  EXPECT_NEAR(angled->route.voyage_hours / plain->route.voyage_hours, ratio, 0.01 * ratio);
}

TEST(PolarAngles, RequestAngleIsAppliedAsAFileStatesIt) {
  const std::string text = ShippedText("first40-orgi");
  const Polar plain = Parse(text);
  const Polar file60 = Parse("# wxroute beat 60\n# wxroute run 150\n" + text);
  // A file stating other angles (45 is below its first row: a warning, still read): the request
  // replaces them at every TWS.
  const Polar file45 = Parse("# wxroute beat 45 46 47 48 49 50 51\n" + text);
  ASSERT_TRUE(file45.has_beat());

  auto from_request = WithRequestAngles(plain, {60, 150});
  ASSERT_TRUE(from_request.ok()) << from_request.status();
  EXPECT_EQ(from_request->angles().beat_deg, file60.angles().beat_deg);
  EXPECT_EQ(from_request->angles().run_deg, file60.angles().run_deg);
  auto over45 = WithRequestAngles(file45, {60, 150});
  ASSERT_TRUE(over45.ok()) << over45.status();
  EXPECT_EQ(over45->angles().beat_deg, file60.angles().beat_deg);
  // A request that states only the run angle keeps the file's beat angles.
  auto run_only = WithRequestAngles(file45, {0, 150});
  ASSERT_TRUE(run_only.ok());
  EXPECT_EQ(run_only->angles().beat_deg, file45.angles().beat_deg);
  EXPECT_EQ(run_only->angles().run_deg, std::vector<double>(plain.tws_kn().size(), 150.0));

  // A request stating one angle names the polar's other in the answer.
  {
    Router router;
    auto r = router.Solve(Upwind({0, 150}), file45, kNortherly);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->sailed_twa->angles_note,
              "run 150 deg from the request, at every TWS, in place of the polar's; beat 45-51 deg "
              "as the polar states it");
  }

  // The same route to the last bit, on a lattice that is not dead upwind (both tacks, reaches).
  RouteRequest r = Upwind();
  r.finish = {1.5, -29.0};
  const UniformWeather wind(14, 20, std::nullopt, 0, 0);
  Router router;
  auto by_file = router.Solve(r, file60, wind);
  ASSERT_TRUE(by_file.ok()) << by_file.status();
  ASSERT_TRUE(by_file->route.reachable);
  EXPECT_EQ(by_file->sailed_twa->angles_source, "polar");
  EXPECT_THAT(by_file->sailed_twa->angles_note, HasSubstr("beat 60 deg and run 150 deg"));
  r.angles = {60, 150};
  for (const Polar* p : {&plain, &file45}) {
    auto by_request = router.Solve(r, *p, wind);
    ASSERT_TRUE(by_request.ok()) << by_request.status();
    EXPECT_EQ(by_request->route.voyage_hours, by_file->route.voyage_hours);
    EXPECT_EQ(by_request->route.distance_nm, by_file->route.distance_nm);
    EXPECT_EQ(by_request->sailed_twa->min_deg, by_file->sailed_twa->min_deg);
    EXPECT_EQ(by_request->sailed_twa->angles_source, "request");
    EXPECT_GE(by_request->sailed_twa->min_deg, 60 - PolarHull::kStepDeg);
  }
  // Asked again (the cached polar and hull): the same answer.
  auto again = router.Solve(r, plain, wind);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->route.voyage_hours, by_file->route.voyage_hours);
}

TEST(PolarAngles, PlanBoundsTheRequestAngles) {
  struct Case {
    RequestAngles angles;
    const char* field;
    const char* allowed;
  };
  const Case cases[] = {
      {{95, 0}, "beat_angle_deg (--beat-angle) = 95", "within 20 to 90 degrees"},
      {{19.9, 0}, "beat_angle_deg (--beat-angle) = 19.9", "within 20 to 90 degrees"},
      {{-40, 0}, "beat_angle_deg", "within 20 to 90 degrees"},
      {{std::nan(""), 0}, "beat_angle_deg (--beat-angle) = nan", "within 20 to 90 degrees"},
      {{0, 85}, "run_angle_deg (--run-angle) = 85", "within 90 to 180 degrees"},
      {{0, 181}, "run_angle_deg (--run-angle) = 181", "within 90 to 180 degrees"},
      {{0, INFINITY}, "run_angle_deg (--run-angle) = inf", "within 90 to 180 degrees"},
      {{90, 90}, "run_angle_deg (--run-angle) = 90 is not above beat_angle_deg", "the larger"},
  };
  for (const Case& c : cases) {
    auto plan = Router::Plan(Upwind(c.angles));
    ASSERT_FALSE(plan.ok()) << c.field;
    EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(plan.status().message(), HasSubstr(c.field));
    EXPECT_THAT(plan.status().message(), HasSubstr(c.allowed));
    // Solve checks first too: no route, no crash.
    Router router;
    auto solved = router.Solve(Upwind(c.angles), Parse(ShippedText("first40-orgi")), kNortherly);
    EXPECT_EQ(solved.status().code(), absl::StatusCode::kInvalidArgument);
  }
  for (RequestAngles ok : {RequestAngles{20, 0}, RequestAngles{90, 0}, RequestAngles{0, 90},
                           RequestAngles{0, 180}, RequestAngles{45, 150}, RequestAngles{89, 90}}) {
    EXPECT_TRUE(Router::Plan(Upwind(ok)).ok()) << ok.beat_deg << " " << ok.run_deg;
  }
}

TEST(PolarAngles, RequestBeatAboveThePolarsRunAngleIsRefusedNamingTheField) {
  // The file's run angle is 80 at every TWS; a request beat of 85 cannot sit below it.
  const Polar p = Parse("# wxroute run 80\n" + ShippedText("first40-orgi"));
  Router router;
  auto solved = router.Solve(Upwind({85, 0}), p, kNortherly);
  ASSERT_FALSE(solved.ok());
  EXPECT_EQ(solved.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(solved.status().message(), HasSubstr("beat_angle_deg 85"));
  EXPECT_THAT(solved.status().message(), HasSubstr("not below the run angle 80"));
}

TEST(PolarAngles, SailableRangeAtATwsMatchesTheColumnsAndInterpolates) {
  for (const char* name : {"boeck-v2", "tongiaki", "first40-orgi", "first40-farr"}) {
    auto p = ReadPolarFile(kData + "/polars/" + name + ".csv");
    ASSERT_TRUE(p.ok()) << p.status();
    for (size_t j = 0; j < p->tws_kn().size(); ++j) {
      const Polar::TwaRange column = p->SailedRange(j);
      const Polar::TwaRange at = p->SailableRangeAt(p->tws_kn()[j]);
      EXPECT_EQ(at.from_deg, column.from_deg) << name << " " << j;
      EXPECT_EQ(at.to_deg, column.to_deg) << name << " " << j;
    }
    // Calm: nothing.
    EXPECT_EQ(p->SailableRangeAt(0).from_deg, -1) << name;
  }
  // A stated beat angle interpolates in TWS between the columns.
  const Polar p = Parse("# wxroute beat 40 42 44 46 48 50 60\n" + ShippedText("first40-orgi"));
  EXPECT_DOUBLE_EQ(p.SailableRangeAt(18).from_deg, 55);  // between 16 (50) and 20 (60)
  EXPECT_DOUBLE_EQ(p.SailableRangeAt(7).from_deg, 52);   // 41 < the first row, 52
}

}  // namespace
}  // namespace wxroute
