// The convex hull of a polar: the best one- or two-heading mix (docs/method.md, "Arc costs:
// tacking and gybing within an arc").
//
// At one TWS the velocities a boat can hold through the water on a single heading are the polar
// plot {p(θ)(cos θ, sin θ)}: θ is the TWA (mirrored to port and starboard), the x axis points
// into the wind. Sailing a share s of the time on one heading and 1 - s on another makes good
// the mix of their velocities, so the velocities a boat can make good over an arc are the convex
// hull of the polar plot and the origin. Its radius r(β) in a direction β relative to the wind is
// the hull speed: r(β) >= p(β), equal where the polar is already convex; where it is larger the
// best way to make good β is to tack (upwind) or gybe (downwind) between the two headings at the
// ends of the hull's edge.
//
// PolarHull tabulates r on a fine TWS grid (every tabulated TWS, kSubdivisions steps between
// neighbours, and TWS 0 where the table starts above it) at uniform TWA steps of kStepDeg. A
// node's table is a blend of the two TWS tables around its TWS; r is linear in β between the
// steps. Below the first tabulated TWS the polar scales linearly to 0, and so does the hull, so
// the blend with the TWS 0 table is exact there; above the last TWS the last table holds.
//
// Accuracy (measured by tests/polar_hull_test.cc on the shipped polars): the tables' values
// are within 2e-7 (relative) of the exact hull of the polar at their TWS; linear interpolation in
// β adds at most 1.5e-4 relative along a long tacking edge (r = h / cos(β - β_n) is convex in β,
// so the chord is slightly fast) and nothing where the curve itself is on the hull and the
// polar's angles are multiples of kStepDeg; the TWS blend between the subdivided tables adds at
// most ~1e-4 relative.
//
// Immutable after Build and safe to share between threads.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace wxroute {

class Polar;

class PolarHull {
 public:
  static constexpr double kStepDeg = 0.5;
  static constexpr int kSteps = 360;  // intervals over 0-180 degrees
  // Entries of a table: kSteps + 1 angles plus one pad so that index + 1 is always valid.
  static constexpr int kTableSize = kSteps + 2;
  static constexpr int kSubdivisions = 8;

  static std::shared_ptr<const PolarHull> Build(const Polar& polar);

  // The hull speed (knots, scale 1) in direction beta_deg relative to the wind's "from" (any
  // angle; folded to 0-180) at tws_kn, from the tables (what the arc costs use).
  double SpeedKn(double beta_deg, double tws_kn) const;

  // Fills out[0..kTableSize) with scale x the blended hull table at tws_kn.
  void TableAtTws(double tws_kn, double scale, double* out) const;

  // The blend at tws_kn without filling a table: entry i of TableAtTws(tws_kn, scale) is
  // weight_a * a[i] + weight_b * b[i], bit for bit (what the arc kernels read per arc).
  // `pair` holds the same two tables interleaved, {a[i], b[i]} at pair[2 i], so that the four
  // values of one arc (entries i and i + 1 of both) are 4 contiguous doubles at pair + 2 i: one
  // load per arc instead of four gathers.
  struct Blend {
    const double* a;
    const double* b;
    const double* pair;
    double weight_a, weight_b;
  };
  Blend BlendAtTws(double tws_kn, double scale) const;

  // The two headings of the mix in direction beta_deg, from the table nearest to (beta, tws):
  // signed TWAs in the frame where beta (folded to 0-180) is positive, so a negative one is on
  // the other tack or gybe; the first is the one nearer to beta. When the polar itself is on
  // the hull there, single == true and both are beta folded to 0-180.
  struct Mix {
    bool single = true;
    double twa1_deg = 0;
    double twa2_deg = 0;
  };
  Mix MixAt(double beta_deg, double tws_kn) const;

  const std::vector<double>& tws_kn() const { return tws_; }
  // The unscaled table at tws_kn()[k].
  const double* table(size_t k) const { return &speed_[k * kTableSize]; }

 private:
  PolarHull() = default;
  // Index k of the lower table and the weight of table k + 1 for a TWS.
  void Bracket(double tws_kn, size_t* k, double* w) const;

  std::vector<double> tws_;
  std::vector<double> speed_;  // [tws][angle], kTableSize per TWS
  // [tws k][angle i][2]: {speed_[k][i], speed_[k + 1][i]}, for k below the last TWS (Blend::pair)
  std::vector<double> pair_;
  // Bracket's index: bucket b (TWS from b / buckets_per_kn_) starts its scan at table
  // bucket_start_[b].
  double buckets_per_kn_ = 0;
  std::vector<uint32_t> bucket_start_;
  std::vector<float> twa1_;  // [tws][angle]: the edge's headings; NaN where single
  std::vector<float> twa2_;
};

}  // namespace wxroute
