#include "core/cost/arc_cost.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/common/units.h"
#include "core/cost/kernel_target.h"
#include "core/cost/wave_factor.h"
#include "core/weather/gridded_weather.h"

namespace wxroute {
namespace {

constexpr int kBlock = 64;
// Fixed-point steps of the heading that holds the course against the current (see SailArc).
constexpr int kCurrentIterations = 3;
constexpr double kInf = std::numeric_limits<double>::infinity();

// |angle| after wrapping to [-180, 180): the TWA of a heading relative to the wind's "from".
// Valid for a in [-540, 540): frame bearings and the wind's frame direction are in [0, 360) and
// the heading correction for a current is within +-90. Two selects instead of floor(), which
// the vectoriser does not take.
template <typename T>
inline T AbsWrap180(T a) {
  a += a < T(-180) ? T(360) : T(0);
  a -= a >= T(180) ? T(360) : T(0);
  return std::fabs(a);
}

// asin for |x| <= 1 without branches or library calls, so that it vectorises: glibc's vector
// asin is only reachable under -ffast-math, which would break the infinities the recursion
// relies on. Cephes' asinf polynomial, relative error below 3e-7; it only steers the heading
// iteration, the constraint itself uses x exactly.
template <typename T>
inline T PolyAsin(T x) {
  const T a = std::fabs(x);
  const bool big = a > T(0.5);
  const T z = big ? T(0.5) * (T(1) - a) : a * a;
  const T root = std::sqrt(z);  // z >= 0; computed on every lane so the loop vectorises
  const T s = big ? root : a;
  const T p = ((((T(4.2163199048E-2) * z + T(2.4181311049E-2)) * z + T(4.5470025998E-2)) * z +
                T(7.4953002686E-2)) *
                   z +
               T(1.6666752422E-1)) *
                  z * s +
              s;
  const T r = big ? T(kPi / 2) - T(2) * p : p;
  return std::copysign(r, x);
}

// A PolarCurve in the arithmetic of the loop that evaluates it.
template <typename T>
struct Curve {
  T first_twa, base;
  int knot_count;
  T knot[PolarCurve::kMaxKnots], change[PolarCurve::kMaxKnots];
  explicit Curve(const PolarCurve& c)
      : first_twa(T(c.first_twa_deg)), base(T(c.base_kn)), knot_count(c.knot_count) {
    for (int k = 0; k < knot_count; ++k) {
      knot[k] = T(c.knot_deg[k]);
      change[k] = T(c.slope_change[k]);
    }
  }
};

// Speeds on the curve for twa[0..len) into speed[0..len).
template <typename T>
inline void CurveSpeeds(const Curve<T>& curve, const T* twa, int len, T* speed) {
  for (int t = 0; t < len; ++t) speed[t] = curve.base;
  for (int k = 0; k < curve.knot_count; ++k) {
    const T knot = curve.knot[k], change = curve.change[k];
    for (int t = 0; t < len; ++t) speed[t] += change * std::max(T(0), twa[t] - knot);
  }
  const T first = curve.first_twa;
  for (int t = 0; t < len; ++t) speed[t] = twa[t] < first ? T(0) : speed[t];
}

// The heading correction (degrees) that holds the course against a current, by fixed-point
// steps delta <- asin(-c_perp / p(heading + delta)) from delta = 0. Single precision: it only
// chooses where the polar is read; the speed over ground is computed in double from it.
inline void HeadingCorrection(const Curve<float>& curve, const double* brg, double psi,
                              const float* c_perp, int len, float* twa, float* speed,
                              float* delta) {
  for (int t = 0; t < len; ++t) delta[t] = 0;
  for (int it = 0; it + 1 < kCurrentIterations; ++it) {
    for (int t = 0; t < len; ++t) twa[t] = AbsWrap180(float(brg[t] - psi) + delta[t]);
    CurveSpeeds(curve, twa, len, speed);
    for (int t = 0; t < len; ++t) {
      const float p = speed[t] > 0 ? speed[t] : 1.0f;
      const float x = speed[t] > 0 ? -c_perp[t] / p : 0.0f;
      delta[t] = float(kDegPerRad) * PolyAsin(std::clamp(x, -1.0f, 1.0f));
    }
  }
}

inline int64_t UpdateLabels(const double* cost, const double* ok, double f_i, int64_t i, int len,
                            double* f_next, int64_t* pred_next) {
  int64_t no_speed = 0;
  for (int t = 0; t < len; ++t) {
    const double candidate = f_i + cost[t];
    no_speed += ok[t] > 0 ? 0 : 1;
    const bool better = candidate < f_next[t];
    f_next[t] = better ? candidate : f_next[t];
    pred_next[t] = better ? i : pred_next[t];
  }
  return no_speed;
}

// Hull speeds from a node's blend of two hull tables for twa[0..len) in [0, 180] (linear between
// the steps), and with kSlope the slope there (knots per degree of TWA). Each step's value is
// wa x a[i] + wb x b[i], the entry PolarHull::TableAtTws would have stored, bit for bit.
template <bool kSlope>
WXROUTE_INLINE void HullTableSpeeds(const PolarHull::Blend& blend, const double* twa, int len,
                                    double* speed, double* slope) {
  constexpr double kPerStep = 1.0 / PolarHull::kStepDeg;
  const double* a = blend.a;
  const double* b = blend.b;
  const double wa = blend.weight_a, wb = blend.weight_b;
  for (int t = 0; t < len; ++t) {
    const double x = twa[t] * kPerStep;
    const int i = std::clamp(int(x), 0, PolarHull::kSteps);
    const double lo = wa * a[i] + wb * b[i], hi = wa * a[i + 1] + wb * b[i + 1];
    speed[t] = lo + (x - double(i)) * (hi - lo);
    if constexpr (kSlope) slope[t] = (hi - lo) * kPerStep;
  }
}
WXROUTE_INLINE void TableSpeeds(const PolarHull::Blend& blend, const double* twa, int len,
                                double* speed, double* slope) {
  HullTableSpeeds<true>(blend, twa, len, speed, slope);
}
// Without the slope (what the arcs without a current need), len <= 2 kBlock: the same
// arithmetic as HullTableSpeeds, bit for bit, but each arc's four table values read as one
// contiguous load from the interleaved tables (blend.pair + 2 i: a[i], b[i], a[i + 1],
// b[i + 1]) instead of four gathers, which the vectoriser did one lane at a time; four arcs'
// values are then transposed into lanes. The indices and fractions are vector loops.
WXROUTE_INLINE void TableSpeedsOnly(const PolarHull::Blend& blend, const double* twa, int len,
                                    double* speed) {
  typedef double V4 __attribute__((vector_size(32)));
  typedef int64_t I4 __attribute__((vector_size(32)));
  constexpr double kPerStep = 1.0 / PolarHull::kStepDeg;
  alignas(64) int offset[2 * kBlock];
  alignas(64) double frac[2 * kBlock];
  for (int t = 0; t < len; ++t) {
    const double x = twa[t] * kPerStep;
    const int i = std::clamp(int(x), 0, PolarHull::kSteps);
    offset[t] = 2 * i;
    frac[t] = x - double(i);
  }
  const double* pair = blend.pair;
  const double wa = blend.weight_a, wb = blend.weight_b;
  const V4 w = {wa, wb, wa, wb};
  int t = 0;
  for (; t + 4 <= len; t += 4) {
    V4 p0, p1, p2, p3, f;
    std::memcpy(&p0, pair + offset[t], sizeof(V4));
    std::memcpy(&p1, pair + offset[t + 1], sizeof(V4));
    std::memcpy(&p2, pair + offset[t + 2], sizeof(V4));
    std::memcpy(&p3, pair + offset[t + 3], sizeof(V4));
    p0 *= w;
    p1 *= w;
    p2 *= w;
    p3 *= w;
    // {lo0, lo1, hi0, hi1} and {lo2, lo3, hi2, hi3}: wa a + wb b, as HullTableSpeeds adds them.
    const V4 s01 =
        __builtin_shuffle(p0, p1, I4{0, 4, 2, 6}) + __builtin_shuffle(p0, p1, I4{1, 5, 3, 7});
    const V4 s23 =
        __builtin_shuffle(p2, p3, I4{0, 4, 2, 6}) + __builtin_shuffle(p2, p3, I4{1, 5, 3, 7});
    const V4 lo = __builtin_shuffle(s01, s23, I4{0, 1, 4, 5});
    const V4 hi = __builtin_shuffle(s01, s23, I4{2, 3, 6, 7});
    std::memcpy(&f, frac + t, sizeof(V4));
    const V4 s = lo + f * (hi - lo);
    std::memcpy(speed + t, &s, sizeof(V4));
  }
  for (; t < len; ++t) {
    const double* p = pair + offset[t];
    const double lo = wa * p[0] + wb * p[1], hi = wa * p[2] + wb * p[3];
    speed[t] = lo + frac[t] * (hi - lo);
  }
}

// sin and cos for |x| <= pi/2 by their Taylor series, without branches or library calls so that
// they vectorise (as PolyAsin). Truncation error below 7e-12 (double: terms to x^15 and x^16).
template <typename T>
inline T PolySin(T x) {
  const T z = x * x;
  return x * (T(1) +
              z * (T(-1.0 / 6) +
                   z * (T(1.0 / 120) +
                        z * (T(-1.0 / 5040) +
                             z * (T(1.0 / 362880) +
                                  z * (T(-1.0 / 39916800) + z * (T(1.0 / 6227020800) +
                                                                 z * T(-1.0 / 1307674368000))))))));
}
template <typename T>
inline T PolyCos(T x) {
  const T z = x * x;
  return T(1) +
         z * (T(-1.0 / 2) +
              z * (T(1.0 / 24) +
                   z * (T(-1.0 / 720) +
                        z * (T(1.0 / 40320) +
                             z * (T(-1.0 / 3628800) +
                                  z * (T(1.0 / 479001600) + z * (T(-1.0 / 87178291200) +
                                                                 z * T(1.0 / 20922789888000))))))));
}

// The angle delta (radians) between the course and the direction made good through the water
// that holds the course against a current with the hull: the root of
// F(delta) = r(brg + delta) sin(delta) + c_perp (the velocity across the arc) in [-pi/2, pi/2],
// by a first step asin(-c_perp / r(brg)) (the paper's), then Newton steps kept inside a
// bracket that shrinks with the sign of F, bisecting where a Newton step would leave it (at the
// hull's corners, where r' jumps). F
// increases over the front of a convex set around the origin. Single precision: the steps only
// choose the direction; the speed is computed in double from it and checked (HullOverGround).
constexpr int kHullNewtonSteps = 5;  // after the first, arcsine, step

// The hull r and dr/d(angle) (per radian) at a signed angle a (degrees, [-540, 540)) off the wind.
WXROUTE_INLINE void HullAtAngle(const PolarHull::Blend& blend, float a, float* r, float* dr) {
  constexpr float kPerStep = float(1.0 / PolarHull::kStepDeg);
  a += a < -180.0f ? 360.0f : 0.0f;
  a -= a >= 180.0f ? 360.0f : 0.0f;
  const float u = std::fabs(a) * kPerStep;
  const int i = std::clamp(int(u), 0, PolarHull::kSteps);
  const double wa = blend.weight_a, wb = blend.weight_b;
  const float r0 = float(wa * blend.a[i] + wb * blend.b[i]);
  const float r1 = float(wa * blend.a[i + 1] + wb * blend.b[i + 1]);
  *r = r0 + (u - float(i)) * (r1 - r0);
  *dr = (a < 0 ? r0 - r1 : r1 - r0) * (kPerStep * float(kDegPerRad));
}

WXROUTE_INLINE void HullCorrection(const PolarHull::Blend& table, const double* brg, double psi,
                                   const float* c_perp, int len, float* delta) {
  constexpr float kDeg = float(kDegPerRad);
  constexpr float kHalfPi = float(kPi / 2);
  alignas(64) float lo[kBlock], hi[kBlock];
  // F(0) = c_perp starts the bracket; the first step is the paper's,
  // delta = asin(-c_perp / r(brg)), exact where r is locally constant.
  for (int t = 0; t < len; ++t) {
    float r, dr;
    HullAtAngle(table, float(brg[t] - psi), &r, &dr);
    const float x = r > 0 ? -c_perp[t] / (r > 0 ? r : 1.0f) : 0.0f;
    delta[t] = PolyAsin(std::clamp(x, -1.0f, 1.0f));
    lo[t] = c_perp[t] < 0 ? 0.0f : -kHalfPi;
    hi[t] = c_perp[t] < 0 ? kHalfPi : 0.0f;
  }
  for (int it = 0; it < kHullNewtonSteps; ++it) {
    for (int t = 0; t < len; ++t) {
      const float d = delta[t];
      float r, dr;
      HullAtAngle(table, float(brg[t] - psi) + kDeg * d, &r, &dr);
      const float sn = PolySin(d), cs = PolyCos(d);
      const float f = r * sn + c_perp[t];
      const float df = dr * sn + r * cs;
      const float l = f < 0 ? d : lo[t], h = f < 0 ? hi[t] : d;
      // The Newton step where the slope is positive and the step stays in the bracket, else the
      // bracket's middle (one select per comparison, so that every target vectorises).
      const float mid = 0.5f * (l + h);
      const float newton = df > 0 ? d - f / (df > 0 ? df : 1.0f) : mid;
      const float above = newton < l ? mid : newton;
      lo[t] = l;
      hi[t] = h;
      delta[t] = above > h ? mid : above;
    }
  }
}

// The speed over ground along the arc from the angle delta of the direction made good through
// the water, in double precision: the hull speed r in that direction and
// SOG = r cos(delta) + c_par, accepted only where the velocity across the arc,
// r sin(delta) + c_perp, is zero to 1e-4 r (the steps converged). Elsewhere (no direction within
// 90 degrees of the course holds it) the arc is infeasible: never a speed that cannot be sailed.
WXROUTE_INLINE void HullOverGround(const PolarHull::Blend& table, const double* brg, double psi,
                                   const float* delta_in, const double* c_par, const double* c_perp,
                                   const double* d, int len, double* twa, double* speed,
                                   double* slope, double* sog, double* cost) {
  for (int t = 0; t < len; ++t)
    twa[t] = AbsWrap180(brg[t] - psi + kDegPerRad * double(delta_in[t]));
  TableSpeeds(table, twa, len, speed, slope);
  for (int t = 0; t < len; ++t) {
    const double r = speed[t];
    const double delta = double(delta_in[t]);
    const double along = r * PolyCos(delta) + c_par[t];
    const bool ok = r > 0 && std::fabs(r * PolySin(delta) + c_perp[t]) <= 1e-4 * r && along > 0;
    sog[t] = ok ? along : 0.0;
    cost[t] = ok ? d[t] / (ok ? along : 1.0) : kInf;
  }
}

// The hours (cost) of one block of len <= kBlock arcs and what counts as a speed for them
// (ok > 0: feasible), for each arc model with and without a current.
WXROUTE_INLINE void HullNoCurrentBlock(const NodeCost& node, const double* brg, const double* d,
                                       int len, double* cost, double* ok) {
  alignas(64) double twa[kBlock];
  const double psi = node.wind_from_frame_deg;
  for (int t = 0; t < len; ++t) twa[t] = AbsWrap180(brg[t] - psi);
  TableSpeedsOnly(node.hull, twa, len, ok);
  for (int t = 0; t < len; ++t) cost[t] = ok[t] > 0 ? d[t] / ok[t] : kInf;
}

// ArcHoursPair without a current: both sets' TWAs side by side in one block of 2 len lanes.
WXROUTE_KERNEL
void HullNoCurrentPair(const NodeCost& node, const double* distance_nm, const double* brg_a,
                       double* hours_a, const double* brg_b, double* hours_b, int m,
                       int64_t no_speed[2]) {
  alignas(64) double twa[2 * kBlock], d[2 * kBlock], speed[2 * kBlock], cost[2 * kBlock];
  const double psi = node.wind_from_frame_deg;
  int64_t none_a = 0, none_b = 0;
  for (int j0 = 0; j0 < m; j0 += kBlock) {
    const int len = std::min(kBlock, m - j0);
    for (int t = 0; t < len; ++t) {
      twa[t] = AbsWrap180(brg_a[j0 + t] - psi);
      d[t] = distance_nm[j0 + t];
    }
    for (int t = 0; t < len; ++t) {
      twa[len + t] = AbsWrap180(brg_b[j0 + t] - psi);
      d[len + t] = distance_nm[j0 + t];
    }
    TableSpeedsOnly(node.hull, twa, 2 * len, speed);
    for (int t = 0; t < 2 * len; ++t) cost[t] = speed[t] > 0 ? d[t] / speed[t] : kInf;
    for (int t = 0; t < len; ++t) {
      hours_a[j0 + t] = cost[t];
      none_a += speed[t] > 0 ? 0 : 1;
    }
    for (int t = 0; t < len; ++t) {
      hours_b[j0 + t] = cost[len + t];
      none_b += speed[len + t] > 0 ? 0 : 1;
    }
  }
  no_speed[0] = none_a;
  no_speed[1] = none_b;
}

WXROUTE_INLINE void HullWithCurrentBlock(const NodeCost& node, const double* brg, const double* d,
                                         const double* sb, const double* cb, int len, double* cost,
                                         double* ok) {
  alignas(64) double twa[kBlock], speed[kBlock], slope[kBlock], c_par[kBlock], c_perp[kBlock];
  alignas(64) float x[kBlock], c_perp_f[kBlock];
  const double psi = node.wind_from_frame_deg;
  const double cx = node.current_x_kn, cy = node.current_y_kn;
  for (int t = 0; t < len; ++t) {
    c_par[t] = cx * sb[t] + cy * cb[t];   // current along the arc
    c_perp[t] = cx * cb[t] - cy * sb[t];  // current to the right of the arc
    c_perp_f[t] = float(c_perp[t]);
  }
  HullCorrection(node.hull, brg, psi, c_perp_f, len, x);
  HullOverGround(node.hull, brg, psi, x, c_par, c_perp, d, len, twa, speed, slope, ok, cost);
}

WXROUTE_INLINE void PaperNoCurrentBlock(const NodeCost& node, const Curve<double>& curve,
                                        const double* brg, const double* d, int len, double* cost,
                                        double* ok) {
  alignas(64) double twa[kBlock];
  const double psi = node.wind_from_frame_deg;
  for (int t = 0; t < len; ++t) twa[t] = AbsWrap180(brg[t] - psi);
  CurveSpeeds(curve, twa, len, ok);
  for (int t = 0; t < len; ++t) cost[t] = d[t] / ok[t];  // +inf where the speed is 0
}

WXROUTE_INLINE void PaperWithCurrentBlock(const NodeCost& node, const Curve<double>& curve,
                                          const Curve<float>& curve_f, const double* brg,
                                          const double* d, const double* sb, const double* cb,
                                          int len, double* cost, double* ok) {
  alignas(64) double twa[kBlock], speed[kBlock], c_par[kBlock], c_perp[kBlock];
  alignas(64) float twa_f[kBlock], speed_f[kBlock], delta_f[kBlock], c_perp_f[kBlock];
  const double psi = node.wind_from_frame_deg;
  const double cx = node.current_x_kn, cy = node.current_y_kn;
  for (int t = 0; t < len; ++t) {
    c_par[t] = cx * sb[t] + cy * cb[t];   // current along the arc
    c_perp[t] = cx * cb[t] - cy * sb[t];  // current to the right of the arc
    c_perp_f[t] = float(c_perp[t]);
  }
  HeadingCorrection(curve_f, brg, psi, c_perp_f, len, twa_f, speed_f, delta_f);
  for (int t = 0; t < len; ++t) twa[t] = AbsWrap180(brg[t] + double(delta_f[t]) - psi);
  CurveSpeeds(curve, twa, len, speed);
  for (int t = 0; t < len; ++t) {
    const double p = speed[t];
    const double x = -c_perp[t] / (p > 0 ? p : 1.0);
    const double along = p * std::sqrt(std::max(0.0, 1.0 - x * x)) + c_par[t];
    const bool good = p > 0 && std::fabs(x) < 1.0 && along > 0;
    ok[t] = good ? along : 0.0;
    cost[t] = good ? d[t] / (good ? along : 1.0) : kInf;
  }
}

inline int64_t CountNoSpeed(const double* ok, int len) {
  int64_t no_speed = 0;
  for (int t = 0; t < len; ++t) no_speed += ok[t] > 0 ? 0 : 1;
  return no_speed;
}

// Every block of m arcs through `block(j0, len, cost, ok)`: into the labels (f_next, pred_next)
// when `hours` is null, else the costs into hours[0..m).
template <typename Block>
WXROUTE_INLINE int64_t ForEachBlock(int m, double f_i, int64_t i, double* f_next,
                                    int64_t* pred_next, double* hours, Block block) {
  alignas(64) double cost[kBlock], ok[kBlock];
  int64_t no_speed = 0;
  for (int j0 = 0; j0 < m; j0 += kBlock) {
    const int len = std::min(kBlock, m - j0);
    if (hours) {
      block(j0, len, hours + j0, ok);
      no_speed += CountNoSpeed(ok, len);
    } else {
      block(j0, len, cost, ok);
      no_speed += UpdateLabels(cost, ok, f_i, i, len, f_next + j0, pred_next + j0);
    }
  }
  return no_speed;
}

WXROUTE_KERNEL
int64_t HullNoCurrentArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                          const double* frame_bearing_deg, int m, double* f_next,
                          int64_t* pred_next, double* hours) {
  return ForEachBlock(m, f_i, i, f_next, pred_next, hours,
                      [&](int j0, int len, double* cost, double* ok) WXROUTE_LAMBDA_INLINE {
                        HullNoCurrentBlock(node, frame_bearing_deg + j0, distance_nm + j0, len,
                                           cost, ok);
                      });
}

WXROUTE_KERNEL
int64_t HullWithCurrentArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                            const double* frame_bearing_deg, const double* sin_b,
                            const double* cos_b, int m, double* f_next, int64_t* pred_next,
                            double* hours) {
  return ForEachBlock(m, f_i, i, f_next, pred_next, hours,
                      [&](int j0, int len, double* cost, double* ok) WXROUTE_LAMBDA_INLINE {
                        HullWithCurrentBlock(node, frame_bearing_deg + j0, distance_nm + j0,
                                             sin_b + j0, cos_b + j0, len, cost, ok);
                      });
}

WXROUTE_KERNEL
int64_t PaperNoCurrentArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                           const double* frame_bearing_deg, int m, double* f_next,
                           int64_t* pred_next, double* hours) {
  const Curve<double> curve(node.curve);
  return ForEachBlock(m, f_i, i, f_next, pred_next, hours,
                      [&](int j0, int len, double* cost, double* ok) WXROUTE_LAMBDA_INLINE {
                        PaperNoCurrentBlock(node, curve, frame_bearing_deg + j0, distance_nm + j0,
                                            len, cost, ok);
                      });
}

WXROUTE_KERNEL
int64_t PaperWithCurrentArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                             const double* frame_bearing_deg, const double* sin_b,
                             const double* cos_b, int m, double* f_next, int64_t* pred_next,
                             double* hours) {
  const Curve<double> curve(node.curve);
  const Curve<float> curve_f(node.curve);
  return ForEachBlock(m, f_i, i, f_next, pred_next, hours,
                      [&](int j0, int len, double* cost, double* ok) WXROUTE_LAMBDA_INLINE {
                        PaperWithCurrentBlock(node, curve, curve_f, frame_bearing_deg + j0,
                                              distance_nm + j0, sin_b + j0, cos_b + j0, len, cost,
                                              ok);
                      });
}

int64_t DispatchArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                     const double* frame_bearing_deg, const double* frame_bearing_sin,
                     const double* frame_bearing_cos, int m, double* f_next, int64_t* pred_next,
                     double* hours) {
  if (node.model == ArcModel::kHull) {
    if (node.has_current) {
      return HullWithCurrentArcs(node, f_i, i, distance_nm, frame_bearing_deg, frame_bearing_sin,
                                 frame_bearing_cos, m, f_next, pred_next, hours);
    }
    return HullNoCurrentArcs(node, f_i, i, distance_nm, frame_bearing_deg, m, f_next, pred_next,
                             hours);
  }
  if (node.has_current) {
    return PaperWithCurrentArcs(node, f_i, i, distance_nm, frame_bearing_deg, frame_bearing_sin,
                                frame_bearing_cos, m, f_next, pred_next, hours);
  }
  return PaperNoCurrentArcs(node, f_i, i, distance_nm, frame_bearing_deg, m, f_next, pred_next,
                            hours);
}

}  // namespace

NodeConditions ConditionsFromSample(const WeatherSample& sample) {
  NodeConditions c;
  double wu = sample.wind_u_mps, wv = sample.wind_v_mps;
  if (sample.has_current) {
    c.has_current = true;
    c.current_kn = std::hypot(sample.current_u_mps, sample.current_v_mps) * kKnotsPerMps;
    c.current_towards_deg = TowardsDirectionDeg(sample.current_u_mps, sample.current_v_mps);
    wu -= sample.current_u_mps;
    wv -= sample.current_v_mps;
  }
  c.tws_kn = std::hypot(wu, wv) * kKnotsPerMps;
  c.twd_deg = FromDirectionDeg(wu, wv);
  if (sample.has_waves) {
    c.hs_m = sample.hs_m;
    c.wave_factor = WaveSpeedFactor(sample.hs_m);
  }
  return c;
}

const char* ArcModelName(ArcModel model) { return model == ArcModel::kHull ? "hull" : "paper"; }

const char* ArcWeatherName(ArcWeather weather) {
  return weather == ArcWeather::kTrapezoid ? "trapezoid" : "start";
}

StatusOr<ArcWeather> ParseArcWeather(std::string_view name) {
  if (name == "trapezoid") return ArcWeather::kTrapezoid;
  if (name == "start") return ArcWeather::kStartNode;
  return InvalidArgument(
      "arc weather '%s' is not known; use trapezoid (the default: the weather at both ends of "
      "each arc) or start (at its start node only, the paper's)",
      name.substr(0, 64));
}

void MakeNodeCost(const NodeConditions& conditions, const Polar& polar, double performance_scale,
                  double north_offset_deg, ArcModel model, NodeCost* out, const PolarHull* hull) {
  out->model = model;
  out->scale = performance_scale * conditions.wave_factor;
  out->tws_kn = conditions.tws_kn;
  if (model == ArcModel::kHull) {
    out->hull = (hull ? *hull : polar.hull()).BlendAtTws(conditions.tws_kn, out->scale);
    out->polar = &polar;
  } else {
    polar.CurveAtTws(conditions.tws_kn, out->scale, &out->curve);
    out->polar = nullptr;
  }
  out->wind_from_frame_deg = Wrap360(conditions.twd_deg - north_offset_deg);
  out->has_current = conditions.has_current && conditions.current_kn > 0;
  const double towards_frame = DegToRad(conditions.current_towards_deg - north_offset_deg);
  out->current_x_kn = out->has_current ? conditions.current_kn * std::sin(towards_frame) : 0.0;
  out->current_y_kn = out->has_current ? conditions.current_kn * std::cos(towards_frame) : 0.0;
}

namespace {

// A single heading: the second equals the first.
void SingleHeading(ArcSailing* s) {
  s->heading2_frame_deg = s->heading_frame_deg;
  s->twa2_deg = s->twa_deg;
  s->stw2_kn = s->stw_kn;
  s->share1 = 1;
  s->made_good_frame_deg = s->heading_frame_deg;
  s->made_good_kn = s->stw_kn;
}

ArcSailing SailArcPaper(const NodeCost& node, double distance_nm, double frame_bearing_deg,
                        double frame_bearing_sin, double frame_bearing_cos) {
  // The same steps as the vector loops, one lane wide, so the waypoints report exactly what the
  // solver used.
  ArcSailing s;
  const Curve<double> curve(node.curve);
  const double psi = node.wind_from_frame_deg;
  if (!node.has_current) {
    s.twa_deg = AbsWrap180(frame_bearing_deg - psi);
    CurveSpeeds(curve, &s.twa_deg, 1, &s.stw_kn);
    s.heading_frame_deg = frame_bearing_deg;
    s.sog_kn = s.stw_kn;
    s.feasible = s.stw_kn > 0;
    s.hours = distance_nm / s.stw_kn;
    SingleHeading(&s);
    return s;
  }
  const double c_par =
      node.current_x_kn * frame_bearing_sin + node.current_y_kn * frame_bearing_cos;
  const double c_perp =
      node.current_x_kn * frame_bearing_cos - node.current_y_kn * frame_bearing_sin;
  const float c_perp_f = float(c_perp);
  float twa_f = 0, speed_f = 0, delta_f = 0;
  HeadingCorrection(Curve<float>(node.curve), &frame_bearing_deg, psi, &c_perp_f, 1, &twa_f,
                    &speed_f, &delta_f);
  double p = 0;
  s.twa_deg = AbsWrap180(frame_bearing_deg + double(delta_f) - psi);
  CurveSpeeds(curve, &s.twa_deg, 1, &p);
  const double x = -c_perp / (p > 0 ? p : 1.0);
  const double along = p * std::sqrt(std::max(0.0, 1.0 - x * x)) + c_par;
  s.feasible = p > 0 && std::fabs(x) < 1.0 && along > 0;
  s.stw_kn = p;
  s.heading_frame_deg = Wrap360(frame_bearing_deg + RadToDeg(std::asin(std::clamp(x, -1.0, 1.0))));
  s.sog_kn = s.feasible ? along : 0.0;
  s.hours = s.feasible ? distance_nm / along : kInf;
  SingleHeading(&s);
  return s;
}

ArcSailing SailArcHull(const NodeCost& node, double distance_nm, double frame_bearing_deg,
                       double frame_bearing_sin, double frame_bearing_cos) {
  // The speed: the same steps as the vector loops, one lane wide.
  ArcSailing s;
  const double psi = node.wind_from_frame_deg;
  double twa = 0, speed = 0, slope = 0, sog = 0, cost = 0;
  float x = 0;
  const double c_par =
      node.current_x_kn * frame_bearing_sin + node.current_y_kn * frame_bearing_cos;
  const double c_perp =
      node.current_x_kn * frame_bearing_cos - node.current_y_kn * frame_bearing_sin;
  if (node.has_current) {
    const float c_perp_f = float(c_perp);
    HullCorrection(node.hull, &frame_bearing_deg, psi, &c_perp_f, 1, &x);
    HullOverGround(node.hull, &frame_bearing_deg, psi, &x, &c_par, &c_perp, &distance_nm, 1, &twa,
                   &speed, &slope, &sog, &cost);
    s.made_good_frame_deg = Wrap360(frame_bearing_deg + kDegPerRad * double(x));
  } else {
    twa = AbsWrap180(frame_bearing_deg - psi);
    TableSpeeds(node.hull, &twa, 1, &speed, &slope);
    sog = speed;
    cost = speed > 0 ? distance_nm / speed : kInf;
    s.made_good_frame_deg = frame_bearing_deg;
  }
  s.feasible = sog > 0;
  s.hours = cost;
  s.sog_kn = sog;
  s.made_good_kn = speed;
  // The headings of the mix that makes good that direction through the water.
  double a = s.made_good_frame_deg - psi;  // signed angle off the wind
  a = Wrap180(a);
  const double side = a < 0 ? -1.0 : 1.0;
  const double beta = std::fabs(a);
  s.twa_deg = s.twa2_deg = beta;
  s.heading_frame_deg = s.heading2_frame_deg = s.made_good_frame_deg;
  s.stw_kn = s.stw2_kn = speed;
  s.share1 = 1;
  const PolarHull::Mix mix = node.polar->hull().MixAt(beta, node.tws_kn);
  if (!mix.single) {
    const double p1 = node.scale * node.polar->SpeedKn(mix.twa1_deg, node.tws_kn);
    const double p2 = node.scale * node.polar->SpeedKn(mix.twa2_deg, node.tws_kn);
    const double t1 = DegToRad(mix.twa1_deg), t2 = DegToRad(mix.twa2_deg), b = DegToRad(beta);
    // The shares that make the mix point along beta: cross(mix, u) = 0.
    const double c1 = p1 * std::sin(t1 - b), c2 = p2 * std::sin(t2 - b);
    const double share2 = c1 != c2 ? std::clamp(c1 / (c1 - c2), 0.0, 1.0) : 0.0;
    s.share1 = 1 - share2;
    s.twa_deg = std::fabs(mix.twa1_deg);
    s.twa2_deg = std::fabs(mix.twa2_deg);
    s.stw_kn = p1;
    s.stw2_kn = p2;
    s.heading_frame_deg = Wrap360(psi + side * mix.twa1_deg);
    s.heading2_frame_deg = Wrap360(psi + side * mix.twa2_deg);
  }
  return s;
}

}  // namespace

ArcSailing SailArc(const NodeCost& node, double distance_nm, double frame_bearing_deg,
                   double frame_bearing_sin, double frame_bearing_cos) {
  if (node.model == ArcModel::kHull) {
    return SailArcHull(node, distance_nm, frame_bearing_deg, frame_bearing_sin, frame_bearing_cos);
  }
  return SailArcPaper(node, distance_nm, frame_bearing_deg, frame_bearing_sin, frame_bearing_cos);
}

int64_t RelaxArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                  const double* frame_bearing_deg, const double* frame_bearing_sin,
                  const double* frame_bearing_cos, int m, double* f_next, int64_t* pred_next) {
  return DispatchArcs(node, f_i, i, distance_nm, frame_bearing_deg, frame_bearing_sin,
                      frame_bearing_cos, m, f_next, pred_next, nullptr);
}

void ArcHoursPair(const NodeCost& node, const double* distance_nm, const double* sin_ab,
                  const double* bearing_a, const double* cos_a, double* hours_a,
                  const double* bearing_b, const double* cos_b, double* hours_b, int m,
                  int64_t no_speed[2]) {
  if (node.model == ArcModel::kHull && !node.has_current) {
    HullNoCurrentPair(node, distance_nm, bearing_a, hours_a, bearing_b, hours_b, m, no_speed);
    return;
  }
  no_speed[0] = DispatchArcs(node, 0.0, 0, distance_nm, bearing_a, sin_ab, cos_a, m, nullptr,
                             nullptr, hours_a);
  no_speed[1] = DispatchArcs(node, 0.0, 0, distance_nm, bearing_b, sin_ab, cos_b, m, nullptr,
                             nullptr, hours_b);
}

int64_t ArcHours(const NodeCost& node, const double* distance_nm, const double* frame_bearing_deg,
                 const double* frame_bearing_sin, const double* frame_bearing_cos, int m,
                 double* hours) {
  return DispatchArcs(node, 0.0, 0, distance_nm, frame_bearing_deg, frame_bearing_sin,
                      frame_bearing_cos, m, nullptr, nullptr, hours);
}

}  // namespace wxroute
