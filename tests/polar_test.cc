// Polar interpolation rules (docs/paper-method.md §3 item 4). Expected values are read by eye from
// the reference polars and interpolated by hand.
#include "core/polar/polar.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/polar/polar_hull.h"
#include "core/polar/polar_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

constexpr double kTol = 1e-9;
const std::string kTestPolars = std::string(WXROUTE_TEST_DATA_DIR) + "/polars/";
const char* const kReferencePolars[] = {"boeck_v2_annotated.csv", "tongiaki_vpp_annotated.csv",
                                        "first40_orgi.csv", "first_40_farr.csv"};

Polar Load(const std::string& file) {
  StatusOr<Polar> p = ReadPolarFile(kTestPolars + file);
  EXPECT_TRUE(p.ok()) << p.status();
  if (!p.ok()) return *Polar::Create("dummy", {0}, {0}, {0});
  return *std::move(p);
}

// first40_orgi.csv: TWA 52, 60, 75, 90, 110, 120, 135, 150; TWS 6, 8, 10, 12, 14, 16, 20.
class First40 : public ::testing::Test {
 protected:
  First40() : p_(Load("first40_orgi.csv")) {}
  Polar p_;
};

TEST_F(First40, TabulatedValues) {
  EXPECT_EQ(p_.SpeedKn(52, 6), 5.31);
  EXPECT_EQ(p_.SpeedKn(90, 10), 7.91);
  EXPECT_EQ(p_.SpeedKn(135, 20), 10.25);
  EXPECT_EQ(p_.max_speed_kn(), 10.25);
}

TEST_F(First40, BilinearByHand) {
  // TWA 67.5 (60..75), TWS 9 (8..10): (6.77 + 7.51 + 7.1 + 7.71) / 4.
  EXPECT_NEAR(p_.SpeedKn(67.5, 9), 7.2725, kTol);
  // Along TWA only: TWA 100 halfway between 90 (8.12) and 110 (8.47) at TWS 12.
  EXPECT_NEAR(p_.SpeedKn(100, 12), 8.295, kTol);
  // Along TWS only: TWS 11 halfway between 10 (7.71) and 12 (8.06) at TWA 75.
  EXPECT_NEAR(p_.SpeedKn(75, 11), 7.885, kTol);
  // TWA 54 = 1/4 of 52..60, TWS 18 = 1/2 of 16..20: row 52 (8.12 + 8.25) / 2 = 8.185,
  // row 60 (8.36 + 8.57) / 2 = 8.465, 8.185 + 0.25 * 0.28 = 8.255.
  EXPECT_NEAR(p_.SpeedKn(54, 18), 8.255, kTol);
}

TEST_F(First40, SymmetricPortAndStarboard) {
  for (double tws : {6.0, 8.0, 9.0, 15.0, 20.0}) {
    EXPECT_EQ(p_.SpeedKn(-60, tws), p_.SpeedKn(60, tws)) << tws;
    EXPECT_EQ(p_.SpeedKn(300, tws), p_.SpeedKn(60, tws)) << tws;
    EXPECT_EQ(p_.SpeedKn(420, tws), p_.SpeedKn(60, tws)) << tws;
    EXPECT_EQ(p_.SpeedKn(-300, tws), p_.SpeedKn(60, tws)) << tws;
    EXPECT_EQ(p_.SpeedKn(-180, tws), p_.SpeedKn(180, tws)) << tws;
  }
  EXPECT_EQ(p_.SpeedKn(-60, 8), 6.77);
  EXPECT_EQ(p_.SpeedKn(300, 8), 6.77);
  // Exactly symmetric at any angle, also between the table's angles.
  for (int k = 0; k <= 1800; ++k) {
    const double t = k * 0.1;
    ASSERT_EQ(p_.SpeedKn(-t, 11.3), p_.SpeedKn(t, 11.3)) << t;
    ASSERT_NEAR(p_.SpeedKn(360 - t, 11.3), p_.SpeedKn(t, 11.3), 1e-12) << t;
  }
}

TEST_F(First40, NoGoBelowFirstTwa) {
  EXPECT_EQ(p_.SpeedKn(40, 10), 0.0);
  EXPECT_EQ(p_.SpeedKn(-40, 10), 0.0);
  EXPECT_EQ(p_.SpeedKn(0, 10), 0.0);
  EXPECT_EQ(p_.SpeedKn(51.99, 20), 0.0);
  EXPECT_EQ(p_.SpeedKn(52, 10), 7.23);
}

TEST_F(First40, HoldsAboveLastTwa) {
  EXPECT_EQ(p_.SpeedKn(150, 12), 7.57);
  EXPECT_EQ(p_.SpeedKn(165, 12), 7.57);
  EXPECT_EQ(p_.SpeedKn(180, 12), 7.57);
  EXPECT_EQ(p_.SpeedKn(-170, 12), 7.57);
  // Between TWS columns too: TWS 13 at TWA 170 holds row 150: (7.57 + 8.03) / 2.
  EXPECT_NEAR(p_.SpeedKn(170, 13), 7.8, kTol);
}

TEST_F(First40, ClampedAboveMaxTws) {
  EXPECT_EQ(p_.SpeedKn(90, 20), 9.39);
  EXPECT_EQ(p_.SpeedKn(90, 35), 9.39);
  EXPECT_EQ(p_.SpeedKn(90, std::numeric_limits<double>::infinity()), 9.39);
  // TWA 67.5 at TWS 40: (8.57 + 9.19) / 2.
  EXPECT_NEAR(p_.SpeedKn(67.5, 40), 8.88, kTol);
}

TEST_F(First40, LinearToZeroBelowSmallestTws) {
  EXPECT_NEAR(p_.SpeedKn(90, 3), 3.025, kTol);     // 6.05 * 3/6
  EXPECT_NEAR(p_.SpeedKn(90, 1.5), 1.5125, kTol);  // 6.05 * 1.5/6
  EXPECT_NEAR(p_.SpeedKn(67.5, 3), 2.91, kTol);    // (5.66 + 5.98) / 2 * 3/6
  EXPECT_EQ(p_.SpeedKn(90, 0), 0.0);
  EXPECT_EQ(p_.SpeedKn(90, -2), 0.0);
  EXPECT_EQ(p_.SpeedKn(90, std::nan("")), 0.0);
}

TEST_F(First40, NonFiniteTwaIsZero) {
  EXPECT_EQ(p_.SpeedKn(std::nan(""), 10), 0.0);
  EXPECT_EQ(p_.SpeedKn(std::numeric_limits<double>::infinity(), 10), 0.0);
}

TEST(Polar, TableStartingAtTwsZeroIsUsedAsItStands) {
  // tongiaki_vpp_annotated.csv: TWS 0, 4, ...; TWA 90 row: 0, 2.53, ...
  const Polar p = Load("tongiaki_vpp_annotated.csv");
  EXPECT_NEAR(p.SpeedKn(90, 2), 1.265, kTol);
  EXPECT_EQ(p.SpeedKn(90, 0), 0.0);
  EXPECT_EQ(p.SpeedKn(0, 10), 0.0);  // the TWA 0 row of zeros
  // TWA 30 between the 0 row (zeros) and the 60 row (4.67 at TWS 10): 2.335.
  EXPECT_NEAR(p.SpeedKn(30, 10), 2.335, kTol);
}

TEST(Polar, BoeckBilinearByHand) {
  const Polar p = Load("boeck_v2_annotated.csv");
  // TWA 100 between 90 (5.832037) and 110 (6.22084) at TWS 9.720062.
  EXPECT_NEAR(p.SpeedKn(100, 9.720062), 6.0264385, kTol);
  // TWA 160 between 150 and 170 at TWS 17.49611: (8.748056 + 6.998445) / 2; above: holds 170.
  EXPECT_NEAR(p.SpeedKn(160, 17.49611), 7.8732505, kTol);
  EXPECT_EQ(p.SpeedKn(175, 17.49611), 6.998445);
}

// Regression: folding through Wrap180 rounded 36.7 down to 36.699999999999989, below the first
// tabulated angle, so the polar said "no-go" at its own first row.
TEST(Polar, FirstTabulatedAngleIsNotNoGo) {
  const StatusOr<Polar> p = Polar::Create("p", {36.7, 90}, {10}, {5, 6});
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->SpeedKn(36.7, 10), 5.0);
  EXPECT_EQ(p->SpeedKn(-36.7, 10), 5.0);
  EXPECT_EQ(p->SpeedKn(42.1, 10), p->SpeedKn(-42.1, 10));
  PolarCurve curve;
  p->CurveAtTws(10, 1.0, &curve);
  EXPECT_EQ(curve.SpeedKn(36.7), 5.0);
}

TEST(Polar, CreateValidates) {
  EXPECT_TRUE(Polar::Create("ok", {0, 90}, {0, 10}, {0, 0, 0, 5}).ok());
  struct Bad {
    std::vector<double> twa, tws, speed;
    const char* message_part;
  };
  const double nan = std::nan("");
  const Bad cases[] = {
      {{}, {10}, {}, "at least one TWA row"},
      {{90}, {}, {}, "at least one TWA row"},
      {{0, 90}, {10}, {1}, "1 speeds for 2 TWA x 1 TWS"},
      {{90, 60}, {10}, {1, 1}, "TWA axis must be strictly increasing"},
      {{60, 60}, {10}, {1, 1}, "TWA axis must be strictly increasing"},
      {{-1, 60}, {10}, {1, 1}, "outside 0-180"},
      {{60, 181}, {10}, {1, 1}, "outside 0-180"},
      {{nan}, {10}, {1}, "outside 0-180"},
      {{60}, {10, 10}, {1, 1}, "TWS axis must be strictly increasing"},
      {{60}, {-1, 10}, {1, 1}, ">= 0 kn"},
      {{60}, {10}, {-0.5}, "boat speed"},
      {{60}, {10}, {nan}, "boat speed"},
  };
  for (const Bad& c : cases) {
    const StatusOr<Polar> p = Polar::Create("bad", c.twa, c.tws, c.speed);
    ASSERT_FALSE(p.ok()) << c.message_part;
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(p.status().message()), HasSubstr(c.message_part));
  }
  std::vector<double> twa;
  for (int i = 0; i < 362; ++i) twa.push_back(i * 0.5);
  std::vector<double> speed(362, 1.0);
  EXPECT_THAT(std::string(Polar::Create("big", twa, {10}, speed).status().message()),
              HasSubstr("362 TWA rows; at most 361"));
  twa.pop_back();
  speed.pop_back();
  EXPECT_TRUE(Polar::Create("361", twa, {10}, speed).ok());
  std::vector<double> tws;
  for (int i = 0; i < 129; ++i) tws.push_back(i);
  EXPECT_THAT(
      std::string(
          Polar::Create("wide", {90}, tws, std::vector<double>(129, 1.0)).status().message()),
      HasSubstr("129 TWS columns; at most 128"));
  tws.pop_back();
  EXPECT_TRUE(Polar::Create("wide", {90}, tws, std::vector<double>(128, 1.0)).ok());
  // Stated angles: one per TWS, within 0-180, beat below run.
  EXPECT_THAT(
      std::string(
          Polar::Create("a", {0, 90}, {6, 10}, {0, 0, 5, 6}, {{40}, {}}).status().message()),
      HasSubstr("1 beat angles for 2 TWS columns"));
  EXPECT_THAT(
      std::string(
          Polar::Create("a", {0, 90}, {6, 10}, {0, 0, 5, 6}, {{40, 190}, {}}).status().message()),
      HasSubstr("beat angle 190 is outside 0-180"));
  EXPECT_THAT(std::string(Polar::Create("a", {0, 90}, {6, 10}, {0, 0, 5, 6}, {{40, 40}, {150, 40}})
                              .status()
                              .message()),
              HasSubstr("at TWS 10 the beat angle 40 is not below the run angle 40"));
}

// A polar whose first row is TWA 0 at 0 kn, then 60: the beat angles (45 at TWS 6, 39 at TWS
// 10) make everything closer to the wind no-go, in SpeedKn, in the kernels' curve and so in the
// hull.
Polar BeatPolar() {
  return *Polar::Create("beat", {0, 60, 90, 150}, {6, 10}, {0, 0, 4, 6, 5, 7, 4.5, 6.5},
                        {{45, 39}, {150, 160}});
}

TEST(Polar, BeatAngleIsNoGo) {
  const Polar p = BeatPolar();
  EXPECT_EQ(p.SpeedKn(44.9, 6), 0.0);
  EXPECT_NEAR(p.SpeedKn(45, 6), 4.0 * 45 / 60, 1e-12);  // the table's value at the beat angle
  EXPECT_EQ(p.SpeedKn(-44.9, 6), 0.0);                  // both tacks
  EXPECT_EQ(p.SpeedKn(41.9, 8), 0.0);                   // beat 42 at TWS 8 (linear in TWS)
  EXPECT_GT(p.SpeedKn(42.1, 8), 0.0);
  EXPECT_EQ(p.SpeedKn(38.9, 30), 0.0);  // held beyond the last TWS
  EXPECT_EQ(p.SpeedKn(44.9, 2), 0.0);   // and below the first
  EXPECT_NEAR(p.BeatDegAt(8), 42, 1e-12);
  // The run angle is reported only: deeper angles sail at the table's speed.
  EXPECT_EQ(p.SpeedKn(170, 6), 4.5);
  const Polar::TwaRange r6 = p.SailedRange(0);
  EXPECT_EQ(r6.from_deg, 45);
  EXPECT_EQ(r6.to_deg, 180);
  // Without the stated angles the same table "sails" from its zero row at 0 deg.
  const Polar open = *Polar::Create("open", {0, 60, 90, 150}, {6, 10}, p.speed_kn());
  EXPECT_EQ(open.SailedRange(0).from_deg, 0);
  EXPECT_GT(open.SpeedKn(30, 6), 0.0);  // the invented speed the lint warns about
}

TEST(Polar, SailedRangeByHand) {
  // Rows 0 and 30 zero, then positive; the last row zero: from 30 to 170.
  const Polar p = *Polar::Create("r", {0, 30, 60, 150, 170}, {10}, {0, 0, 5, 6, 0});
  EXPECT_EQ(p.SailedRange(0).from_deg, 30);
  EXPECT_EQ(p.SailedRange(0).to_deg, 170);
  const Polar none = *Polar::Create("z", {0, 90}, {10}, {0, 0});
  EXPECT_EQ(none.SailedRange(0).from_deg, -1);
}

TEST(Polar, CurveAtTwsFollowsTheBeatAngle) {
  const Polar p = BeatPolar();
  for (double tws : {0.0, 3.0, 6.0, 7.5, 8.0, 10.0, 25.0}) {
    for (double scale : {1.0, 0.7}) {
      PolarCurve curve;
      p.CurveAtTws(tws, scale, &curve);
      EXPECT_NEAR(curve.first_twa_deg, p.BeatDegAt(tws), 1e-12);
      for (int k = 0; k <= 720; ++k) {
        const double twa = 0.25 * k;
        ASSERT_NEAR(curve.SpeedKn(twa), scale * p.SpeedKn(twa, tws), 1e-12)
            << "TWS " << tws << " TWA " << twa;
      }
    }
  }
  // A beat angle above the last row: the curve holds the last row from there.
  const Polar deep = *Polar::Create("d", {0, 60}, {10}, {0, 5}, {{100}, {}});
  PolarCurve curve;
  deep.CurveAtTws(10, 1.0, &curve);
  EXPECT_EQ(curve.first_twa_deg, 100);
  EXPECT_EQ(curve.SpeedKn(99), 0.0);
  EXPECT_EQ(curve.SpeedKn(120), 5.0);
}

TEST(Polar, HullRespectsTheBeatAngle) {
  const Polar p = BeatPolar();
  const PolarHull& hull = p.hull();
  for (double tws : {6.0, 8.0, 10.0}) {
    const double beat = p.BeatDegAt(tws);
    for (double beta = 0; beta <= 180; beta += 0.5) {
      // Every heading of a mix is at least the beat angle off the wind.
      const PolarHull::Mix m = hull.MixAt(beta, tws);
      EXPECT_GE(std::fabs(m.twa1_deg), beat - 0.5) << tws << " " << beta;
      if (!m.single) {
        EXPECT_GE(std::fabs(m.twa2_deg), beat - 0.5) << tws << " " << beta;
      }
    }
    // Straight upwind the hull makes good the best VMG of the headings at or above the beat
    // angle, nothing closer.
    double vmg = 0;
    for (double t = beat; t <= 90; t += 0.01) {
      vmg = std::max(vmg, p.SpeedKn(t, tws) * std::cos(t * M_PI / 180));
    }
    EXPECT_NEAR(hull.SpeedKn(0, tws), vmg, 1e-3 * vmg) << tws;
  }
}

TEST(Polar, SingleRowAndColumn) {
  const StatusOr<Polar> p = Polar::Create("one", {45}, {10}, {4});
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->SpeedKn(30, 10), 0.0);
  EXPECT_EQ(p->SpeedKn(45, 10), 4.0);
  EXPECT_EQ(p->SpeedKn(120, 30), 4.0);
  EXPECT_NEAR(p->SpeedKn(120, 5), 2.0, kTol);
  PolarCurve curve;
  p->CurveAtTws(5, 2.0, &curve);
  EXPECT_EQ(curve.SpeedKn(30), 0.0);
  EXPECT_NEAR(curve.SpeedKn(45), 4.0, 1e-12);
  EXPECT_NEAR(curve.SpeedKn(180), 4.0, 1e-12);
}

TEST(Polar, CurveAtTwsMatchesSpeedKnForEveryReferencePolar) {
  const double tws_values[] = {0,  0.5,  3,  4,        5.832037, 6,    7.3, 9.720062, 10,
                               12, 13.5, 16, 17.49611, 20,       22.5, 30,  35,       50};
  const double scales[] = {1.0, 0.55, 1.5};
  for (const char* file : kReferencePolars) {
    const Polar p = Load(file);
    for (double tws : tws_values) {
      for (double scale : scales) {
        PolarCurve curve;
        p.CurveAtTws(tws, scale, &curve);
        EXPECT_LE(curve.knot_count, PolarCurve::kMaxKnots);
        EXPECT_EQ(curve.first_twa_deg, p.twa_deg().front());
        int mismatches = 0;
        for (int k = 0; k <= 720; ++k) {
          const double twa = 0.25 * k;
          const double expected = scale * p.SpeedKn(twa, tws);
          const double got = curve.SpeedKn(twa);
          if (!(std::fabs(got - expected) <= 1e-12)) {
            if (++mismatches <= 3) {
              ADD_FAILURE() << file << " TWS " << tws << " scale " << scale << " TWA " << twa
                            << ": curve " << got << " vs " << expected;
            }
          }
        }
        EXPECT_EQ(mismatches, 0) << file << " TWS " << tws << " scale " << scale;
      }
    }
  }
}

TEST(Polar, CurveAtTwsHandValues) {
  const Polar p = Load("first40_orgi.csv");
  PolarCurve curve;
  p.CurveAtTws(9, 0.5, &curve);
  EXPECT_EQ(curve.first_twa_deg, 52);
  EXPECT_EQ(curve.SpeedKn(40), 0.0);
  EXPECT_NEAR(curve.SpeedKn(67.5), 0.5 * 7.2725, 1e-12);
  EXPECT_NEAR(curve.SpeedKn(170), 0.5 * (5.72 + 6.77) / 2, 1e-12);  // holds row 150
}

TEST(Polar, CurveWithSixtyFourRows) {
  std::vector<double> twa;
  std::vector<double> speed;
  for (int i = 0; i < 64; ++i) {
    twa.push_back(i * 2.5);          // 0 .. 157.5
    speed.push_back((i % 3) * 1.5);  // 0, 1.5, 3, 0, ...
  }
  const StatusOr<Polar> p = Polar::Create("saw", twa, {10}, speed);
  ASSERT_TRUE(p.ok()) << p.status();
  PolarCurve curve;
  p->CurveAtTws(10, 1.0, &curve);
  EXPECT_EQ(curve.knot_count, 64);
  EXPECT_NEAR(curve.SpeedKn(1.25), 0.75, 1e-12);  // halfway 0 .. 1.5
  EXPECT_NEAR(curve.SpeedKn(6.25), 1.5, 1e-12);   // halfway 3 .. 0
  EXPECT_NEAR(curve.SpeedKn(170), 0.0, 1e-12);    // holds 157.5 (i = 63: 0)
  for (int k = 0; k <= 360; ++k) {
    ASSERT_NEAR(curve.SpeedKn(0.5 * k), p->SpeedKn(0.5 * k, 10), 1e-12) << k;
  }
}

// SpeedsAtTws (the hull's batch of angles at one TWS) is SpeedKn for each angle, bit for bit:
// every reference polar, TWS below, between, on and above the table's, and angles in the no-go
// zone, on the tabulated rows, past 180, negative, and not finite.
TEST(PolarBatch, SpeedsAtTwsEqualSpeedKnBitForBit) {
  std::vector<double> twa;
  for (int i = -800; i <= 800; ++i) twa.push_back(i * 0.4537);
  for (double a : {0.0, 52.0, 60.0, 180.0, 360.0, -52.0, 1e-300}) twa.push_back(a);
  twa.push_back(std::numeric_limits<double>::quiet_NaN());
  twa.push_back(std::numeric_limits<double>::infinity());
  for (const char* file : kReferencePolars) {
    const Polar p = Load(file);
    for (double tws : {-1.0, 0.0, 0.7, 5.0, 6.0, 9.3, 13.999, 20.0, 35.0,
                       std::numeric_limits<double>::quiet_NaN()}) {
      std::vector<double> out(twa.size(), -1.0);
      p.SpeedsAtTws(tws, twa.data(), twa.size(), out.data());
      for (size_t i = 0; i < twa.size(); ++i) {
        const double one = p.SpeedKn(twa[i], tws);
        ASSERT_EQ(std::memcmp(&out[i], &one, sizeof(double)), 0)
            << file << " tws " << tws << " twa " << twa[i] << ": " << out[i] << " vs " << one;
      }
    }
  }
}

}  // namespace
}  // namespace wxroute
