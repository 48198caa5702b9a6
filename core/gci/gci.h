// The Grid Convergence Index (GCI) of one routing request solved on three grids
// (docs/paper-method.md §4, Celik et al. 2008): the observed order of convergence p, the
// Richardson-extrapolated voyage time, and a numerical error bar +- GCI_fine * V1 on the
// finest-grid voyage time V1.
//
//   r21 = h2/h1, r32 = h3/h2, e21 = V2 - V1, e32 = V3 - V2, s = sign(e32/e21)
//   p   = | ln|e32/e21| + q(p) | / ln r21,   q(p) = ln((r21^p - s) / (r32^p - s))
//   V_ext = (r21^p V1 - V2) / (r21^p - 1),   e_a = |(V1 - V2)/V1|,  e_ext = |(V_ext - V1)/V_ext|
//   GCI_fine = 1.25 e_a / (r21^p - 1),       GCI32 = 1.25 |(V2 - V3)/V2| / (r32^p - 1)
//
// How p is found: the root of g(p) = p ln r21 - |ln|e32/e21| + q(p)| is bracketed by scanning
// g on [kGciMinOrder, kGciMaxOrder] (steps of kGciScanStep) and refined with Brent's method
// (inverse quadratic / secant steps safeguarded by bisection), at most kGciMaxIterations steps.
// Plain fixed-point iteration p <- |...|/ln r21 is not used: it converges slowly, or not at all,
// when r32 > r21. If g has several roots the smallest is taken: it has the largest GCI, so it
// is the conservative choice. If g has no sign change on the range (the order is below
// kGciMinOrder or above kGciMaxOrder) the scan point with the smallest |g| is used as the best
// estimate, `order_solved` is false and `order_plausible` is false. That happens with real
// data too: when r32 is much larger than r21 and the differences grow with refinement, g can
// fall from p = 0 onwards and have no root at all.
//
// Everything here is a pure function of its arguments and safe to call from any thread.
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <string_view>

#include "core/common/status.h"

namespace wxroute {

// Celik (2008) safety factor for three or more grids.
inline constexpr double kGciSafetyFactor = 1.25;
// The range searched for the observed order p, the scan step used to bracket the root, and
// the cap on root-finder iterations.
inline constexpr double kGciMinOrder = 1e-6;
inline constexpr double kGciMaxOrder = 20.0;
inline constexpr double kGciScanStep = 0.05;
inline constexpr int kGciMaxIterations = 200;
// Observed orders outside [kGciMinPlausibleOrder, kGciMaxPlausibleOrder] make the GCI an
// untrustworthy bound (docs/paper-method.md §4).
inline constexpr double kGciMinPlausibleOrder = 0.5;
inline constexpr double kGciMaxPlausibleOrder = 4.0;
// The value of a field that is undefined for the case at hand.
inline constexpr double kGciUndefined = std::numeric_limits<double>::quiet_NaN();
// A difference |e21| or |e32| at or below this fraction of |V1| counts as zero (degenerate).
inline constexpr double kGciZeroDifference = 1e-12;

// Which convergence behaviour the three solutions show.
enum class ConvergenceCase {
  kMonotone,     // s = +1 and ln|e32/e21| + q(p) > 0 at the solution.
  kOscillatory,  // s = -1: the solution goes up and down with refinement.
  kDiverging,    // s = +1 but ln|e32/e21| + q(p) < 0: the |.| in the p equation hid p < 0.
  kDegenerate,   // e21 or e32 is zero (to kGciZeroDifference * |V1|): no order is observable.
  kNoRoute,      // At least one grid found no route (its voyage time is +inf).
};

// Short machine name: "monotone", "oscillatory", "diverging", "degenerate", "no_route".
std::string_view ConvergenceCaseName(ConvergenceCase convergence);

// One sentence for people saying what the case means for the error bar.
std::string_view ConvergenceCaseDescription(ConvergenceCase convergence);

// The result of AnalyzeGci. Voyage-time-like fields (value, e21, e32, extrapolated) are in the
// units of the input values; e_a, e_ext, gci_fine and gci_coarse are dimensionless fractions.
// Fields that are undefined for the case are NaN.
struct GciAnalysis {
  ConvergenceCase convergence = ConvergenceCase::kNoRoute;
  double h[3] = {};              // Grid spacings, finest first, as given.
  double value[3] = {};          // Voyage times, finest first, as given.
  double r21 = kGciUndefined;    // h2/h1.
  double r32 = kGciUndefined;    // h3/h2.
  double e21 = kGciUndefined;    // V2 - V1.
  double e32 = kGciUndefined;    // V3 - V2.
  double order = kGciUndefined;  // Observed order p; NaN when degenerate or no_route.
  // Richardson-extrapolated value (r21^p V1 - V2)/(r21^p - 1); NaN when degenerate/no_route.
  double extrapolated = kGciUndefined;
  double e_a = kGciUndefined;    // |(V1 - V2)/V1|.
  double e_ext = kGciUndefined;  // |(V_ext - V1)/V_ext|; NaN when degenerate or no_route.
  // 1.25 e_a/(r21^p - 1): the error bar on V1 is +- gci_fine * |V1|.
  // Degenerate case (no order observable): the conservative spread bound
  // 1.25 * max(|e21|, |e32|) / |V1|, i.e. the safety factor times the largest difference
  // between neighbouring grids. It is 0 only when all three values agree.
  double gci_fine = kGciUndefined;
  // GCI32 = 1.25 e32a/(r32^p - 1) with e32a = |(V2 - V3)/V2|; NaN when degenerate/no_route.
  double gci_coarse = kGciUndefined;
  // GCI32 / (r21^p GCI21), about 1 in the asymptotic range (docs/paper-method.md §4). Note: the
  // NASA verify.f90-derived tools (Topper's `convergence`, TAJD's discretization_error.jl, the
  // reference report) print the reciprocal r21^p GCI21 / GCI32. NaN when degenerate/no_route.
  double asymptotic_ratio = kGciUndefined;
  // kGciMinPlausibleOrder <= p <= kGciMaxPlausibleOrder and the order was solved.
  bool order_plausible = false;
  // True when a root of the p equation was bracketed and the root finder converged within
  // kGciMaxIterations; false when `order` is only the best estimate on the search range.
  bool order_solved = false;
  int iterations = 0;  // Root-finder iterations used (the bracketing scan is not counted).

  // Half-width of the error bar in the units of the values: gci_fine * |V1|.
  double HalfWidth() const { return gci_fine * std::fabs(value[0]); }
};

// Grid convergence analysis of one quantity (a voyage time) computed on three grids.
// h: grid spacings (any length unit), finest first: finite, > 0 and strictly increasing.
// values: the voyage times on those grids (any time unit), finite and > 0, or +inf for a grid
// on which no route was found; a +inf anywhere gives convergence == kNoRoute with every field
// except h and value NaN (this is not an error).
// Returns InvalidArgument for bad h, NaN values or values <= 0 (including -inf).
// Thread-safe (pure function).
StatusOr<GciAnalysis> AnalyzeGci(const std::array<double, 3>& h,
                                 const std::array<double, 3>& values);

}  // namespace wxroute
