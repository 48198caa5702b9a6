// A vessel's polar: boat speed through water (knots) as a function of true wind angle
// (TWA, degrees 0-180) and true wind speed (TWS, knots).
//
// Interpolation rules (METHOD.md §3.4):
//  - bilinear in (TWA, TWS) over the table;
//  - symmetric port/starboard: any angle is folded to 0-180 first;
//  - TWA below the smallest tabulated angle is the no-go zone: speed 0;
//  - TWA above the largest tabulated angle holds the last row's value;
//  - TWS above the largest tabulated speed is clamped to it;
//  - TWS below the smallest tabulated speed falls linearly to 0 kn at TWS 0 (a table that
//    starts at 0 kn is used as it stands).
// A Polar is immutable after Create and safe to share between threads.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace wxroute {

class PolarHull;

// The speed-against-TWA curve of a polar at one TWS, already multiplied by a scale, written as
// a sum of ramps so that a vectorised loop can evaluate it exactly without branches or tables:
//   speed(t) = 0                                             if t < first_twa_deg (no-go)
//            = base_kn + sum_s slope_change[s] * max(0, t - knot_deg[s])   otherwise
// for t = TWA in [0, 180]. Exactly piecewise linear between the table's angles.
struct PolarCurve {
  static constexpr int kMaxKnots = 64;
  double first_twa_deg = 0;
  double base_kn = 0;
  int knot_count = 0;
  double knot_deg[kMaxKnots] = {};
  double slope_change[kMaxKnots] = {};

  // Scalar evaluation of the curve (reference for the vectorised kernels).
  double SpeedKn(double twa_deg) const;
};

class Polar {
 public:
  // Validates and builds a polar. twa_deg and tws_kn must be strictly increasing, TWA within
  // [0, 180], TWS >= 0, speed_kn row-major [twa][tws] of size twa*tws with finite values >= 0.
  // At most PolarCurve::kMaxKnots TWA rows.
  static StatusOr<Polar> Create(std::string name, std::vector<double> twa_deg,
                                std::vector<double> tws_kn, std::vector<double> speed_kn);

  // Boat speed in knots; see the interpolation rules above. twa_deg may be any angle.
  double SpeedKn(double twa_deg, double tws_kn) const;
  // SpeedKn(twa_deg[i], tws_kn) for i < count into out[i], bit for bit, with the TWS
  // interpolation done once (for tables over many angles at one TWS, such as the hull's).
  void SpeedsAtTws(double tws_kn, const double* twa_deg, size_t count, double* out) const;

  // The curve at one TWS times `scale` (performance factor x wave factor), for the kernels.
  void CurveAtTws(double tws_kn, double scale, PolarCurve* out) const;

  const std::string& name() const { return name_; }
  const std::vector<double>& twa_deg() const { return twa_deg_; }
  const std::vector<double>& tws_kn() const { return tws_kn_; }
  // Row-major [twa][tws].
  const std::vector<double>& speed_kn() const { return speed_kn_; }
  double At(size_t twa_index, size_t tws_index) const {
    return speed_kn_[twa_index * tws_kn_.size() + tws_index];
  }
  double max_speed_kn() const { return max_speed_kn_; }

  // The polar's convex hull (core/polar/polar_hull.h), built on first use (thread-safe) and
  // shared by every copy of this Polar.
  const PolarHull& hull() const;

 private:
  struct HullState {
    std::once_flag once;
    std::shared_ptr<const PolarHull> hull;
  };

  Polar() = default;
  // Speeds at every tabulated TWA for one TWS (interpolated in TWS), into `row`.
  void RowAtTws(double tws_kn, double* row) const;
  // SpeedKn's interpolation in TWA on a row of RowAtTws.
  double SpeedFromRow(double twa_deg, const double* row) const;

  std::string name_;
  std::vector<double> twa_deg_;
  std::vector<double> tws_kn_;
  std::vector<double> speed_kn_;
  double max_speed_kn_ = 0;
  std::shared_ptr<HullState> hull_state_ = std::make_shared<HullState>();
};

}  // namespace wxroute
