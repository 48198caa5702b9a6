#include "core/polar/polar.h"

#include <algorithm>
#include <cmath>

#include "core/polar/polar_hull.h"

namespace wxroute {
namespace {

// Folds any angle onto [0, 180] without rounding: fmod is exact, and 360 - r is exact for r in
// [180, 360] (Sterbenz). Folding through Wrap180 (adding and removing 180) was off by up to
// 3e-14 deg, which put a tabulated first angle such as 36.7 into the no-go zone and made
// SpeedKn(-a) and SpeedKn(a) differ in the last bits.
double FoldTwaDeg(double twa_deg) {
  const double r = std::fabs(std::fmod(twa_deg, 360.0));
  return r > 180.0 ? 360.0 - r : r;
}

}  // namespace

double PolarCurve::SpeedKn(double twa_deg) const {
  if (twa_deg < first_twa_deg) return 0.0;
  double s = base_kn;
  for (int k = 0; k < knot_count; ++k) s += slope_change[k] * std::max(0.0, twa_deg - knot_deg[k]);
  return s;
}

StatusOr<Polar> Polar::Create(std::string name, std::vector<double> twa_deg,
                              std::vector<double> tws_kn, std::vector<double> speed_kn) {
  if (twa_deg.empty() || tws_kn.empty()) {
    return InvalidArgument("polar '%s': needs at least one TWA row and one TWS column", name);
  }
  if (twa_deg.size() > static_cast<size_t>(PolarCurve::kMaxKnots)) {
    return InvalidArgument("polar '%s': %d TWA rows; at most %d are allowed", name, twa_deg.size(),
                           PolarCurve::kMaxKnots);
  }
  if (speed_kn.size() != twa_deg.size() * tws_kn.size()) {
    return InvalidArgument("polar '%s': %d speeds for %d TWA x %d TWS", name, speed_kn.size(),
                           twa_deg.size(), tws_kn.size());
  }
  for (size_t i = 0; i < twa_deg.size(); ++i) {
    if (!std::isfinite(twa_deg[i]) || twa_deg[i] < 0 || twa_deg[i] > 180) {
      return InvalidArgument("polar '%s': TWA %g is outside 0-180 degrees", name, twa_deg[i]);
    }
    if (i > 0 && !(twa_deg[i] > twa_deg[i - 1])) {
      return InvalidArgument("polar '%s': TWA axis must be strictly increasing (%g after %g)", name,
                             twa_deg[i], twa_deg[i - 1]);
    }
  }
  for (size_t i = 0; i < tws_kn.size(); ++i) {
    if (!std::isfinite(tws_kn[i]) || tws_kn[i] < 0) {
      return InvalidArgument("polar '%s': TWS %g must be a finite number >= 0 kn", name, tws_kn[i]);
    }
    if (i > 0 && !(tws_kn[i] > tws_kn[i - 1])) {
      return InvalidArgument("polar '%s': TWS axis must be strictly increasing (%g after %g)", name,
                             tws_kn[i], tws_kn[i - 1]);
    }
  }
  double max_speed = 0;
  for (double v : speed_kn) {
    if (!std::isfinite(v) || v < 0) {
      return InvalidArgument("polar '%s': boat speed %g must be a finite number >= 0 kn", name, v);
    }
    max_speed = std::max(max_speed, v);
  }
  Polar p;
  p.name_ = std::move(name);
  p.twa_deg_ = std::move(twa_deg);
  p.tws_kn_ = std::move(tws_kn);
  p.speed_kn_ = std::move(speed_kn);
  p.max_speed_kn_ = max_speed;
  return p;
}

void Polar::RowAtTws(double tws_kn, double* row) const {
  const size_t nt = twa_deg_.size();
  const size_t ns = tws_kn_.size();
  if (!(tws_kn > 0)) tws_kn = 0;  // also maps NaN to calm
  size_t hi = 0;
  double w = 0;  // weight of column hi; column hi-1 gets 1-w
  if (tws_kn >= tws_kn_.back()) {
    for (size_t a = 0; a < nt; ++a) row[a] = At(a, ns - 1);
    return;
  }
  if (tws_kn < tws_kn_.front()) {
    // Falls linearly to 0 kn at TWS 0.
    const double f = tws_kn_.front() > 0 ? tws_kn / tws_kn_.front() : 0.0;
    for (size_t a = 0; a < nt; ++a) row[a] = f * At(a, 0);
    return;
  }
  hi = static_cast<size_t>(std::upper_bound(tws_kn_.begin(), tws_kn_.end(), tws_kn) -
                           tws_kn_.begin());
  // tws_kn_[hi-1] <= tws < tws_kn_[hi]
  w = (tws_kn - tws_kn_[hi - 1]) / (tws_kn_[hi] - tws_kn_[hi - 1]);
  for (size_t a = 0; a < nt; ++a) row[a] = (1 - w) * At(a, hi - 1) + w * At(a, hi);
}

double Polar::SpeedFromRow(double twa_deg, const double* row) const {
  if (!std::isfinite(twa_deg)) return 0.0;
  const double t = FoldTwaDeg(twa_deg);
  if (t < twa_deg_.front()) return 0.0;
  if (t >= twa_deg_.back()) return row[twa_deg_.size() - 1];
  const size_t hi =
      static_cast<size_t>(std::upper_bound(twa_deg_.begin(), twa_deg_.end(), t) - twa_deg_.begin());
  const double w = (t - twa_deg_[hi - 1]) / (twa_deg_[hi] - twa_deg_[hi - 1]);
  return (1 - w) * row[hi - 1] + w * row[hi];
}

double Polar::SpeedKn(double twa_deg, double tws_kn) const {
  if (!std::isfinite(twa_deg) || FoldTwaDeg(twa_deg) < twa_deg_.front()) return 0.0;
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  return SpeedFromRow(twa_deg, row);
}

void Polar::SpeedsAtTws(double tws_kn, const double* twa_deg, size_t count, double* out) const {
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  for (size_t i = 0; i < count; ++i) out[i] = SpeedFromRow(twa_deg[i], row);
}

void Polar::CurveAtTws(double tws_kn, double scale, PolarCurve* out) const {
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  const size_t nt = twa_deg_.size();
  out->first_twa_deg = twa_deg_.front();
  out->base_kn = scale * row[0];
  out->knot_count = 0;
  double previous_slope = 0;
  // Ramps at every interior angle; the last angle gets a ramp that cancels the slope so that
  // the speed holds beyond it.
  for (size_t a = 0; a + 1 < nt; ++a) {
    const double slope = scale * (row[a + 1] - row[a]) / (twa_deg_[a + 1] - twa_deg_[a]);
    out->knot_deg[out->knot_count] = twa_deg_[a];
    out->slope_change[out->knot_count] = slope - previous_slope;
    ++out->knot_count;
    previous_slope = slope;
  }
  if (nt >= 2) {
    out->knot_deg[out->knot_count] = twa_deg_[nt - 1];
    out->slope_change[out->knot_count] = -previous_slope;
    ++out->knot_count;
  }
}

const PolarHull& Polar::hull() const {
  HullState& state = *hull_state_;
  std::call_once(state.once, [&] { state.hull = PolarHull::Build(*this); });
  return *state.hull;
}

}  // namespace wxroute
