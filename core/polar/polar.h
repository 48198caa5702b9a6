// A vessel's polar: boat speed through water (knots) as a function of true wind angle
// (TWA, degrees 0-180) and true wind speed (TWS, knots).
//
// Interpolation rules (docs/paper-method.md §3 item 4):
//  - bilinear in (TWA, TWS) over the table;
//  - symmetric port/starboard: any angle is folded to 0-180 first;
//  - TWA below the smallest tabulated angle is the no-go zone: speed 0;
//  - when the polar states its beat angles (one per TWS column, linear in TWS between the
//    columns and held beyond them), TWA below the beat angle at that TWS is no-go too: the
//    polar sails nothing closer to the wind than its beat angle (docs/polars.md);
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
  // One knot per TWA row: a table may hold up to 361 TWA rows (0.5 degree steps over 0-180).
  static constexpr int kMaxKnots = 361;
  double first_twa_deg = 0;
  double base_kn = 0;
  int knot_count = 0;
  double knot_deg[kMaxKnots] = {};
  double slope_change[kMaxKnots] = {};

  // Scalar evaluation of the curve (reference for the vectorised kernels).
  double SpeedKn(double twa_deg) const;
};

// The angles a polar states it sails between, one per TWS column (an empty vector: not stated).
//  beat_deg: the closest angle to the wind the boat sails (its best upwind VMG angle); below it
//            the polar is no-go. Bounds SpeedKn, CurveAtTws and so the hull.
//  run_deg:  the best downwind VMG angle. Reported only: deeper angles are sailed at the
//            table's speeds (the hull model gybes where that makes better VMG).
struct PolarAngles {
  std::vector<double> beat_deg;
  std::vector<double> run_deg;
};

class Polar {
 public:
  static constexpr int kMaxTwaRows = PolarCurve::kMaxKnots;  // 361
  static constexpr int kMaxTwsColumns = 128;

  // Validates and builds a polar. twa_deg and tws_kn must be strictly increasing, TWA within
  // [0, 180], TWS >= 0, speed_kn row-major [twa][tws] of size twa*tws with finite values >= 0.
  // At most kMaxTwaRows TWA rows and kMaxTwsColumns TWS columns. `angles`, when given, holds
  // one angle per TWS column within [0, 180], each beat angle below the run angle of its column.
  static StatusOr<Polar> Create(std::string name, std::vector<double> twa_deg,
                                std::vector<double> tws_kn, std::vector<double> speed_kn,
                                PolarAngles angles = {});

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
  const PolarAngles& angles() const { return angles_; }
  bool has_beat() const { return !angles_.beat_deg.empty(); }

  // The stated beat angle at a TWS (linear between the columns, held beyond them); 0 when the
  // polar states none.
  double BeatDegAt(double tws_kn) const;

  // The TWA range the polar sails at TWS column `tws_index`: from the first angle with a
  // positive speed (the beat angle or the first tabulated angle, or the last zero row before
  // the first positive one, from which interpolation ramps the speed up) to the last angle with
  // a positive speed (180 when the last row's speed is positive: it holds beyond). Both -1 when
  // the column has no positive speed.
  struct TwaRange {
    double from_deg = -1;
    double to_deg = -1;
  };
  TwaRange SailedRange(size_t tws_index) const;
  // The same range at any TWS (the table interpolated in TWS as SpeedKn does, the beat angle
  // BeatDegAt): what the polar can sail at the wind a route meets.
  TwaRange SailableRangeAt(double tws_kn) const;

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
  // SpeedKn's interpolation in TWA on a row of RowAtTws; 0 below beat_deg (0 when none is stated).
  double SpeedFromRow(double twa_deg, double beat_deg, const double* row) const;
  // SailedRange on a row of speeds at every tabulated TWA, with the beat angle `beat_deg`.
  TwaRange RangeOfRow(const double* row, double beat_deg) const;

  std::string name_;
  std::vector<double> twa_deg_;
  std::vector<double> tws_kn_;
  std::vector<double> speed_kn_;
  double max_speed_kn_ = 0;
  PolarAngles angles_;
  std::shared_ptr<HullState> hull_state_ = std::make_shared<HullState>();
};

// The beat and run angles a route request states (RouteRequest::beat_angle_deg and
// run_angle_deg; docs/polars.md, "Beat and run angles"): 0 keeps the polar's own.
struct RequestAngles {
  double beat_deg = 0;
  double run_deg = 0;
  bool any() const { return beat_deg != 0 || run_deg != 0; }
};

// `polar` with the request's angles stated at every TWS column, built by Polar::Create exactly as
// a file's stated angles are (a "# wxroute beat ANGLE" line): a request angle replaces the one
// the polar states for every TWS; an angle the request leaves at 0 keeps the polar's. The
// request's angles must lie within 0-180 degrees (Router::Plan bounds them tighter);
// InvalidArgument naming the field when an angle does not fit the polar's other one (a request
// beat angle at or above the polar's run angle at some TWS).
StatusOr<Polar> WithRequestAngles(const Polar& polar, const RequestAngles& angles);

}  // namespace wxroute
