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
                              std::vector<double> tws_kn, std::vector<double> speed_kn,
                              PolarAngles angles) {
  if (twa_deg.empty() || tws_kn.empty()) {
    return InvalidArgument("polar '%s': needs at least one TWA row and one TWS column", name);
  }
  if (twa_deg.size() > static_cast<size_t>(PolarCurve::kMaxKnots)) {
    return InvalidArgument("polar '%s': %d TWA rows; at most %d are allowed", name, twa_deg.size(),
                           PolarCurve::kMaxKnots);
  }
  if (tws_kn.size() > static_cast<size_t>(kMaxTwsColumns)) {
    return InvalidArgument("polar '%s': %d TWS columns; at most %d are allowed", name,
                           tws_kn.size(), kMaxTwsColumns);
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
  for (const auto* list : {&angles.beat_deg, &angles.run_deg}) {
    if (list->empty()) continue;
    const char* what = list == &angles.beat_deg ? "beat" : "run";
    if (list->size() != tws_kn.size()) {
      return InvalidArgument("polar '%s': %d %s angles for %d TWS columns; give one per column",
                             name, list->size(), what, tws_kn.size());
    }
    for (double a : *list) {
      if (!std::isfinite(a) || a < 0 || a > 180) {
        return InvalidArgument("polar '%s': %s angle %g is outside 0-180 degrees", name, what, a);
      }
    }
  }
  if (!angles.beat_deg.empty() && !angles.run_deg.empty()) {
    for (size_t j = 0; j < tws_kn.size(); ++j) {
      if (!(angles.beat_deg[j] < angles.run_deg[j])) {
        return InvalidArgument(
            "polar '%s': at TWS %g the beat angle %g is not below the run angle %g", name,
            tws_kn[j], angles.beat_deg[j], angles.run_deg[j]);
      }
    }
  }
  Polar p;
  p.angles_ = std::move(angles);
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

double Polar::BeatDegAt(double tws_kn) const {
  const std::vector<double>& beat = angles_.beat_deg;
  if (beat.empty()) return 0.0;
  if (!(tws_kn > tws_kn_.front())) return beat.front();  // also NaN
  if (tws_kn >= tws_kn_.back()) return beat.back();
  const size_t hi = static_cast<size_t>(std::upper_bound(tws_kn_.begin(), tws_kn_.end(), tws_kn) -
                                        tws_kn_.begin());
  const double w = (tws_kn - tws_kn_[hi - 1]) / (tws_kn_[hi] - tws_kn_[hi - 1]);
  return (1 - w) * beat[hi - 1] + w * beat[hi];
}

Polar::TwaRange Polar::SailedRange(size_t tws_index) const {
  double row[PolarCurve::kMaxKnots];
  for (size_t a = 0; a < twa_deg_.size(); ++a) row[a] = At(a, tws_index);
  return RangeOfRow(row, has_beat() ? angles_.beat_deg[tws_index] : 0.0);
}

Polar::TwaRange Polar::SailableRangeAt(double tws_kn) const {
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  return RangeOfRow(row, has_beat() ? BeatDegAt(tws_kn) : 0.0);
}

Polar::TwaRange Polar::RangeOfRow(const double* row, double beat_deg) const {
  TwaRange range;
  const size_t nt = twa_deg_.size();
  const double start = std::max(twa_deg_.front(), beat_deg);
  // The first row above the start, and the speed at the start itself.
  size_t a = static_cast<size_t>(std::upper_bound(twa_deg_.begin(), twa_deg_.end(), start) -
                                 twa_deg_.begin());
  double at_start;
  if (a >= nt) {
    at_start = row[nt - 1];
  } else if (a == 0 || twa_deg_[a - 1] == start) {
    at_start = row[a == 0 ? 0 : a - 1];
  } else {
    const double w = (start - twa_deg_[a - 1]) / (twa_deg_[a] - twa_deg_[a - 1]);
    at_start = (1 - w) * row[a - 1] + w * row[a];
  }
  if (at_start > 0) {
    range.from_deg = start;
  } else {
    double previous = start;
    for (; a < nt && !(row[a] > 0); ++a) previous = twa_deg_[a];
    if (a == nt) return range;  // nothing positive
    range.from_deg = previous;
  }
  if (row[nt - 1] > 0) {
    range.to_deg = 180;
  } else {
    size_t last = nt - 1;
    while (last > 0 && !(row[last - 1] > 0)) --last;
    range.to_deg = twa_deg_[last];  // the zero row the speed falls to
  }
  return range;
}

double Polar::SpeedFromRow(double twa_deg, double beat_deg, const double* row) const {
  if (!std::isfinite(twa_deg)) return 0.0;
  const double t = FoldTwaDeg(twa_deg);
  if (t < twa_deg_.front() || t < beat_deg) return 0.0;
  if (t >= twa_deg_.back()) return row[twa_deg_.size() - 1];
  const size_t hi =
      static_cast<size_t>(std::upper_bound(twa_deg_.begin(), twa_deg_.end(), t) - twa_deg_.begin());
  const double w = (t - twa_deg_[hi - 1]) / (twa_deg_[hi] - twa_deg_[hi - 1]);
  return (1 - w) * row[hi - 1] + w * row[hi];
}

double Polar::SpeedKn(double twa_deg, double tws_kn) const {
  if (!std::isfinite(twa_deg)) return 0.0;
  const double beat = has_beat() ? BeatDegAt(tws_kn) : 0.0;
  const double t = FoldTwaDeg(twa_deg);
  if (t < twa_deg_.front() || t < beat) return 0.0;  // no-go: no row to interpolate
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  return SpeedFromRow(twa_deg, beat, row);
}

void Polar::SpeedsAtTws(double tws_kn, const double* twa_deg, size_t count, double* out) const {
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  const double beat = has_beat() ? BeatDegAt(tws_kn) : 0.0;
  for (size_t i = 0; i < count; ++i) out[i] = SpeedFromRow(twa_deg[i], beat, row);
}

void Polar::CurveAtTws(double tws_kn, double scale, PolarCurve* out) const {
  double row[PolarCurve::kMaxKnots];
  RowAtTws(tws_kn, row);
  const size_t nt = twa_deg_.size();
  // The curve's points: the tabulated angles, or, when a stated beat angle lies above the first
  // of them, the beat angle (its speed interpolated) and the tabulated angles above it.
  const double* angle = twa_deg_.data();
  const double* speed = row;
  size_t np = nt;
  double beat_angle[PolarCurve::kMaxKnots];
  double beat_speed[PolarCurve::kMaxKnots];
  const double beat = has_beat() ? BeatDegAt(tws_kn) : 0.0;
  if (beat > twa_deg_.front()) {
    const size_t hi = static_cast<size_t>(std::upper_bound(twa_deg_.begin(), twa_deg_.end(), beat) -
                                          twa_deg_.begin());
    np = 0;
    if (hi >= nt) {
      beat_angle[np] = beat;
      beat_speed[np++] = row[nt - 1];
    } else {
      const double w = (beat - twa_deg_[hi - 1]) / (twa_deg_[hi] - twa_deg_[hi - 1]);
      beat_angle[np] = beat;
      beat_speed[np++] = (1 - w) * row[hi - 1] + w * row[hi];
      for (size_t a = hi; a < nt; ++a) {
        beat_angle[np] = twa_deg_[a];
        beat_speed[np++] = row[a];
      }
    }
    angle = beat_angle;
    speed = beat_speed;
  }
  out->first_twa_deg = angle[0];
  out->base_kn = scale * speed[0];
  out->knot_count = 0;
  double previous_slope = 0;
  // Ramps at every interior angle; the last angle gets a ramp that cancels the slope so that
  // the speed holds beyond it.
  for (size_t a = 0; a + 1 < np; ++a) {
    const double slope = scale * (speed[a + 1] - speed[a]) / (angle[a + 1] - angle[a]);
    out->knot_deg[out->knot_count] = angle[a];
    out->slope_change[out->knot_count] = slope - previous_slope;
    ++out->knot_count;
    previous_slope = slope;
  }
  if (np >= 2) {
    out->knot_deg[out->knot_count] = angle[np - 1];
    out->slope_change[out->knot_count] = -previous_slope;
    ++out->knot_count;
  }
}

const PolarHull& Polar::hull() const {
  HullState& state = *hull_state_;
  std::call_once(state.once, [&] { state.hull = PolarHull::Build(*this); });
  return *state.hull;
}

StatusOr<Polar> WithRequestAngles(const Polar& polar, const RequestAngles& request) {
  PolarAngles angles = polar.angles();
  const size_t columns = polar.tws_kn().size();
  if (request.beat_deg != 0) angles.beat_deg.assign(columns, request.beat_deg);
  if (request.run_deg != 0) angles.run_deg.assign(columns, request.run_deg);
  auto built = Polar::Create(polar.name(), polar.twa_deg(), polar.tws_kn(), polar.speed_kn(),
                             std::move(angles));
  if (!built.ok()) {
    return InvalidArgument(
        "beat_angle_deg %g / run_angle_deg %g do not fit polar '%s' (%s); a request angle "
        "replaces the polar's at every TWS, and the beat angle must stay below the run angle",
        request.beat_deg, request.run_deg, polar.name(), built.status().message());
  }
  return built;
}

}  // namespace wxroute
