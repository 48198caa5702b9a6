#include "core/gci/least_squares.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace wxroute {
namespace {

constexpr int kMaxColumns = 3;
constexpr double kInf = std::numeric_limits<double>::infinity();
// A column whose part orthogonal to the previous columns is below this fraction of its norm
// makes the fit rank-deficient (it cannot happen for distinct spacings and p >= 0.01).
constexpr double kRankTolerance = 1e-10;
constexpr int kRefineIterations = 200;
// Orders this close to a threshold of E&H §2.4 or §3 count as on it.
constexpr double kOrderTolerance = 1e-9;

// The ladder in scaled form: x_i = h_i/h_1 (so x_1 = 1 and (x_i)^p stays moderate) and
// y_i = phi_i - phi_1 (so the fits work on differences, not on large absolute values).
struct Ladder {
  int n = 0;
  std::array<double, kLeastSquaresMaxGrids> x{};
  std::array<double, kLeastSquaresMaxGrids> log_x{};
  std::array<double, kLeastSquaresMaxGrids> y{};
  std::array<double, kLeastSquaresMaxGrids> w{};  // Sum 1.
};

using Basis = std::array<std::array<double, kMaxColumns>, kLeastSquaresMaxGrids>;

// Coefficients c of y ~ sum_j c_j basis_j in the scaled variables, and S = sum w_i r_i^2.
struct Coefficients {
  bool ok = false;
  std::array<double, kMaxColumns> c{};
  std::array<double, kLeastSquaresMaxGrids> residual{};
  double s = kInf;
};

// Weighted linear least squares with m columns by Householder QR of diag(sqrt w) * basis.
Coefficients SolveLinear(const Ladder& d, int m, const Basis& basis) {
  const int n = d.n;
  std::array<std::array<double, kMaxColumns>, kLeastSquaresMaxGrids> a{};
  std::array<double, kLeastSquaresMaxGrids> b{};
  for (int i = 0; i < n; ++i) {
    const double sw = std::sqrt(d.w[i]);
    for (int j = 0; j < m; ++j) a[i][j] = sw * basis[i][j];
    b[i] = sw * d.y[i];
  }
  std::array<double, kMaxColumns> diagonal{};
  Coefficients result;
  for (int k = 0; k < m; ++k) {
    double column_norm2 = 0.0;
    for (int i = 0; i < n; ++i) column_norm2 += basis[i][k] * basis[i][k] * d.w[i];
    double norm2 = 0.0;
    for (int i = k; i < n; ++i) norm2 += a[i][k] * a[i][k];
    if (!(norm2 > kRankTolerance * kRankTolerance * column_norm2)) return result;
    const double norm = std::sqrt(norm2);
    const double alpha = a[k][k] > 0.0 ? -norm : norm;
    std::array<double, kLeastSquaresMaxGrids> v{};
    double v_norm2 = 0.0;
    for (int i = k; i < n; ++i) {
      v[i] = a[i][k] - (i == k ? alpha : 0.0);
      v_norm2 += v[i] * v[i];
    }
    for (int j = k + 1; j < m; ++j) {
      double dot = 0.0;
      for (int i = k; i < n; ++i) dot += v[i] * a[i][j];
      const double tau = 2.0 * dot / v_norm2;
      for (int i = k; i < n; ++i) a[i][j] -= tau * v[i];
    }
    double dot = 0.0;
    for (int i = k; i < n; ++i) dot += v[i] * b[i];
    const double tau = 2.0 * dot / v_norm2;
    for (int i = k; i < n; ++i) b[i] -= tau * v[i];
    diagonal[k] = alpha;
  }
  for (int k = m - 1; k >= 0; --k) {
    double sum = b[k];
    for (int j = k + 1; j < m; ++j) sum -= a[k][j] * result.c[j];
    result.c[k] = sum / diagonal[k];
  }
  result.s = 0.0;
  for (int i = 0; i < n; ++i) {
    double fit = 0.0;
    for (int j = 0; j < m; ++j) fit += result.c[j] * basis[i][j];
    result.residual[i] = d.y[i] - fit;
    result.s += d.w[i] * result.residual[i] * result.residual[i];
  }
  result.ok = std::isfinite(result.s);
  return result;
}

// The power fit y = c0 + c1 X with X_i = x_i^p at one p, by weighted regression on the centred
// X (for two columns this is what QR does: the constant column is projected out first). Returns
// S(p) and its derivative: because c0 and c1 minimise S for that p, dS/dp is the partial
// derivative at fixed c, -2 c1 sum w_i r_i x_i^p ln x_i.
struct PowerPoint {
  double p = 0.0;
  Coefficients co;
  double ds = 0.0;
};

PowerPoint PowerFromColumn(const Ladder& d, double p,
                           const std::array<double, kLeastSquaresMaxGrids>& column) {
  PowerPoint point;
  point.p = p;
  double mean_x = 0.0;
  double mean_y = 0.0;
  double norm2 = 0.0;
  for (int i = 0; i < d.n; ++i) {
    mean_x += d.w[i] * column[i];
    mean_y += d.w[i] * d.y[i];
    norm2 += d.w[i] * column[i] * column[i];
  }
  double sxx = 0.0;
  double sxy = 0.0;
  for (int i = 0; i < d.n; ++i) {
    const double dx = column[i] - mean_x;
    sxx += d.w[i] * dx * dx;
    sxy += d.w[i] * dx * (d.y[i] - mean_y);
  }
  if (!(sxx > kRankTolerance * kRankTolerance * norm2)) return point;
  Coefficients& co = point.co;
  co.c[1] = sxy / sxx;
  co.c[0] = mean_y - co.c[1] * mean_x;
  co.s = 0.0;
  double sum = 0.0;
  for (int i = 0; i < d.n; ++i) {
    co.residual[i] = (d.y[i] - mean_y) - co.c[1] * (column[i] - mean_x);
    co.s += d.w[i] * co.residual[i] * co.residual[i];
    sum += d.w[i] * co.residual[i] * column[i] * d.log_x[i];
  }
  co.ok = std::isfinite(co.s);
  point.ds = -2.0 * co.c[1] * sum;
  return point;
}

PowerPoint EvaluatePower(const Ladder& d, double p) {
  std::array<double, kLeastSquaresMaxGrids> column{};
  for (int i = 0; i < d.n; ++i) column[i] = std::exp(p * d.log_x[i]);
  return PowerFromColumn(d, p, column);
}

// Finds p on [kLeastSquaresMinOrder, kLeastSquaresMaxOrder] minimising S(p): the scan brackets
// the smallest S; inside the bracket the sign change of dS/dp is bisected, or, if dS/dp does not
// change sign between the bracket's ends, S itself is minimised by golden-section search.
PowerPoint FitPower(const Ladder& d, bool* at_limit) {
  const int steps = static_cast<int>(
      std::lround((kLeastSquaresMaxOrder - kLeastSquaresMinOrder) / kLeastSquaresScanStep));
  auto order_at = [&](int k) {
    return std::min(kLeastSquaresMaxOrder, kLeastSquaresMinOrder + k * kLeastSquaresScanStep);
  };
  // The scan steps x^p by multiplying with x^step (drift of a few hundred ulps over the scan,
  // harmless for bracketing; the bracket's points are evaluated afresh).
  std::array<double, kLeastSquaresMaxGrids> column{};
  std::array<double, kLeastSquaresMaxGrids> factor{};
  for (int i = 0; i < d.n; ++i) {
    column[i] = std::exp(kLeastSquaresMinOrder * d.log_x[i]);
    factor[i] = std::exp(kLeastSquaresScanStep * d.log_x[i]);
  }
  double best_s = kInf;
  int best_k = -1;
  for (int k = 0; k <= steps; ++k) {
    if (k == steps) {
      for (int i = 0; i < d.n; ++i) column[i] = std::exp(order_at(k) * d.log_x[i]);
    }
    const PowerPoint point = PowerFromColumn(d, order_at(k), column);
    if (point.co.ok && point.co.s < best_s) {
      best_s = point.co.s;
      best_k = k;
    }
    for (int i = 0; i < d.n; ++i) column[i] *= factor[i];
  }
  if (best_k < 0) return PowerPoint{};
  const PowerPoint best = EvaluatePower(d, order_at(best_k));
  *at_limit = best_k == 0 || best_k == steps;
  if (*at_limit || !best.co.ok) return best;

  PowerPoint lo = EvaluatePower(d, order_at(best_k - 1));
  PowerPoint hi = EvaluatePower(d, order_at(best_k + 1));
  PowerPoint refined = best;
  if (lo.co.ok && hi.co.ok && lo.ds < 0.0 && hi.ds > 0.0) {
    for (int iteration = 0; iteration < kRefineIterations; ++iteration) {
      const double mid = 0.5 * (lo.p + hi.p);
      if (mid <= lo.p || mid >= hi.p) break;
      PowerPoint point = EvaluatePower(d, mid);
      if (!point.co.ok) break;
      if (point.co.s < refined.co.s) refined = point;
      if (point.ds < 0.0) {
        lo = point;
      } else if (point.ds > 0.0) {
        hi = point;
      } else {
        break;
      }
    }
    for (const PowerPoint* end : {&lo, &hi}) {
      if (end->co.s < refined.co.s) refined = *end;
    }
  } else {
    constexpr double kGolden = 0.6180339887498949;  // (sqrt 5 - 1)/2
    double a = lo.p;
    double b = hi.p;
    PowerPoint c = EvaluatePower(d, b - kGolden * (b - a));
    PowerPoint e = EvaluatePower(d, a + kGolden * (b - a));
    for (int iteration = 0; iteration < kRefineIterations && b - a > 1e-15 * b; ++iteration) {
      if (c.co.s < e.co.s) {
        b = e.p;
        e = c;
        c = EvaluatePower(d, b - kGolden * (b - a));
      } else {
        a = c.p;
        c = e;
        e = EvaluatePower(d, a + kGolden * (b - a));
      }
      for (const PowerPoint* point : {&c, &e}) {
        if (point->co.ok && point->co.s < refined.co.s) refined = *point;
      }
    }
  }
  return refined;
}

double StandardDeviation(const Ladder& d, double s, int columns) {
  return std::sqrt(d.n * s / (d.n - columns));
}

// Converts scaled coefficients (x = h/h_1, y = phi - phi_1) to a fit in the inputs' units.
LeastSquaresFit MakeFit(ErrorFit kind, bool weighted, const Ladder& d, const Coefficients& co,
                        double order, double phi1, double h1, int columns) {
  LeastSquaresFit fit;
  fit.kind = kind;
  fit.weighted = weighted;
  fit.phi0 = phi1 + co.c[0];
  fit.std_dev = StandardDeviation(d, co.s, columns);
  switch (kind) {
    case ErrorFit::kPower:
      fit.order = order;
      fit.alpha1 = co.c[1] * std::exp(-order * std::log(h1));
      break;
    case ErrorFit::kFirstOrder:
      fit.order = 1.0;
      fit.alpha1 = co.c[1] / h1;
      break;
    case ErrorFit::kSecondOrder:
      fit.order = 2.0;
      fit.alpha1 = co.c[1] / (h1 * h1);
      break;
    case ErrorFit::kFirstAndSecond:
      fit.alpha1 = co.c[1] / h1;
      fit.alpha2 = co.c[2] / (h1 * h1);
      break;
    case ErrorFit::kNone:
      break;
  }
  return fit;
}

// A fit together with its scaled coefficients, from which eps and |phi_1 - fit(h_1)| follow
// exactly (x_1 = 1, y_1 = 0).
struct Candidate {
  LeastSquaresFit fit;
  Coefficients co;
  int columns = 0;
  bool ok = false;
};

Candidate FitFixed(ErrorFit kind, bool weighted, const Ladder& d, double phi1, double h1) {
  Basis basis{};
  int columns = 0;
  for (int i = 0; i < d.n; ++i) {
    const double x = d.x[i];
    switch (kind) {
      case ErrorFit::kFirstOrder:
        basis[i] = {1.0, x, 0.0};
        columns = 2;
        break;
      case ErrorFit::kSecondOrder:
        basis[i] = {1.0, x * x, 0.0};
        columns = 2;
        break;
      default:
        basis[i] = {1.0, x, x * x};
        columns = 3;
        break;
    }
  }
  Candidate candidate;
  candidate.co = SolveLinear(d, columns, basis);
  candidate.columns = columns;
  candidate.ok = candidate.co.ok;
  if (candidate.ok) {
    candidate.fit =
        MakeFit(kind, weighted, d, candidate.co, kLeastSquaresUndefined, phi1, h1, columns);
  }
  return candidate;
}

// Formats a value with its unit: "0.421 h", "226.6 h" or "0.421" (three significant digits,
// one decimal from 100 up).
std::string WithUnit(double value, std::string_view unit) {
  std::string text =
      std::fabs(value) >= 100.0 ? absl::StrFormat("%.1f", value) : absl::StrFormat("%.3g", value);
  if (!unit.empty()) absl::StrAppend(&text, " ", std::string(unit));
  return text;
}

std::string_view FitDescription(ErrorFit fit) {
  switch (fit) {
    case ErrorFit::kPower:
      return "power fit phi_0 + alpha h^p";
    case ErrorFit::kFirstOrder:
      return "first-order fit phi_0 + alpha h";
    case ErrorFit::kSecondOrder:
      return "second-order fit phi_0 + alpha h^2";
    case ErrorFit::kFirstAndSecond:
      return "two-term fit phi_0 + alpha_1 h + alpha_2 h^2";
    case ErrorFit::kNone:
      return "no fit";
  }
  return "unknown fit";
}

}  // namespace

std::string_view ErrorFitName(ErrorFit fit) {
  switch (fit) {
    case ErrorFit::kNone:
      return "none";
    case ErrorFit::kPower:
      return "power";
    case ErrorFit::kFirstOrder:
      return "first_order";
    case ErrorFit::kSecondOrder:
      return "second_order";
    case ErrorFit::kFirstAndSecond:
      return "first_and_second";
  }
  return "unknown";
}

double LeastSquaresFit::At(double h) const {
  switch (kind) {
    case ErrorFit::kPower:
      return phi0 + alpha1 * std::pow(h, order);
    case ErrorFit::kFirstOrder:
      return phi0 + alpha1 * h;
    case ErrorFit::kSecondOrder:
      return phi0 + alpha1 * h * h;
    case ErrorFit::kFirstAndSecond:
      return phi0 + alpha1 * h + alpha2 * h * h;
    case ErrorFit::kNone:
      break;
  }
  return kLeastSquaresUndefined;
}

namespace {

// The spacings and values as the estimator allows them; the spacings of the grids with no
// route (a value of +inf) in `no_route`.
Status ValidateLadder(std::span<const double> h, std::span<const double> values,
                      std::vector<std::string>* no_route) {
  if (h.size() != values.size()) {
    return InvalidArgument("%d grid spacings but %d values: give one value per grid spacing",
                           h.size(), values.size());
  }
  if (h.empty()) {
    return InvalidArgument("no grids given: the least-squares estimator needs %d to %d grids",
                           kLeastSquaresMinGrids, kLeastSquaresMaxGrids);
  }
  if (h.size() > static_cast<size_t>(kLeastSquaresMaxGrids)) {
    return InvalidArgument("%d grids given: at most %d are allowed", h.size(),
                           kLeastSquaresMaxGrids);
  }
  const int n = static_cast<int>(h.size());
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(h[i]) || h[i] <= 0.0) {
      return InvalidArgument(
          "grid spacing h[%d] = %g is not allowed: grid spacings must be finite and > 0", i, h[i]);
    }
  }
  for (int i = 1; i < n; ++i) {
    if (!(h[i - 1] < h[i])) {
      return InvalidArgument(
          "grid spacings must be strictly increasing, finest first: h[%d] = %.17g is not "
          "greater than h[%d] = %.17g",
          i, h[i], i - 1, h[i - 1]);
    }
  }
  if (h[n - 1] / h[0] > kLeastSquaresMaxSpacingRatio) {
    return InvalidArgument("grid spacings span a ratio h[%d]/h[0] = %g: at most %g is allowed",
                           n - 1, h[n - 1] / h[0], kLeastSquaresMaxSpacingRatio);
  }
  for (int i = 0; i < n; ++i) {
    if (std::isnan(values[i])) {
      return InvalidArgument(
          "value[%d] (h = %g) is NaN: allowed are finite values > 0, or +inf for a grid on "
          "which no route was found",
          i, h[i]);
    }
    if (values[i] <= 0.0) {
      return InvalidArgument(
          "value[%d] = %g (h = %g) is not allowed: values must be > 0, or +inf for a grid on "
          "which no route was found",
          i, values[i], h[i]);
    }
    if (std::isinf(values[i])) no_route->push_back(absl::StrFormat("%g", h[i]));
  }
  return absl::OkStatus();
}

// The result when every grid agrees to kLeastSquaresAgreement: U = 0, with its warning.
void SetAllAgree(int n, double phi1, std::string_view unit, LeastSquaresUncertainty* result) {
  result->phi0 = phi1;
  result->error_estimate = 0.0;
  result->fit_deviation = 0.0;
  result->std_dev = 0.0;
  result->data_range = 0.0;
  result->uncertainty = 0.0;
  result->relative_uncertainty = 0.0;
  result->fit_reason = "all grids agree: no fit is needed";
  result->warning = absl::StrFormat(
      "all %d grids agree to %g relative: U = 0. The answer may be grid-independent, but no "
      "grid ladder can see a bias that every grid shares",
      n, kLeastSquaresAgreement);
  result->verdict = absl::StrCat("all grids agree; U = ", WithUnit(0.0, unit),
                                 " (a bias shared by every grid would not show)");
}

// Scaled ladders, unweighted and weighted (E&H §2.3: w_i = (1/h_i)/sum(1/h_j)).
std::array<Ladder, 2> ScaledLadders(std::span<const double> h, std::span<const double> values) {
  const int n = static_cast<int>(h.size());
  const double phi1 = values[0];
  const double h1 = h[0];
  std::array<Ladder, 2> ladders;
  double inverse_sum = 0.0;
  for (int i = 0; i < n; ++i) inverse_sum += h1 / h[i];
  for (int weighted = 0; weighted < 2; ++weighted) {
    Ladder& d = ladders[weighted];
    d.n = n;
    for (int i = 0; i < n; ++i) {
      d.x[i] = h[i] / h1;
      d.log_x[i] = std::log(d.x[i]);
      d.y[i] = values[i] - phi1;
      d.w[i] = weighted ? (1.0 / d.x[i]) / inverse_sum : 1.0 / n;
    }
  }
  return ladders;
}

// All eight candidate fits: power, first_order, second_order, first_and_second, each
// unweighted then weighted.
std::vector<Candidate> FitCandidates(const std::array<Ladder, 2>& ladders, double phi1, double h1) {
  std::vector<Candidate> candidates;
  std::array<bool, 2> power_at_limit{};
  for (int weighted = 0; weighted < 2; ++weighted) {
    const PowerPoint power = FitPower(ladders[weighted], &power_at_limit[weighted]);
    Candidate candidate;
    candidate.co = power.co;
    candidate.columns = 2;
    candidate.ok = power.co.ok;
    if (candidate.ok) {
      // The power fit has three parameters (phi_0, alpha, p): U_s has n - 3 degrees of freedom.
      candidate.fit = MakeFit(ErrorFit::kPower, weighted == 1, ladders[weighted], power.co, power.p,
                              phi1, h1, 3);
      candidate.fit.order_at_limit = power_at_limit[weighted];
    }
    candidates.push_back(candidate);
  }
  for (ErrorFit kind : {ErrorFit::kFirstOrder, ErrorFit::kSecondOrder, ErrorFit::kFirstAndSecond}) {
    for (int weighted = 0; weighted < 2; ++weighted) {
      candidates.push_back(FitFixed(kind, weighted == 1, ladders[weighted], phi1, h1));
    }
  }
  return candidates;
}

// The candidate that gives the error estimate (E&H §2.4), and the rule that chose it in
// `rule`: the power fit for 0.5 <= p <= 2; the best first- or second-order fit for p > 2; the
// best of those and the two-term fit for p < 0.5. The rules compare p with a tolerance of
// kOrderTolerance: an order found by the root search as 2 + 1e-14 on exact second-order data
// is order 2.
int ChooseFit(const std::vector<Candidate>& candidates, int power_index, double p, bool at_limit,
              std::string* rule) {
  const bool in_power_range = !at_limit && p >= kLeastSquaresLowOrder - kOrderTolerance &&
                              p <= kLeastSquaresHighOrder + kOrderTolerance;
  std::vector<int> pool;
  if (in_power_range) {
    pool = {power_index};
    *rule = absl::StrFormat(
        "observed order %.2f is in [%g, %g], so the power fit gives the error (E&H 2014 §2.4)", p,
        kLeastSquaresLowOrder, kLeastSquaresHighOrder);
  } else if (p > kLeastSquaresHighOrder) {
    pool = {2, 3, 4, 5};
    *rule = absl::StrFormat(
        "observed order %.2f%s is above %g, so the error comes from the first- or second-order "
        "fit with the smallest standard deviation (E&H 2014 §2.4)",
        p, at_limit ? " (the upper end of the search)" : "", kLeastSquaresHighOrder);
  } else {
    pool = {2, 3, 4, 5, 6, 7};
    *rule = absl::StrFormat(
        "observed order %.2f%s is below %g, so the error comes from the first-order, "
        "second-order or two-term fit with the smallest standard deviation (E&H 2014 §2.4)",
        p, at_limit ? " (the lower end of the search)" : "", kLeastSquaresLowOrder);
  }
  int chosen = pool.front();
  for (int index : pool) {
    if (candidates[index].fit.std_dev < candidates[chosen].fit.std_dev) chosen = index;
  }
  return chosen;
}

// The error, the safety factor and the uncertainty from the selected fit (E&H §3, Eqs.
// 19-21); true when the observed order is good (in [0.5, kLeastSquaresSafeOrderLimit)).
bool SetUncertainty(const Candidate& selected, double spread, int n, double p, bool at_limit,
                    double phi1, LeastSquaresUncertainty* result) {
  // At the finest grid x = 1 and y = 0: fit(h_1) - phi_0 = c1 (+ c2), phi_1 - fit(h_1) = -(c0 +
  // c1 + c2).
  const double error = selected.co.c[1] + (selected.columns == 3 ? selected.co.c[2] : 0.0);
  result->error_estimate = std::fabs(error);
  result->fit_deviation = std::fabs(selected.co.c[0] + error);
  result->std_dev = selected.fit.std_dev;
  result->data_range = spread / (n - 1);  // E&H Eq. 19.

  // Safety factor and uncertainty (E&H §3, Eqs. 20-21).
  const bool order_good = !at_limit && p >= kLeastSquaresLowOrder - kOrderTolerance &&
                          p < kLeastSquaresSafeOrderLimit - kOrderTolerance;
  const bool fit_good = result->std_dev < result->data_range;
  result->safety_factor =
      order_good && fit_good ? kLeastSquaresGoodSafetyFactor : kLeastSquaresPoorSafetyFactor;
  if (fit_good) {
    result->uncertainty =
        result->safety_factor * result->error_estimate + result->std_dev + result->fit_deviation;
  } else {
    result->scatter_dominated = true;
    result->uncertainty = kLeastSquaresPoorSafetyFactor * (result->std_dev / result->data_range) *
                          (result->error_estimate + result->std_dev + result->fit_deviation);
  }
  result->relative_uncertainty = result->uncertainty / phi1;
  return order_good;
}

// The verdict in words.
std::string Verdict(const LeastSquaresUncertainty& result, double p, bool at_limit, bool order_good,
                    double phi1, std::string_view unit) {
  std::string behaviour;
  const std::string_view weighting = result.weighted ? "weighted" : "unweighted";
  if (result.fit == ErrorFit::kPower) {
    behaviour = absl::StrFormat("converging with observed order %.2f (%s, %s)", p,
                                FitDescription(result.fit), weighting);
  } else if (at_limit && p < kLeastSquaresLowOrder) {
    behaviour = absl::StrFormat(
        "not converging as a power of h (the best power fit has order at the lower limit %g): "
        "error from the %s (%s)",
        kLeastSquaresMinOrder, FitDescription(result.fit), weighting);
  } else {
    behaviour = absl::StrFormat("observed order %.2f%s is outside [%g, %g]: error from the %s (%s)",
                                p, at_limit ? " (at the search limit)" : "", kLeastSquaresLowOrder,
                                kLeastSquaresHighOrder, FitDescription(result.fit), weighting);
  }
  std::string why_fs;
  if (result.scatter_dominated) {
    why_fs = absl::StrFormat(
        "the fit's scatter U_s = %s is not below the data range %s, so U = 3 (U_s/range) "
        "(eps + U_s + |phi_1 - fit|)",
        WithUnit(result.std_dev, unit), WithUnit(result.data_range, unit));
  } else if (!order_good) {
    why_fs = absl::StrFormat("safety factor 3 because the observed order is outside [%g, %g)",
                             kLeastSquaresLowOrder, kLeastSquaresSafeOrderLimit);
  } else {
    why_fs = "safety factor 1.25";
  }
  return absl::StrFormat("%s; U = %s (%.2g %% of %s), %s", behaviour,
                         WithUnit(result.uncertainty, unit), 100.0 * result.relative_uncertainty,
                         WithUnit(phi1, unit), why_fs);
}

}  // namespace

StatusOr<LeastSquaresUncertainty> EstimateLeastSquaresUncertainty(std::span<const double> h,
                                                                  std::span<const double> values,
                                                                  std::string_view unit) {
  std::vector<std::string> no_route;
  if (Status s = ValidateLadder(h, values, &no_route); !s.ok()) return s;
  const int n = static_cast<int>(h.size());
  LeastSquaresUncertainty result;
  result.h.assign(h.begin(), h.end());
  result.value.assign(values.begin(), values.end());
  if (!no_route.empty()) {
    result.reason =
        absl::StrCat("no route was found on the grid", no_route.size() > 1 ? "s" : "",
                     " with h = ", absl::StrJoin(no_route, ", "), ": there is no error estimate");
    result.verdict = result.reason;
    return result;
  }
  if (n < kLeastSquaresMinGrids) {
    result.reason = absl::StrFormat(
        "%d grid%s: the least-squares estimator needs at least %d (three grids: use the "
        "three-grid GCI)",
        n, n > 1 ? "s" : "", kLeastSquaresMinGrids);
    result.verdict = result.reason;
    return result;
  }

  const double phi1 = values[0];
  const double h1 = h[0];
  const auto [min_it, max_it] = std::minmax_element(values.begin(), values.end());
  const double spread = *max_it - *min_it;
  result.bound_available = true;
  if (spread <= kLeastSquaresAgreement * phi1) {
    SetAllAgree(n, phi1, unit, &result);
    return result;
  }

  const std::vector<Candidate> candidates = FitCandidates(ScaledLadders(h, values), phi1, h1);
  for (const Candidate& candidate : candidates) {
    if (!candidate.ok) {
      // Cannot happen for distinct spacings within kLeastSquaresMaxSpacingRatio; said plainly
      // rather than hidden if it ever does.
      result.bound_available = false;
      result.reason = absl::StrCat("the ", std::string(ErrorFitName(candidate.fit.kind)),
                                   " fit is singular for these grid spacings: no error estimate");
      result.verdict = result.reason;
      return result;
    }
    result.fits.push_back(candidate.fit);
  }

  // The observed order: the power fit (weighted or not) with the smaller U_s (E&H §2.4).
  const int power_index = candidates[1].fit.std_dev < candidates[0].fit.std_dev ? 1 : 0;
  const LeastSquaresFit& power = candidates[power_index].fit;
  const double p = power.order;
  const bool at_limit = power.order_at_limit;
  result.observed_order = p;
  result.observed_order_weighted = power.weighted;
  result.observed_order_at_limit = at_limit;

  std::string rule;
  const Candidate& selected = candidates[ChooseFit(candidates, power_index, p, at_limit, &rule)];
  result.fit = selected.fit.kind;
  result.weighted = selected.fit.weighted;
  result.order = selected.fit.order;
  result.phi0 = selected.fit.phi0;
  result.fit_reason =
      absl::StrCat(rule, "; chosen: the ", result.weighted ? "weighted" : "unweighted", " ",
                   std::string(ErrorFitName(result.fit)), " fit");
  const bool order_good = SetUncertainty(selected, spread, n, p, at_limit, phi1, &result);
  result.verdict = Verdict(result, p, at_limit, order_good, phi1, unit);
  return result;
}

}  // namespace wxroute
