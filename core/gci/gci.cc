#include "core/gci/gci.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wxroute {
namespace {

// ln(e^x - 1) for x > 0, without overflow for large x.
double LogExpm1(double x) {
  return x > 30.0 ? x + std::log1p(-std::exp(-x)) : std::log(std::expm1(x));
}

// ln(e^x + 1), without overflow for large x.
double LogExpPlus1(double x) {
  return x > 30.0 ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
}

// The order equation p = |ln|e32/e21| + q(p)| / ln r21 written as a root problem g(p) = 0.
struct OrderEquation {
  double log_r21;
  double log_r32;
  double log_error_ratio;  // ln|e32/e21|
  bool oscillatory;        // s = -1

  // q(p) = ln((r21^p - s)/(r32^p - s)), evaluated in a form that neither overflows for large
  // p ln r nor loses digits for small p ln r. Exactly 0 when r21 == r32.
  double Q(double p) const {
    if (oscillatory) return LogExpPlus1(p * log_r21) - LogExpPlus1(p * log_r32);
    return LogExpm1(p * log_r21) - LogExpm1(p * log_r32);
  }
  // ln|e32/e21| + q(p): its sign at the solution separates monotone from diverging.
  double Inner(double p) const { return log_error_ratio + Q(p); }
  double G(double p) const { return p * log_r21 - std::fabs(Inner(p)); }
};

struct OrderSolution {
  double order = kGciUndefined;
  int iterations = 0;
  bool solved = false;
};

// Brent's method (Brent 1973, "zeroin") on a bracket [a, b] with g(a), g(b) of opposite signs
// (or one of them zero).
OrderSolution Brent(const OrderEquation& eq, double a, double b, double fa, double fb) {
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  constexpr double kAbsTol = 1e-15;
  if (fa == 0.0) return {a, 0, true};
  if (fb == 0.0) return {b, 0, true};
  double c = a;
  double fc = fa;
  double d = b - a;
  double e = d;
  for (int iteration = 1; iteration <= kGciMaxIterations; ++iteration) {
    if (std::fabs(fc) < std::fabs(fb)) {  // Keep b the best estimate, [b, c] the bracket.
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double tol = 2.0 * kEps * std::fabs(b) + 0.5 * kAbsTol;
    const double half = 0.5 * (c - b);
    if (std::fabs(half) <= tol || fb == 0.0) return {b, iteration - 1, true};
    if (std::fabs(e) >= tol && std::fabs(fa) > std::fabs(fb)) {
      // Try interpolation: secant when only two points are distinct, else inverse quadratic.
      const double s = fb / fa;
      double p;
      double q;
      if (a == c) {
        p = 2.0 * half * s;
        q = 1.0 - s;
      } else {
        const double qa = fa / fc;
        const double r = fb / fc;
        p = s * (2.0 * half * qa * (qa - r) - (b - a) * (r - 1.0));
        q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0.0) {
        q = -q;
      } else {
        p = -p;
      }
      if (2.0 * p < std::min(3.0 * half * q - std::fabs(tol * q), std::fabs(e * q))) {
        e = d;  // Accept the interpolation step.
        d = p / q;
      } else {
        d = half;  // Fall back to bisection.
        e = d;
      }
    } else {
      d = half;
      e = d;
    }
    a = b;
    fa = fb;
    b += std::fabs(d) > tol ? d : std::copysign(tol, half);
    fb = eq.G(b);
    if ((fb > 0.0) == (fc > 0.0)) {  // The root is now between a and b.
      c = a;
      fc = fa;
      d = b - a;
      e = d;
    }
  }
  return {b, kGciMaxIterations, false};
}

// Brackets the smallest root of g on [kGciMinOrder, kGciMaxOrder] by scanning, then refines it.
// Without a sign change, returns the scan point with the smallest |g| and solved = false.
OrderSolution SolveOrder(const OrderEquation& eq) {
  double previous_p = kGciMinOrder;
  double previous_g = eq.G(previous_p);
  double best_p = previous_p;
  double best_abs_g = std::fabs(previous_g);
  const int steps = static_cast<int>(std::ceil(kGciMaxOrder / kGciScanStep));
  for (int k = 1; k <= steps; ++k) {
    const double p = std::min(kGciMaxOrder, k * kGciScanStep);
    const double g = eq.G(p);
    if (previous_g == 0.0 || (previous_g < 0.0) != (g < 0.0)) {
      return Brent(eq, previous_p, p, previous_g, g);
    }
    if (std::fabs(g) < best_abs_g) {
      best_abs_g = std::fabs(g);
      best_p = p;
    }
    previous_p = p;
    previous_g = g;
  }
  if (previous_g == 0.0) return {previous_p, 0, true};
  return {best_p, 0, false};
}

GciAnalysis Undefined(ConvergenceCase convergence, const std::array<double, 3>& h,
                      const std::array<double, 3>& values) {
  GciAnalysis result;
  result.convergence = convergence;
  for (int i = 0; i < 3; ++i) {
    result.h[i] = h[i];
    result.value[i] = values[i];
  }
  return result;
}

}  // namespace

std::string_view ConvergenceCaseName(ConvergenceCase convergence) {
  switch (convergence) {
    case ConvergenceCase::kMonotone:
      return "monotone";
    case ConvergenceCase::kOscillatory:
      return "oscillatory";
    case ConvergenceCase::kDiverging:
      return "diverging";
    case ConvergenceCase::kDegenerate:
      return "degenerate";
    case ConvergenceCase::kNoRoute:
      return "no_route";
  }
  return "unknown";
}

std::string_view ConvergenceCaseDescription(ConvergenceCase convergence) {
  switch (convergence) {
    case ConvergenceCase::kMonotone:
      return "converging monotonically: the error bar is a trustworthy estimate if the observed "
             "order is plausible (0.5 to 4)";
    case ConvergenceCase::kOscillatory:
      return "oscillating between grids: the observed order and the error bar are rough "
             "estimates only";
    case ConvergenceCase::kDiverging:
      return "diverging: the differences between grids grow as the grid is refined, so the "
             "error bar is not a bound";
    case ConvergenceCase::kDegenerate:
      return "two neighbouring grids give the same result, so no order can be observed: the "
             "error bar is 1.25 times the largest difference between grids";
    case ConvergenceCase::kNoRoute:
      return "no route was found on at least one grid: there is no error estimate";
  }
  return "unknown convergence case";
}

StatusOr<GciAnalysis> AnalyzeGci(const std::array<double, 3>& h,
                                 const std::array<double, 3>& values) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(h[i]) || h[i] <= 0.0) {
      return InvalidArgument(
          "grid spacing h[%d] = %g is not allowed: grid spacings must be finite "
          "and > 0",
          i, h[i]);
    }
  }
  if (!(h[0] < h[1] && h[1] < h[2])) {
    return InvalidArgument(
        "grid spacings must be strictly increasing, finest first; got h = %g, "
        "%g, %g",
        h[0], h[1], h[2]);
  }
  const double r21 = h[1] / h[0];
  const double r32 = h[2] / h[1];
  if (!(r21 > 1.0 && r32 > 1.0 && std::isfinite(r21) && std::isfinite(r32))) {
    return InvalidArgument(
        "grid spacings %.17g, %.17g, %.17g are not allowed: each ratio "
        "h[i+1]/h[i] must be finite and exceed 1 in double precision",
        h[0], h[1], h[2]);
  }
  bool no_route = false;
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(values[i])) {
      return InvalidArgument(
          "voyage time values[%d] is NaN: allowed are finite times > 0, or "
          "+inf for a grid on which no route was found",
          i);
    }
    if (values[i] <= 0.0) {
      return InvalidArgument(
          "voyage time values[%d] = %g is not allowed: voyage times must be "
          "> 0, or +inf for a grid on which no route was found",
          i, values[i]);
    }
    if (std::isinf(values[i])) no_route = true;
  }
  if (no_route) return Undefined(ConvergenceCase::kNoRoute, h, values);

  GciAnalysis result = Undefined(ConvergenceCase::kMonotone, h, values);
  const double v1 = values[0];
  const double v2 = values[1];
  const double v3 = values[2];
  result.r21 = r21;
  result.r32 = r32;
  result.e21 = v2 - v1;
  result.e32 = v3 - v2;
  result.e_a = std::fabs(result.e21 / v1);

  const double zero = kGciZeroDifference * v1;
  if (std::fabs(result.e21) <= zero || std::fabs(result.e32) <= zero) {
    result.convergence = ConvergenceCase::kDegenerate;
    result.gci_fine =
        kGciSafetyFactor * std::max(std::fabs(result.e21), std::fabs(result.e32)) / v1;
    return result;
  }

  const OrderEquation eq{
      .log_r21 = std::log(r21),
      .log_r32 = std::log(r32),
      .log_error_ratio = std::log(std::fabs(result.e32)) - std::log(std::fabs(result.e21)),
      .oscillatory = (result.e21 > 0.0) != (result.e32 > 0.0),
  };
  const OrderSolution solution = SolveOrder(eq);
  const double p = solution.order;
  result.order = p;
  result.order_solved = solution.solved;
  result.iterations = solution.iterations;
  result.order_plausible =
      solution.solved && p >= kGciMinPlausibleOrder && p <= kGciMaxPlausibleOrder;
  if (eq.oscillatory) {
    result.convergence = ConvergenceCase::kOscillatory;
  } else if (eq.Inner(p) < 0.0) {
    result.convergence = ConvergenceCase::kDiverging;
  } else {
    result.convergence = ConvergenceCase::kMonotone;
  }

  const double r21p_minus_1 = std::expm1(p * eq.log_r21);  // r21^p - 1
  const double r32p_minus_1 = std::expm1(p * eq.log_r32);  // r32^p - 1
  // V1 + (V1 - V2)/(r21^p - 1) is (r21^p V1 - V2)/(r21^p - 1) without the cancellation.
  result.extrapolated = v1 - result.e21 / r21p_minus_1;
  result.e_ext = std::fabs((result.extrapolated - v1) / result.extrapolated);
  result.gci_fine = kGciSafetyFactor * result.e_a / r21p_minus_1;
  const double e32a = std::fabs(result.e32 / v2);
  result.gci_coarse = kGciSafetyFactor * e32a / r32p_minus_1;
  // GCI32 / (r21^p GCI21) = (e32a / e_a) (1 - r21^-p) / (r32^p - 1), free of overflow.
  result.asymptotic_ratio = (e32a / result.e_a) * -std::expm1(-p * eq.log_r21) / r32p_minus_1;
  return result;
}

}  // namespace wxroute
