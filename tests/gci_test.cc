// Tests for the Grid Convergence Index (core/gci). Reference numbers from outside this code are
// either literals with their source named, or read from tests/data/gci/ (see its README.md).
#include "core/gci/gci.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace wxroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Independent check of the order equation of docs/paper-method.md §4, written from the formula:
// returns p - |ln|e32/e21| + q(p)| / ln r21 with q(p) = ln((r21^p - s)/(r32^p - s)).
double OrderEquationResidual(const GciAnalysis& a) {
  const double p = a.order;
  const bool oscillatory = (a.e32 / a.e21) < 0.0;
  // r^p - 1 via expm1 so that the check itself does not lose digits for small p.
  const double n21 = oscillatory ? std::pow(a.r21, p) + 1.0 : std::expm1(p * std::log(a.r21));
  const double n32 = oscillatory ? std::pow(a.r32, p) + 1.0 : std::expm1(p * std::log(a.r32));
  const double q = std::log(n21 / n32);
  return p - std::fabs(std::log(std::fabs(a.e32 / a.e21)) + q) / std::log(a.r21);
}

// The plain fixed-point iteration p <- |ln|e32/e21| + q(p)| / ln r21, started at the
// constant-ratio value |ln|e32/e21|| / ln r21. Returns the number of steps to a step below
// 1e-10, or -1 if it has not converged within max_steps (or left the real numbers).
int PlainFixedPointSteps(const std::array<double, 3>& h, const std::array<double, 3>& v,
                         int max_steps) {
  const double r21 = h[1] / h[0];
  const double r32 = h[2] / h[1];
  const double ratio = (v[2] - v[1]) / (v[1] - v[0]);
  const double s = ratio > 0.0 ? 1.0 : -1.0;
  double p = std::fabs(std::log(std::fabs(ratio))) / std::log(r21);
  for (int step = 1; step <= max_steps; ++step) {
    const double q = std::log((std::pow(r21, p) - s) / (std::pow(r32, p) - s));
    const double next = std::fabs(std::log(std::fabs(ratio)) + q) / std::log(r21);
    if (!std::isfinite(next)) return -1;
    if (std::fabs(next - p) < 1e-10) return step;
    p = next;
  }
  return -1;
}

// ---------------------------------------------------------------------------------------------
// Names and descriptions.

TEST(ConvergenceCaseTest, NamesAreStable) {
  EXPECT_EQ(ConvergenceCaseName(ConvergenceCase::kMonotone), "monotone");
  EXPECT_EQ(ConvergenceCaseName(ConvergenceCase::kOscillatory), "oscillatory");
  EXPECT_EQ(ConvergenceCaseName(ConvergenceCase::kDiverging), "diverging");
  EXPECT_EQ(ConvergenceCaseName(ConvergenceCase::kDegenerate), "degenerate");
  EXPECT_EQ(ConvergenceCaseName(ConvergenceCase::kNoRoute), "no_route");
}

TEST(ConvergenceCaseTest, DescriptionsAreDistinctSentences) {
  std::set<std::string_view> seen;
  for (ConvergenceCase c :
       {ConvergenceCase::kMonotone, ConvergenceCase::kOscillatory, ConvergenceCase::kDiverging,
        ConvergenceCase::kDegenerate, ConvergenceCase::kNoRoute}) {
    const std::string_view description = ConvergenceCaseDescription(c);
    EXPECT_GT(description.size(), 20u) << ConvergenceCaseName(c);
    EXPECT_TRUE(seen.insert(description).second) << ConvergenceCaseName(c);
  }
  EXPECT_NE(ConvergenceCaseDescription(ConvergenceCase::kMonotone).find("trustworthy"),
            std::string_view::npos);
}

// ---------------------------------------------------------------------------------------------
// NASA NPARC verification example (docs/paper-method.md §4): h = 1, 2, 4, V = 0.97050, 0.96854,
// 0.96178. Tolerances are half a unit in the last printed digit.

TEST(GciTest, NasaNparcExample) {
  const StatusOr<GciAnalysis> result = AnalyzeGci({1.0, 2.0, 4.0}, {0.97050, 0.96854, 0.96178});
  ASSERT_TRUE(result.ok()) << result.status();
  const GciAnalysis& a = *result;
  EXPECT_EQ(a.convergence, ConvergenceCase::kMonotone);
  EXPECT_TRUE(a.order_solved);
  EXPECT_TRUE(a.order_plausible);
  EXPECT_DOUBLE_EQ(a.r21, 2.0);
  EXPECT_DOUBLE_EQ(a.r32, 2.0);
  EXPECT_NEAR(a.order, 1.786170, 5e-7);
  EXPECT_NEAR(a.extrapolated, 0.971300, 5e-7);
  EXPECT_NEAR(a.e_a, 0.002020, 5e-7);
  EXPECT_NEAR(a.e_ext, 0.000824, 5e-7);
  EXPECT_NEAR(a.gci_fine, 0.001031, 5e-7);
  EXPECT_NEAR(a.gci_fine, 0.0010308, 5e-8);  // "GCI_fine21 = 0.0010308"
  // The reference tools print r21^p GCI21 / GCI32, the reciprocal of our asymptotic_ratio.
  EXPECT_NEAR(1.0 / a.asymptotic_ratio, 0.997980, 5e-7);
  EXPECT_DOUBLE_EQ(a.HalfWidth(), a.gci_fine * 0.97050);
  EXPECT_LE(std::fabs(OrderEquationResidual(a)), 1e-10);
}

// With r21 == r32, q(p) = 0 and the order is explicit: p = |ln|e32/e21|| / ln r. The root
// finder must give the same answer.
TEST(GciTest, ConstantRatioMatchesExplicitOrder) {
  const std::array<std::array<double, 3>, 4> value_sets = {{{0.97050, 0.96854, 0.96178},
                                                            {266.4, 268.1, 274.9},
                                                            {100.0, 100.5, 100.6},
                                                            {50.0, 49.0, 45.0}}};
  for (const double r : {1.25, 1.5, 2.0}) {  // h = 1, r, r^2 exactly, so r21 == r32 exactly.
    for (const auto& v : value_sets) {
      SCOPED_TRACE(::testing::Message() << "r = " << r << ", V1 = " << v[0]);
      const StatusOr<GciAnalysis> result = AnalyzeGci({1.0, r, r * r}, v);
      ASSERT_TRUE(result.ok()) << result.status();
      ASSERT_EQ(result->r21, result->r32);
      ASSERT_TRUE(result->order_solved);
      const double explicit_order =
          std::fabs(std::log(std::fabs(result->e32 / result->e21))) / std::log(result->r21);
      EXPECT_NEAR(result->order, explicit_order, 1e-12 * explicit_order);
      EXPECT_LT(result->iterations, 10);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The 8-grid report TAJD/pyroute analysis/verify_report.txt (tests/data/gci/, read here).

struct VerifyReport {
  std::vector<double> h;
  std::vector<double> value;
  // table[section][column][number of the finest grid of the triple], section is "fine",
  // "coarse" or "ratio", column is the header text ("p", "f_exact", "Asymptotic ratio", ...).
  std::map<std::string, std::map<std::string, std::map<int, double>>> table;
};

std::string Trim(const std::string& text) {
  const size_t first = text.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const size_t last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

VerifyReport ReadVerifyReport(const std::string& path) {
  VerifyReport report;
  std::ifstream in(path);
  std::string line;
  std::string section;
  std::vector<std::string> columns;
  bool in_grid_list = false;
  while (std::getline(in, line)) {
    if (line.find("Grid Size") != std::string::npos) {
      in_grid_list = true;
      continue;
    }
    if (line.find("Discretisation errors for fine grids") != std::string::npos) {
      section = "fine";
    } else if (line.find("Discretisation errors for coarse grids") != std::string::npos) {
      section = "coarse";
    } else if (line.find("ratio test") != std::string::npos) {
      section = "ratio";
    }
    if (!section.empty()) in_grid_list = false;
    if (in_grid_list) {
      std::istringstream fields(line);
      double h = 0;
      double value = 0;
      if (fields >> h >> value) {
        report.h.push_back(h);
        report.value.push_back(value);
      }
      continue;
    }
    if (line.find('|') == std::string::npos) continue;
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, '|');) cells.push_back(Trim(cell));
    if (cells.empty()) continue;
    if (cells[0] == "Grids") {
      columns.assign(cells.begin() + 1, cells.end());
      continue;
    }
    std::istringstream grids(cells[0]);
    int first_grid = 0;
    if (!(grids >> first_grid)) continue;
    for (size_t c = 1; c < cells.size() && c - 1 < columns.size(); ++c) {
      if (!cells[c].empty())
        report.table[section][columns[c - 1]][first_grid] = std::stod(cells[c]);
    }
  }
  return report;
}

TEST(GciTest, EightGridReportNonConstantRatios) {
  const VerifyReport report =
      ReadVerifyReport(std::string(WXROUTE_TEST_DATA_DIR) + "/gci/verify_report_8grids.txt");
  ASSERT_EQ(report.h.size(), 8u);
  ASSERT_EQ(report.value.size(), 8u);
  for (const char* column :
       {"p", "f_exact", "e_approx", "e_extrap", "gci_fine", "gci_coarse", "r21", "r32"}) {
    ASSERT_EQ(report.table.at("fine").at(column).size(), 6u) << column;
  }
  ASSERT_EQ(report.table.at("coarse").at("gci_fine").size(), 6u);
  ASSERT_EQ(report.table.at("ratio").at("Asymptotic ratio").size(), 6u);
  const auto& fine = report.table.at("fine");
  const auto& coarse = report.table.at("coarse");
  const auto& ratio = report.table.at("ratio");

  // The report's tool stopped its relaxed fixed-point iteration for p at a step below 1e-4,
  // so its p is within about 1e-4 of the exact root (up to 9.3e-5 here) and the quantities
  // derived from p differ from ours accordingly; and it prints 6 decimals (abs 5e-7).
  constexpr double kPrinted = 5e-7;
  constexpr double kOrderTol = 1.5e-4;
  constexpr double kExtrapolatedRelTol = 1e-5;  // Largest seen: 7.2e-6 at p = 0.37.
  constexpr double kDerivedRelTol = 3e-4;       // GCIs and e_ext; largest seen: 2.6e-4.
  constexpr double kRatioRelTol = 5e-5;         // Largest seen: 2.1e-5.

  // Our classification of each triple. Triples 2 3 4, 4 5 6 and 5 6 7 have
  // ln|e32/e21| + q(p) < 0 (the finer pair differs more than the coarser pair), which the
  // report's tool hid with the absolute value.
  const std::map<int, ConvergenceCase> expected_case = {
      {1, ConvergenceCase::kMonotone},  {2, ConvergenceCase::kDiverging},
      {3, ConvergenceCase::kMonotone},  {4, ConvergenceCase::kDiverging},
      {5, ConvergenceCase::kDiverging}, {6, ConvergenceCase::kMonotone}};
  const std::map<int, bool> expected_plausible = {{1, true}, {2, false}, {3, false},
                                                  {4, true}, {5, false}, {6, true}};

  for (int first = 1; first <= 6; ++first) {
    SCOPED_TRACE(::testing::Message() << "grids " << first << " " << first + 1 << " " << first + 2);
    const size_t i = static_cast<size_t>(first - 1);
    const std::array<double, 3> h = {report.h[i], report.h[i + 1], report.h[i + 2]};
    const std::array<double, 3> v = {report.value[i], report.value[i + 1], report.value[i + 2]};
    const StatusOr<GciAnalysis> result = AnalyzeGci(h, v);
    ASSERT_TRUE(result.ok()) << result.status();
    const GciAnalysis& a = *result;
    EXPECT_NE(a.r21, a.r32);
    EXPECT_NEAR(a.r21, fine.at("r21").at(first), 2 * kPrinted);
    EXPECT_NEAR(a.r32, fine.at("r32").at(first), 2 * kPrinted);
    EXPECT_NEAR(a.order, fine.at("p").at(first), kOrderTol);
    const double f_exact = fine.at("f_exact").at(first);
    EXPECT_NEAR(a.extrapolated, f_exact, kExtrapolatedRelTol * f_exact);
    EXPECT_NEAR(a.e_a, fine.at("e_approx").at(first), kPrinted);
    const double e_ext = fine.at("e_extrap").at(first);
    EXPECT_NEAR(a.e_ext, e_ext, kPrinted + kDerivedRelTol * e_ext);
    const double gci21 = fine.at("gci_fine").at(first);
    EXPECT_NEAR(a.gci_fine, gci21, kPrinted + kDerivedRelTol * gci21);
    // The fine table's "gci_coarse" is r21^p GCI21.
    const double r21p_gci21 = fine.at("gci_coarse").at(first);
    EXPECT_NEAR(std::pow(a.r21, a.order) * a.gci_fine, r21p_gci21,
                kPrinted + kDerivedRelTol * r21p_gci21);
    // The coarse table's "gci_fine" is GCI32 and its "e_approx" is |(V2 - V3)/V2|.
    const double gci32 = coarse.at("gci_fine").at(first);
    EXPECT_NEAR(a.gci_coarse, gci32, kPrinted + kDerivedRelTol * gci32);
    EXPECT_NEAR(std::fabs(a.e32 / a.value[1]), coarse.at("e_approx").at(first), kPrinted);
    // The report prints r21^p GCI21 / GCI32, the reciprocal of our asymptotic_ratio.
    const double reference_ratio = ratio.at("Asymptotic ratio").at(first);
    EXPECT_NEAR(1.0 / a.asymptotic_ratio, reference_ratio,
                kPrinted + kRatioRelTol * reference_ratio);

    EXPECT_EQ(a.convergence, expected_case.at(first))
        << "got " << ConvergenceCaseName(a.convergence);
    EXPECT_EQ(a.order_plausible, expected_plausible.at(first));
    EXPECT_TRUE(a.order_solved);
    EXPECT_LT(a.iterations, 100);
    EXPECT_LE(std::fabs(OrderEquationResidual(a)), 1e-10);
  }
}

// ---------------------------------------------------------------------------------------------
// Constructed cases.

// V_i = V0 + C h_i^p satisfies the order equation exactly, so the observed order is p and the
// extrapolated value is V0; and GCI32 / (r21^p GCI21) reduces to V1/V2.
void ExpectExactPowerLaw(const std::array<double, 3>& h, double order, double c) {
  SCOPED_TRACE(::testing::Message()
               << "h = " << h[0] << ", " << h[1] << ", " << h[2] << "; p = " << order);
  std::array<double, 3> v;
  for (size_t i = 0; i < 3; ++i) v[i] = 1.0 + c * std::pow(h[i], order);
  const StatusOr<GciAnalysis> result = AnalyzeGci(h, v);
  ASSERT_TRUE(result.ok()) << result.status();
  const GciAnalysis& a = *result;
  EXPECT_EQ(a.convergence, ConvergenceCase::kMonotone);
  EXPECT_TRUE(a.order_solved);
  EXPECT_NEAR(a.order, order, 1e-9);
  EXPECT_NEAR(a.extrapolated, 1.0, 1e-9);
  EXPECT_NEAR(a.e_ext, (v[0] - 1.0) / 1.0, 1e-9);
  EXPECT_NEAR(a.gci_fine, kGciSafetyFactor * (v[0] - 1.0) / v[0], 1e-9);
  EXPECT_NEAR(a.asymptotic_ratio, v[0] / v[1], 1e-9);
  EXPECT_LE(std::fabs(OrderEquationResidual(a)), 1e-10);
  EXPECT_LT(a.iterations, 100);
}

TEST(GciTest, KnownExactOrders) {
  ExpectExactPowerLaw({1.0, 1.5, 2.0}, 2.0, 0.01);      // r21 = 1.5 > r32 = 4/3
  ExpectExactPowerLaw({10.0, 15.0, 20.0}, 1.5, 0.001);  // the default 10, 15, 20 nm ladder
  ExpectExactPowerLaw({10.0, 15.0, 20.0}, 1.0, 0.1);
  ExpectExactPowerLaw({1.0, 1.1, 2.0}, 1.5, 0.05);  // r32 > r21
  ExpectExactPowerLaw({1.0, 2.0, 2.5}, 0.7, 0.02);
  ExpectExactPowerLaw({1.0, 1.05, 1.2}, 3.0, 0.01);
}

// h = 1, 1.1, 2.0: r32 (1.82) is much larger than r21 (1.1). The plain fixed-point iteration
// does not converge here (|dT/dp| > 1 at the root and it runs off to p ~ 1e3); the bracketed
// root finder must still solve the equation quickly.
TEST(GciTest, LargeR32OverR21SolvesQuickly) {
  const std::array<double, 3> h = {1.0, 1.1, 2.0};
  for (const std::array<double, 3>& v : std::array<std::array<double, 3>, 3>{
           {{1.0 + 0.05, 1.0 + 0.05 * std::pow(1.1, 1.5), 1.0 + 0.05 * std::pow(2.0, 1.5)},
            {10.0, 10.1, 12.0},
            {266.4, 266.9, 281.0}}}) {
    SCOPED_TRACE(::testing::Message() << "V = " << v[0] << ", " << v[1] << ", " << v[2]);
    EXPECT_EQ(PlainFixedPointSteps(h, v, 1000), -1);
    const StatusOr<GciAnalysis> result = AnalyzeGci(h, v);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_TRUE(result->order_solved);
    EXPECT_LE(std::fabs(OrderEquationResidual(*result)), 1e-10);
    EXPECT_LT(result->iterations, 100);
    EXPECT_TRUE(std::isfinite(result->gci_fine));
  }
}

TEST(GciTest, Oscillatory) {
  // V goes up then down: s = -1. Constant ratio 2, so q = 0 and p = ln(1.5)/ln 2, r21^p = 1.5:
  // V_ext = 1 + (1 - 1.1)/0.5 = 0.8 and GCI_fine = 1.25 * 0.1 / 0.5 = 0.25.
  const StatusOr<GciAnalysis> result = AnalyzeGci({1.0, 2.0, 4.0}, {1.0, 1.1, 0.95});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->convergence, ConvergenceCase::kOscillatory);
  EXPECT_TRUE(result->order_solved);
  EXPECT_NEAR(result->order, std::log(1.5) / std::log(2.0), 1e-12);
  EXPECT_NEAR(result->extrapolated, 0.8, 1e-12);
  EXPECT_NEAR(result->e_a, 0.1, 1e-12);
  EXPECT_NEAR(result->gci_fine, 0.25, 1e-12);
  EXPECT_NEAR(result->HalfWidth(), 0.25, 1e-12);
  EXPECT_TRUE(result->order_plausible);

  // Non-constant ratios: s = -1 is kept inside q(p) as in Celik (2008).
  const StatusOr<GciAnalysis> uneven = AnalyzeGci({1.0, 1.5, 2.0}, {1.0, 1.1, 0.95});
  ASSERT_TRUE(uneven.ok()) << uneven.status();
  EXPECT_EQ(uneven->convergence, ConvergenceCase::kOscillatory);
  EXPECT_TRUE(uneven->order_solved);
  EXPECT_LE(std::fabs(OrderEquationResidual(*uneven)), 1e-10);
  EXPECT_LT(uneven->iterations, 100);
}

TEST(GciTest, Diverging) {
  // The difference grows with refinement (0.005 between the coarse pair, 0.01 between the
  // fine pair): ln|e32/e21| = ln 0.5 < 0 with q = 0, so p = |ln 0.5|/ln 2 = 1 comes only from
  // the absolute value. Still reported: V_ext = 1 + 0.01/(2 - 1), GCI = 1.25 * 0.01 / 1.
  const StatusOr<GciAnalysis> result = AnalyzeGci({1.0, 2.0, 4.0}, {1.00, 0.99, 0.985});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->convergence, ConvergenceCase::kDiverging);
  EXPECT_TRUE(result->order_solved);
  EXPECT_NEAR(result->order, 1.0, 1e-12);
  EXPECT_NEAR(result->extrapolated, 1.01, 1e-12);
  EXPECT_NEAR(result->e_ext, 0.01 / 1.01, 1e-12);
  EXPECT_NEAR(result->gci_fine, 0.0125, 1e-12);

  // The same with non-constant ratios, where q(p) != 0.
  const StatusOr<GciAnalysis> uneven = AnalyzeGci({10.0, 15.0, 20.0}, {100.0, 99.0, 98.6});
  ASSERT_TRUE(uneven.ok()) << uneven.status();
  EXPECT_EQ(uneven->convergence, ConvergenceCase::kDiverging);
  EXPECT_TRUE(uneven->order_solved);
  EXPECT_LE(std::fabs(OrderEquationResidual(*uneven)), 1e-10);
  const double inner = std::log(std::fabs(uneven->e32 / uneven->e21)) +
                       std::log(std::expm1(uneven->order * std::log(1.5)) /
                                std::expm1(uneven->order * std::log(20.0 / 15.0)));
  EXPECT_LT(inner, 0.0);
}

TEST(GciTest, DegenerateUsesSpreadBound) {
  {
    const StatusOr<GciAnalysis> result = AnalyzeGci({10.0, 15.0, 20.0}, {2.0, 2.0, 2.2});
    ASSERT_TRUE(result.ok()) << result.status();
    const GciAnalysis& a = *result;
    EXPECT_EQ(a.convergence, ConvergenceCase::kDegenerate);
    EXPECT_TRUE(std::isnan(a.order));
    EXPECT_TRUE(std::isnan(a.extrapolated));
    EXPECT_TRUE(std::isnan(a.e_ext));
    EXPECT_TRUE(std::isnan(a.gci_coarse));
    EXPECT_TRUE(std::isnan(a.asymptotic_ratio));
    EXPECT_FALSE(a.order_plausible);
    EXPECT_FALSE(a.order_solved);
    EXPECT_EQ(a.iterations, 0);
    EXPECT_DOUBLE_EQ(a.e_a, 0.0);
    EXPECT_NEAR(a.gci_fine, 1.25 * 0.2 / 2.0, 1e-12);
    EXPECT_NEAR(a.HalfWidth(), 0.25, 1e-12);
  }
  {
    const StatusOr<GciAnalysis> result = AnalyzeGci({10.0, 15.0, 20.0}, {2.0, 2.1, 2.1});
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->convergence, ConvergenceCase::kDegenerate);
    EXPECT_NEAR(result->gci_fine, 1.25 * 0.1 / 2.0, 1e-12);
  }
  {
    const StatusOr<GciAnalysis> result = AnalyzeGci({10.0, 15.0, 20.0}, {266.0, 266.0, 266.0});
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->convergence, ConvergenceCase::kDegenerate);
    EXPECT_EQ(result->gci_fine, 0.0);
    EXPECT_EQ(result->HalfWidth(), 0.0);
  }
  {
    // "Zero" is relative to V1: 1e-11 h on 266 h is below 1e-12 * V1, 1e-9 h is not.
    const StatusOr<GciAnalysis> below =
        AnalyzeGci({10.0, 15.0, 20.0}, {266.0, 266.0 + 1e-11, 267.0});
    ASSERT_TRUE(below.ok()) << below.status();
    EXPECT_EQ(below->convergence, ConvergenceCase::kDegenerate);
    const StatusOr<GciAnalysis> above =
        AnalyzeGci({10.0, 15.0, 20.0}, {266.0, 266.0 + 1e-9, 267.0});
    ASSERT_TRUE(above.ok()) << above.status();
    EXPECT_NE(above->convergence, ConvergenceCase::kDegenerate);
  }
}

TEST(GciTest, OrderOutsideSearchRangeIsFlagged) {
  {
    // Constant ratio 2 with e32/e21 = 2^25: the exact order 25 is above kGciMaxOrder.
    const double e21 = 1e-8;
    const StatusOr<GciAnalysis> result =
        AnalyzeGci({1.0, 2.0, 4.0}, {1.0, 1.0 + e21, 1.0 + e21 + std::ldexp(e21, 25)});
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_FALSE(result->order_solved);
    EXPECT_FALSE(result->order_plausible);
    EXPECT_DOUBLE_EQ(result->order, kGciMaxOrder);
    EXPECT_EQ(result->convergence, ConvergenceCase::kMonotone);
    EXPECT_TRUE(std::isfinite(result->gci_fine));
  }
  {
    // Equal differences on a constant ratio: the order is 0, below kGciMinOrder. The best
    // estimate is kGciMinOrder and the error bar is correspondingly enormous.
    const StatusOr<GciAnalysis> result = AnalyzeGci({1.0, 2.0, 4.0}, {1.0, 1.5, 2.0});
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_FALSE(result->order_solved);
    EXPECT_FALSE(result->order_plausible);
    EXPECT_DOUBLE_EQ(result->order, kGciMinOrder);
    EXPECT_GT(result->gci_fine, 1e5);
  }
  {
    // No root at all: with h = 1, 1.1, 2 and V = 10, 10.3, 12, ln|e32/e21| + q(p) is already
    // negative at p -> 0 (-0.10) and g(p) decreases, because q falls faster (slope near
    // ln(r21/r32) = -0.50) than p ln r21 rises (0.095). The best estimate is the low end.
    const StatusOr<GciAnalysis> result = AnalyzeGci({1.0, 1.1, 2.0}, {10.0, 10.3, 12.0});
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_FALSE(result->order_solved);
    EXPECT_FALSE(result->order_plausible);
    EXPECT_DOUBLE_EQ(result->order, kGciMinOrder);
    EXPECT_EQ(result->convergence, ConvergenceCase::kDiverging);
    EXPECT_GT(result->gci_fine, 1e3);
  }
}

TEST(GciTest, NoRouteOnAnyGrid) {
  for (size_t missing = 0; missing < 3; ++missing) {
    SCOPED_TRACE(::testing::Message() << "no route on grid " << missing);
    std::array<double, 3> v = {266.4, 268.1, 274.9};
    v[missing] = kInf;
    const StatusOr<GciAnalysis> result = AnalyzeGci({10.0, 15.0, 20.0}, v);
    ASSERT_TRUE(result.ok()) << result.status();
    const GciAnalysis& a = *result;
    EXPECT_EQ(a.convergence, ConvergenceCase::kNoRoute);
    EXPECT_EQ(a.h[0], 10.0);
    EXPECT_EQ(a.h[2], 20.0);
    EXPECT_EQ(a.value[missing], kInf);
    for (double field : {a.r21, a.r32, a.e21, a.e32, a.order, a.extrapolated, a.e_a, a.e_ext,
                         a.gci_fine, a.gci_coarse, a.asymptotic_ratio, a.HalfWidth()}) {
      EXPECT_TRUE(std::isnan(field));
    }
    EXPECT_FALSE(a.order_plausible);
    EXPECT_FALSE(a.order_solved);
    EXPECT_EQ(a.iterations, 0);
  }
}

TEST(GciTest, IndependentOfUnits) {
  // Hours and nautical miles versus seconds and metres: the same order and fractions.
  const StatusOr<GciAnalysis> hours = AnalyzeGci({10.0, 15.0, 20.0}, {266.4, 268.1, 274.9});
  const StatusOr<GciAnalysis> seconds =
      AnalyzeGci({18520.0, 27780.0, 37040.0}, {266.4 * 3600.0, 268.1 * 3600.0, 274.9 * 3600.0});
  ASSERT_TRUE(hours.ok()) << hours.status();
  ASSERT_TRUE(seconds.ok()) << seconds.status();
  EXPECT_EQ(hours->convergence, seconds->convergence);
  EXPECT_NEAR(hours->order, seconds->order, 1e-10);
  EXPECT_NEAR(hours->gci_fine, seconds->gci_fine, 1e-12);
  EXPECT_NEAR(hours->extrapolated * 3600.0, seconds->extrapolated, 1e-6);
  EXPECT_NEAR(hours->HalfWidth() * 3600.0, seconds->HalfWidth(), 1e-6);
}

// Many random triples: whenever the order is solved, it satisfies the equation and the root
// finder stays well below its cap.
TEST(GciTest, RandomTriplesSatisfyTheOrderEquation) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> ratio(1.05, 3.0);
  std::uniform_real_distribution<double> step(-5.0, 5.0);
  int solved = 0;
  std::map<ConvergenceCase, int> cases;
  for (int trial = 0; trial < 20000; ++trial) {
    const double h1 = 10.0;
    const double h2 = h1 * ratio(rng);
    const double h3 = h2 * ratio(rng);
    const double v1 = 266.0;
    const double v2 = v1 + step(rng);
    const double v3 = v2 + step(rng);
    const StatusOr<GciAnalysis> result = AnalyzeGci({h1, h2, h3}, {v1, v2, v3});
    ASSERT_TRUE(result.ok()) << result.status();
    ++cases[result->convergence];
    if (!result->order_solved) continue;
    ++solved;
    ASSERT_LE(std::fabs(OrderEquationResidual(*result)), 1e-10)
        << "h = " << h1 << ", " << h2 << ", " << h3 << "; V = " << v1 << ", " << v2 << ", " << v3
        << "; p = " << result->order;
    ASSERT_LT(result->iterations, 100);
    ASSERT_TRUE(std::isfinite(result->gci_fine));
  }
  EXPECT_GT(solved, 15000);
  EXPECT_GT(cases[ConvergenceCase::kMonotone], 1000);
  EXPECT_GT(cases[ConvergenceCase::kOscillatory], 1000);
  EXPECT_GT(cases[ConvergenceCase::kDiverging], 1000);
}

// ---------------------------------------------------------------------------------------------
// Bad input.

void ExpectInvalid(const std::array<double, 3>& h, const std::array<double, 3>& v,
                   const std::string& message_part) {
  SCOPED_TRACE(::testing::Message() << "h = " << h[0] << ", " << h[1] << ", " << h[2]
                                    << "; V = " << v[0] << ", " << v[1] << ", " << v[2]);
  const StatusOr<GciAnalysis> result = AnalyzeGci(h, v);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find(message_part), std::string_view::npos)
      << result.status();
}

TEST(GciTest, RejectsBadGridSpacings) {
  const std::array<double, 3> v = {266.4, 268.1, 274.9};
  ExpectInvalid({15.0, 10.0, 20.0}, v, "strictly increasing");
  ExpectInvalid({10.0, 10.0, 20.0}, v, "strictly increasing");
  ExpectInvalid({20.0, 15.0, 10.0}, v, "finest first");
  ExpectInvalid({0.0, 15.0, 20.0}, v, "h[0] = 0");
  ExpectInvalid({-10.0, 15.0, 20.0}, v, "finite and > 0");
  ExpectInvalid({10.0, kNaN, 20.0}, v, "h[1]");
  ExpectInvalid({10.0, 15.0, kInf}, v, "h[2] = inf");
  ExpectInvalid({1e-300, 1e10, 1e11}, v, "must be finite and exceed 1");  // h2/h1 overflows
  // Bad spacings are rejected even when a grid had no route.
  ExpectInvalid({15.0, 10.0, 20.0}, {kInf, 268.1, 274.9}, "strictly increasing");
}

TEST(GciTest, RejectsBadValues) {
  const std::array<double, 3> h = {10.0, 15.0, 20.0};
  ExpectInvalid(h, {kNaN, 268.1, 274.9}, "values[0] is NaN");
  ExpectInvalid(h, {266.4, kNaN, kInf}, "values[1] is NaN");
  ExpectInvalid(h, {266.4, 0.0, 274.9}, "values[1] = 0");
  ExpectInvalid(h, {266.4, 268.1, -1.0}, "must be > 0");
  ExpectInvalid(h, {266.4, -kInf, 274.9}, "values[1] = -inf");
}

}  // namespace
}  // namespace wxroute
