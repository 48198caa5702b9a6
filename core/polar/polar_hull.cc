#include "core/polar/polar_hull.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/common/units.h"
#include "core/polar/polar.h"

namespace wxroute {
namespace {

// Sampling of the polar curve for the hull: at most this many degrees apart, and at every
// tabulated angle (where the curve has its kinks). The hull of the samples is within ~1e-7
// (relative) of the hull of the curve.
constexpr double kSampleDeg = 0.1;
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

struct Point {
  double x, y;   // x into the wind, y to the side of positive TWA
  double theta;  // signed TWA of the heading (the point's polar angle)
  int c;         // index along the curve (cyclic); -1 for the origin
};

double Cross(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }
double Cross(const Point& o, const Point& a, const Point& b) {
  return Cross(a.x - o.x, a.y - o.y, b.x - o.x, b.y - o.y);
}

bool Before(const Point& a, const Point& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); }

// Sorts the points (in the curve's order, the origin last) by x then y into *sorted, starting
// from the order the previous table sorted into (`order`, updated): tables a fraction of a knot
// apart sort nearly alike, so an insertion sort from there takes a few moves per point instead
// of std::sort's log n comparisons. The result is the one std::sort gives: the sorted order of
// distinct points is unique, and where two points coincide (only at the origin, where the
// polar's speed is 0) the hull below never reads which one came first, because an edge
// through the origin is skipped. Other coincident points, or too many moves, fall back to
// std::sort of the points as given.
void SortPoints(const std::vector<Point>& pts, std::vector<int>* order,
                std::vector<Point>* sorted) {
  const size_t n = pts.size();
  std::vector<Point>& s = *sorted;
  s.resize(n);
  for (size_t i = 0; i < n; ++i) s[i] = pts[size_t((*order)[i])];
  size_t moves = 0;
  const size_t budget = 32 * n;
  for (size_t i = 1; i < n && moves <= budget; ++i) {
    const Point p = s[i];
    size_t j = i;
    while (j > 0 && Before(p, s[j - 1]) && moves <= budget) {
      s[j] = s[j - 1];
      --j;
      ++moves;
    }
    s[j] = p;
  }
  bool exact = moves <= budget;
  for (size_t i = 1; exact && i < n; ++i) {
    if (!Before(s[i - 1], s[i]) && !(s[i].x == 0 && s[i].y == 0)) exact = false;
  }
  if (!exact) {
    s = pts;
    std::sort(s.begin(), s.end(), Before);
  }
  for (size_t i = 0; i < n; ++i) (*order)[i] = s[i].c < 0 ? int(n) - 1 : s[i].c;
}

// Andrew's monotone chain over points sorted by SortPoints; counter-clockwise, collinear points
// dropped. Writes the hull to *h (the buffers are reused from table to table: at ~3600 points
// they are large enough that allocating them afresh cost more than the hull).
void ConvexHull(const std::vector<Point>& pts, std::vector<Point>* hull) {
  std::vector<Point>& h = *hull;
  if (pts.size() < 3) {
    h = pts;
    return;
  }
  h.resize(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
}

// One side's sample angles, from the first tabulated TWA (or the polar's beat angle `start`
// when that is above it, so that the kink at the beat angle is a sample) to 180.
std::vector<double> SideAngles(const std::vector<double>& twa, double start) {
  std::vector<double> a;
  std::vector<double> knots;
  if (start > twa.front()) {
    knots.push_back(start);
    for (double t : twa) {
      if (t > start) knots.push_back(t);
    }
  } else {
    knots = twa;
  }
  if (knots.back() < 180) knots.push_back(180);
  for (size_t i = 0; i + 1 < knots.size(); ++i) {
    const int steps = std::max(1, int(std::ceil((knots[i + 1] - knots[i]) / kSampleDeg)));
    for (int s = 0; s < steps; ++s) a.push_back(knots[i] + (knots[i + 1] - knots[i]) * s / steps);
  }
  a.push_back(knots.back());
  return a;
}

// The TWS of the tables: every tabulated TWS, kSubdivisions steps between neighbours, and TWS
// 0 where the table starts above it.
std::vector<double> HullTwsAxis(const std::vector<double>& cols) {
  std::vector<double> tws;
  if (cols.front() > 0) tws.push_back(0.0);
  for (size_t i = 0; i < cols.size(); ++i) {
    tws.push_back(cols[i]);
    if (i + 1 < cols.size()) {
      for (int s = 1; s < PolarHull::kSubdivisions; ++s) {
        tws.push_back(cols[i] + (cols[i + 1] - cols[i]) * s / PolarHull::kSubdivisions);
      }
    }
  }
  if (tws.size() == 1) tws.push_back(tws[0] + 1.0);  // held above the last TWS anyway
  return tws;
}

// The hull's tables, one TWS after another, with the buffers reused between them.
class HullTabler {
 public:
  static constexpr int kSteps = PolarHull::kSteps;
  static constexpr double kStepDeg = PolarHull::kStepDeg;

  // What does not depend on the TWS, computed once: the table's angles (where the curve is on
  // the hull, its speed is read there). The samples' directions change only with the angles.
  explicit HullTabler(const Polar& polar)
      : polar_(polar),
        grid_deg_(kSteps + 1),
        grid_cos_(kSteps + 1),
        grid_sin_(kSteps + 1),
        grid_speed_(kSteps + 1) {
    for (int g = 0; g <= kSteps; ++g) {
      grid_deg_[g] = g * kStepDeg;
      const double rad = DegToRad(g * kStepDeg);
      grid_cos_[g] = std::cos(rad);
      grid_sin_[g] = std::sin(rad);
    }
  }

  // The table at `tws`: the hull's speed r per angle, and where the hull is an edge between
  // two headings, their TWAs t1 and t2 (NaN where it is the curve).
  void Table(double tws, double* r, float* t1, float* t2) {
    SetAngles(std::max(polar_.twa_deg().front(), polar_.BeatDegAt(tws)));
    SetDirections();
    pts_.resize(size_t(n_) + 1);
    polar_.SpeedsAtTws(tws, theta_.data(), theta_.size(), speed_.data());
    polar_.SpeedsAtTws(tws, grid_deg_.data(), grid_deg_.size(), grid_speed_.data());
    for (int c = 0; c < n_; ++c) {
      const double p = speed_[c];
      pts_[c] = {p * cos_theta_[c], p * sin_theta_[c], theta_[c], c};
    }
    pts_[n_] = {0.0, 0.0, 0.0, -1};
    SortPoints(pts_, &order_, &sorted_);
    ConvexHull(sorted_, &v_);
    const int hn = int(v_.size());
    phi_.resize(hn);
    for (int e = 0; e < hn; ++e) phi_[e] = RadToDeg(std::atan2(v_[e].y, v_[e].x));
    for (int e = 0; hn >= 3 && e < hn; ++e)
      Edge(v_[e], v_[(e + 1) % hn], phi_[e], phi_[(e + 1) % hn], r, t1, t2);
    r[kSteps + 1] = r[kSteps];
  }

 private:
  // The curve's points in cyclic order of their angle: +a0 .. +180, then -a(J-2) .. -a0 (the
  // duplicate of a0 = 0 left out). Neighbours along this order are joined by the curve itself,
  // except -a0 and +a0 across the no-go zone. a0 is the first tabulated angle, or the polar's
  // beat angle at the table's TWS when it states one above that (so the angles depend on TWS).
  void SetAngles(double start) {
    if (start == theta_start_) return;
    theta_start_ = start;
    const std::vector<double> side = SideAngles(polar_.twa_deg(), start);
    theta_.assign(side.begin(), side.end());
    for (size_t j = side.size() - 1; j-- > 0;) {
      if (j == 0 && side[0] == 0) break;
      theta_.push_back(-side[j]);
    }
    n_ = int(theta_.size());
    gap_ = side[0] > 0;
  }

  void SetDirections() {
    if (directions_start_ == theta_start_) return;
    directions_start_ = theta_start_;
    cos_theta_.resize(size_t(n_));
    sin_theta_.resize(size_t(n_));
    speed_.resize(size_t(n_));
    order_.resize(size_t(n_) + 1);
    for (int c = 0; c <= n_; ++c) order_[size_t(c)] = c;
    for (int c = 0; c < n_; ++c) {
      const double rad = DegToRad(theta_[c]);
      cos_theta_[c] = std::cos(rad);
      sin_theta_[c] = std::sin(rad);
    }
  }

  bool Joined(int c1, int c2) const {
    if (c1 < 0 || c2 < 0) return false;
    const int d = ((c2 - c1) % n_ + n_) % n_;
    if (d != 1 && d != n_ - 1) return false;
    if (gap_ && ((c1 == 0 && c2 == n_ - 1) || (c1 == n_ - 1 && c2 == 0))) return false;
    return true;
  }

  // The table's angles from a's angle counter-clockwise to b's (less than 180 degrees), on the
  // hull's edge a -> b.
  void Edge(const Point& a, const Point& b, double phi_a, double phi_b, double* r, float* t1,
            float* t2) const {
    const double cab = Cross(a.x, a.y, b.x, b.y);
    if (!(cab > 0)) return;  // an edge through the origin: nothing beyond it
    const double span = Wrap360(phi_b - phi_a);
    const bool curve = Joined(a.c, b.c);
    for (int s = int(std::ceil(phi_a / kStepDeg)); s * kStepDeg <= phi_a + span; ++s) {
      const double beta = Wrap360(s * kStepDeg);
      if (beta > 180 + 1e-9) continue;
      const int g = std::clamp(int(std::lround(beta / kStepDeg)), 0, kSteps);
      const double ux = grid_cos_[g], uy = grid_sin_[g];
      if (curve) {
        r[g] = grid_speed_[g];
        t1[g] = t2[g] = kNaNf;
      } else {
        const double denom = Cross(ux, uy, b.x - a.x, b.y - a.y);
        r[g] = denom > 0 ? cab / denom : 0.0;
        t1[g] = float(a.theta);
        t2[g] = float(b.theta);
      }
    }
  }

  const Polar& polar_;
  std::vector<double> theta_;
  int n_ = 0;
  bool gap_ = false;
  double theta_start_ = -1;
  std::vector<double> grid_deg_, grid_cos_, grid_sin_, grid_speed_;
  std::vector<double> cos_theta_, sin_theta_, speed_, phi_;
  std::vector<Point> pts_, sorted_, v_;
  std::vector<int> order_;  // SortPoints' order from the previous table; reset with the angles
  double directions_start_ = -1;
};

}  // namespace

std::shared_ptr<const PolarHull> PolarHull::Build(const Polar& polar) {
  auto hull = std::shared_ptr<PolarHull>(new PolarHull());
  PolarHull& h = *hull;
  h.tws_ = HullTwsAxis(polar.tws_kn());
  h.speed_.assign(h.tws_.size() * kTableSize, 0.0);
  h.twa1_.assign(h.tws_.size() * kTableSize, kNaNf);
  h.twa2_.assign(h.tws_.size() * kTableSize, kNaNf);
  HullTabler tabler(polar);
  for (size_t k = 0; k < h.tws_.size(); ++k) {
    tabler.Table(h.tws_[k], &h.speed_[k * kTableSize], &h.twa1_[k * kTableSize],
                 &h.twa2_[k * kTableSize]);
  }
  // The table pairs (Blend::pair) and Bracket's buckets.
  h.pair_.resize((h.tws_.size() - 1) * kTableSize * 2);
  for (size_t k = 0; k + 1 < h.tws_.size(); ++k) {
    const double* a = h.table(k);
    const double* b = h.table(k + 1);
    double* p = &h.pair_[k * kTableSize * 2];
    for (int i = 0; i < kTableSize; ++i) {
      p[2 * i] = a[i];
      p[2 * i + 1] = b[i];
    }
  }
  // Buckets about one TWS step wide (at most kMaxBuckets), each with the first table index whose
  // TWS is at least the start of the bucket before it, where Bracket starts its scan.
  constexpr size_t kMaxBuckets = 4096;
  double step = h.tws_.back();
  for (size_t k = 0; k + 1 < h.tws_.size(); ++k) step = std::min(step, h.tws_[k + 1] - h.tws_[k]);
  const double top = h.tws_.back();
  const size_t buckets =
      step > 0 && top > 0 ? std::clamp(size_t(std::ceil(top / step)), size_t(1), kMaxBuckets) : 1;
  h.buckets_per_kn_ = top > 0 ? double(buckets) / top : 0.0;
  h.bucket_start_.resize(buckets + 1);
  for (size_t b = 0; b <= buckets; ++b) {
    const double from = b == 0 ? 0.0 : double(b - 1) / h.buckets_per_kn_;
    h.bucket_start_[b] =
        uint32_t(std::lower_bound(h.tws_.begin(), h.tws_.end(), from) - h.tws_.begin());
  }
  return hull;
}

void PolarHull::Bracket(double tws_kn, size_t* k, double* w) const {
  if (!(tws_kn > 0)) tws_kn = 0;  // also maps NaN to calm
  const size_t last = tws_.size() - 1;
  if (tws_kn >= tws_[last]) {
    *k = last - 1;
    *w = 1.0;
    return;
  }
  // The first TWS above tws_kn (what upper_bound finds; >= 1 as tws_[0] <= 0 < tws_kn or both
  // 0), scanned from its bucket's start: every TWS before that start lies a bucket or more
  // below tws_kn, and a bucket holds about one TWS step, so the scan takes 1-3 steps.
  const size_t bucket = std::min(size_t(tws_kn * buckets_per_kn_), bucket_start_.size() - 1);
  size_t hi = std::max<size_t>(bucket_start_[bucket], 1);
  while (tws_[hi] <= tws_kn) ++hi;  // stops at last at the latest: tws_kn < tws_[last]
  *k = hi - 1;
  *w = (tws_kn - tws_[hi - 1]) / (tws_[hi] - tws_[hi - 1]);
}

PolarHull::Blend PolarHull::BlendAtTws(double tws_kn, double scale) const {
  size_t k;
  double w;
  Bracket(tws_kn, &k, &w);
  return {table(k), table(k + 1), &pair_[k * kTableSize * 2], scale * (1 - w), scale * w};
}

void PolarHull::TableAtTws(double tws_kn, double scale, double* out) const {
  const Blend blend = BlendAtTws(tws_kn, scale);
  for (int i = 0; i < kTableSize; ++i) {
    out[i] = blend.weight_a * blend.a[i] + blend.weight_b * blend.b[i];
  }
}

double PolarHull::SpeedKn(double beta_deg, double tws_kn) const {
  if (!std::isfinite(beta_deg)) return 0.0;
  double t[kTableSize];
  TableAtTws(tws_kn, 1.0, t);
  const double r = std::fabs(std::fmod(beta_deg, 360.0));
  const double x = (r > 180.0 ? 360.0 - r : r) / kStepDeg;
  const int i = std::min(int(x), kSteps);
  const double f = x - i;
  return t[i] + f * (t[i + 1] - t[i]);
}

PolarHull::Mix PolarHull::MixAt(double beta_deg, double tws_kn) const {
  Mix m;
  const double r = std::isfinite(beta_deg) ? std::fabs(std::fmod(beta_deg, 360.0)) : 0.0;
  const double b = r > 180.0 ? 360.0 - r : r;
  m.twa1_deg = m.twa2_deg = b;
  size_t k;
  double w;
  Bracket(tws_kn, &k, &w);
  // The nearer table, but never the all-zero TWS 0 one (whose headings are those above it).
  size_t kk = w >= 0.5 ? k + 1 : k;
  if (tws_[kk] == 0 && kk + 1 < tws_.size()) ++kk;
  const int g = std::clamp(int(std::lround(b / kStepDeg)), 0, kSteps);
  const double t1 = twa1_[kk * kTableSize + g], t2 = twa2_[kk * kTableSize + g];
  if (std::isnan(t1) || std::isnan(t2)) return m;
  m.single = false;
  // The first heading is the one nearer to beta (the tack or gybe on beta's side).
  const bool swap = std::fabs(Wrap180(t2 - b)) < std::fabs(Wrap180(t1 - b));
  m.twa1_deg = swap ? t2 : t1;
  m.twa2_deg = swap ? t1 : t2;
  return m;
}

}  // namespace wxroute
