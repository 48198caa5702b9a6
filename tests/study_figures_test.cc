// Figures and CSV tables of uncertainty studies (core/study/study_figures.h): the CSVs parsed
// back and compared with the statistics and with hand-computed values (tolerance: half a unit
// in the printed digit), the SVGs checked for well-formedness (a small tag-balance checker, and
// xmllint when the machine has it), for escaped text, for no NaN or infinity, and for the
// number of data markers a known input must give.
#include "core/study/study_figures.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/study/study_stats.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- helpers: a CSV reader and an XML well-formedness check ----

using CsvTable = std::vector<std::vector<std::string>>;

// RFC 4180: fields separated by commas, quoted fields with "" for a quote.
CsvTable ParseCsv(const std::string& text) {
  CsvTable rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
    } else if (c == '\n') {
      row.push_back(field);
      rows.push_back(row);
      row.clear();
      field.clear();
    } else {
      field += c;
    }
  }
  EXPECT_FALSE(quoted) << "unterminated quote";
  EXPECT_TRUE(row.empty() && field.empty()) << "CSV must end with a line break";
  return rows;
}

// Column name -> index of the header row; every row the same width.
std::map<std::string, size_t> Columns(const CsvTable& t) {
  std::map<std::string, size_t> columns;
  if (t.empty()) return columns;
  for (size_t i = 0; i < t[0].size(); ++i) columns[t[0][i]] = i;
  for (const auto& row : t) EXPECT_EQ(row.size(), t[0].size());
  return columns;
}

double ToDouble(const std::string& s) {
  if (s.empty()) return std::numeric_limits<double>::quiet_NaN();
  size_t used = 0;
  const double v = std::stod(s, &used);
  EXPECT_EQ(used, s.size()) << s;
  return v;
}

// Balanced tags, attributes quoted, every '&' an entity. Returns "" or what is wrong.
std::string XmlProblem(const std::string& xml) {
  std::vector<std::string> open;
  size_t i = 0;
  bool root_seen = false;
  while (i < xml.size()) {
    const char c = xml[i];
    if (c == '&') {
      const size_t semi = xml.find(';', i);
      if (semi == std::string::npos) return "bare &";
      const std::string entity = xml.substr(i + 1, semi - i - 1);
      if (entity != "amp" && entity != "lt" && entity != "gt" && entity != "quot" &&
          entity != "apos" && (entity.empty() || entity[0] != '#')) {
        return "unknown entity &" + entity + ";";
      }
      i = semi + 1;
      continue;
    }
    if (c == '>') return "stray > at " + std::to_string(i);
    if (c != '<') {
      if (open.empty() && !std::isspace(static_cast<unsigned char>(c))) return "text outside root";
      ++i;
      continue;
    }
    if (xml.compare(i, 2, "<?") == 0) {
      const size_t end = xml.find("?>", i);
      if (end == std::string::npos) return "unterminated <?";
      i = end + 2;
      continue;
    }
    // A tag: find its end outside quoted attribute values.
    size_t j = i + 1;
    char quote = 0;
    for (; j < xml.size(); ++j) {
      if (quote != 0) {
        if (xml[j] == quote)
          quote = 0;
        else if (xml[j] == '<')
          return "< inside an attribute";
      } else if (xml[j] == '"' || xml[j] == '\'') {
        quote = xml[j];
      } else if (xml[j] == '>') {
        break;
      } else if (xml[j] == '<') {
        return "< inside a tag";
      }
    }
    if (j >= xml.size()) return "unterminated tag";
    std::string tag = xml.substr(i + 1, j - i - 1);
    i = j + 1;
    if (!tag.empty() && tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (open.empty() || open.back() != name) return "unbalanced </" + name + ">";
      open.pop_back();
      continue;
    }
    const bool self_closing = !tag.empty() && tag.back() == '/';
    const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
    if (name.empty()) return "empty tag name";
    if (open.empty()) {
      if (root_seen) return "two roots";
      root_seen = true;
    }
    if (!self_closing) open.push_back(name);
  }
  if (!open.empty()) return "unclosed <" + open.back() + ">";
  if (!root_seen) return "no root element";
  return "";
}

int CountOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

void ExpectValidSvg(const StudyFigure& figure) {
  SCOPED_TRACE(figure.name);
  EXPECT_EQ(XmlProblem(figure.svg), "");
  EXPECT_THAT(figure.svg, ::testing::HasSubstr("<svg xmlns=\"http://www.w3.org/2000/svg\""));
  std::string lower = figure.svg;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  EXPECT_EQ(lower.find("nan"), std::string::npos);
  EXPECT_EQ(lower.find("inf"), std::string::npos);
  EXPECT_FALSE(figure.title.empty());
  // The outside check, when the machine has it (no dependency is added for it).
  if (std::system("command -v xmllint >/dev/null 2>&1") == 0) {
    const wxroute::testing_support::ScopedTempDir tmp;
    const std::string path = tmp.File("study_figure_" + figure.name + ".svg");
    std::ofstream(path) << figure.svg;
    EXPECT_EQ(std::system(("xmllint --noout '" + path + "'").c_str()), 0) << path;
  }
}

const StudyFigure& Named(const std::vector<StudyFigure>& figures, const std::string& name) {
  for (const StudyFigure& f : figures) {
    if (f.name == name) return f;
  }
  ADD_FAILURE() << "no figure " << name;
  return figures.front();
}

// ---- a known study ----

StudySpec MakeSpec(int departures) {
  StudySpec spec;
  spec.start = {-13.8, -171.8};
  spec.finish = {-17.5, -149.8};
  spec.schedule.from_hours = 131496;  // 1985-01-01T00:00Z
  spec.schedule.every_hours = 6;
  spec.schedule.to_hours = 131496 + 6.0 * (departures - 1);
  spec.factors = {0.9, 1.0, 1.1};
  spec.ladder_nm = {1, 2, 4};
  spec.weather = "a<b&c\"d";  // text that must be escaped in the SVG
  spec.polar = "boeck-v2";
  return spec;
}

StudySample MakeSample(int32_t departure, int32_t factor, std::vector<double> hours) {
  StudySample s;
  s.departure = departure;
  s.factor = factor;
  const double dn[] = {1, 2, 4};
  for (size_t i = 0; i < hours.size(); ++i) {
    StudyGridResult g;
    g.dn_nm = dn[i];
    g.reachable = std::isfinite(hours[i]);
    g.voyage_hours = hours[i];
    g.arcs = 1234 + static_cast<int64_t>(i);
    g.solve_ms = 12.34;
    s.grids.push_back(g);
  }
  return s;
}

// Three departures x factors {0.9, 1.0, 1.1}; grids 1, 2, 4 nm. The grids of every sample are
// the NASA vector (V1 = 0.97050, GCI_fine 0.001031) scaled by k: V_t = 0.9705 k, the GCI is
// unchanged. Departure 0 at P = 1.0 has no route on the coarsest grid, so the default
// departure of vt_vs_dn is 1. At P = 1.1, departure 2 failed (an error with a comma and
// quotes, for the CSV).
//   k at P = 1.0: 200, 220, 240; at P = 0.9: 1.1 x those; at P = 1.1: 0.9 x those.
//   Mean V_t at P = 1.0: 0.9705 x 220 = 213.51 h; sd 0.9705 x 20 = 19.41 h.
std::vector<StudySample> KnownSamples() {
  const double nasa[] = {0.97050, 0.96854, 0.96178};
  const double k[] = {200, 220, 240};
  const double scale[] = {1.1, 1.0, 0.9};
  std::vector<StudySample> samples;
  for (int d = 0; d < 3; ++d) {
    for (int f = 0; f < 3; ++f) {
      if (d == 2 && f == 2) {
        StudySample s;
        s.departure = d;
        s.factor = f;
        s.error = "weather ends at \"2000-07-31\", extend it";
        samples.push_back(s);
        continue;
      }
      const double m = k[d] * scale[f];
      samples.push_back(MakeSample(d, f, {nasa[0] * m, nasa[1] * m, nasa[2] * m}));
    }
  }
  samples[1].grids[2].reachable = false;  // departure 0, P = 1.0
  samples[1].grids[2].voyage_hours = kInf;
  return samples;
}

TEST(StudyFiguresTest, FiguresAreWellFormedWithOneMarkerPerPoint) {
  const StudySpec spec = MakeSpec(3);
  const std::vector<StudySample> samples = KnownSamples();
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);
  const std::vector<StudyFigure> figures = MakeStudyFigures(spec, stats, samples);
  ASSERT_EQ(figures.size(), 5u);
  const std::vector<std::string> names = {"vt_vs_factor", "nondim_vs_factor", "nondim_sd_vs_factor",
                                          "gci_vs_vt", "vt_vs_dn"};
  for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(figures[i].name, names[i]);
  for (const StudyFigure& f : figures) {
    ExpectValidSvg(f);
    SCOPED_TRACE(f.name);
    EXPECT_THAT(f.svg, ::testing::HasSubstr("a&lt;b&amp;c&quot;d"));
    EXPECT_THAT(f.svg, ::testing::Not(::testing::HasSubstr("a<b")));
    EXPECT_THAT(f.svg, ::testing::Not(::testing::HasSubstr("no data yet")));
  }
  // Data markers are the only circles: one per factor with data.
  EXPECT_EQ(CountOf(Named(figures, "vt_vs_factor").svg, "<circle"), 3);
  EXPECT_EQ(CountOf(Named(figures, "nondim_vs_factor").svg, "<circle"), 3);
  // sd: three factors with >= 2 non-dimensional values; mean GCI: three factors.
  EXPECT_EQ(CountOf(Named(figures, "nondim_sd_vs_factor").svg, "<circle"), 6);
  // GCI_fine at P = 1.0: departures 1 and 2 (departure 0 has no route on one grid).
  EXPECT_EQ(CountOf(Named(figures, "gci_vs_vt").svg, "<circle"), 2);
  // Three grids, plus the extrapolated value as a diamond.
  const StudyFigure& dn = Named(figures, "vt_vs_dn");
  EXPECT_EQ(CountOf(dn.svg, "<circle"), 3);
  EXPECT_THAT(dn.svg, ::testing::HasSubstr("stroke-dasharray"));
  EXPECT_THAT(dn.svg, ::testing::HasSubstr("departure 1 (1985-01-01T06:00Z)"));
  // Axis labels with units, and nice ticks: P from 0.90 to 1.10 in steps of 0.05.
  const StudyFigure& vt = Named(figures, "vt_vs_factor");
  EXPECT_THAT(vt.svg, ::testing::HasSubstr("voyage time V_t (h)"));
  EXPECT_THAT(vt.svg, ::testing::HasSubstr("performance factor P"));
  for (const char* tick : {">0.90<", ">0.95<", ">1.00<", ">1.05<", ">1.10<"}) {
    EXPECT_THAT(vt.svg, ::testing::HasSubstr(tick));
  }
  EXPECT_THAT(Named(figures, "gci_vs_vt").svg, ::testing::HasSubstr("GCI_fine (% of V_t)"));
  EXPECT_THAT(dn.svg, ::testing::HasSubstr("grid spacing d_n (nm)"));
}

TEST(StudyFiguresTest, FigureCsvsHoldTheStatistics) {
  const StudySpec spec = MakeSpec(3);
  const std::vector<StudySample> samples = KnownSamples();
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);
  const std::vector<StudyFigure> figures = MakeStudyFigures(spec, stats, samples);

  // vt_vs_factor: one row per factor. At P = 1.0: mean 0.9705 x 220 = 213.51, sd 19.41.
  const CsvTable vt = ParseCsv(Named(figures, "vt_vs_factor").csv);
  auto c = Columns(vt);
  ASSERT_EQ(vt.size(), 4u);
  EXPECT_EQ(vt[2][c["factor"]], "1");
  EXPECT_EQ(vt[2][c["n"]], "3");
  EXPECT_NEAR(ToDouble(vt[2][c["mean_hours"]]), 213.51, 5e-5);
  EXPECT_NEAR(ToDouble(vt[2][c["sd_hours"]]), 19.41, 5e-5);
  EXPECT_NEAR(ToDouble(vt[2][c["min_hours"]]), 194.1, 5e-5);
  EXPECT_NEAR(ToDouble(vt[2][c["max_hours"]]), 232.92, 5e-5);
  for (size_t r = 1; r < vt.size(); ++r) {
    const FactorStatistics& f = stats.factors[r - 1];
    EXPECT_NEAR(ToDouble(vt[r][c["mean_hours"]]), f.mean_hours, 5e-5);
    EXPECT_EQ(ToDouble(vt[r][c["n"]]), static_cast<double>(f.n));
  }
  // P = 1.1: two samples (departure 2 failed): 0.9 x 0.9705 x {200, 220}: mean 183.4245,
  // sd 0.9 x 0.9705 x 20 / sqrt(2) = 12.35 (12.3520...).
  EXPECT_EQ(vt[3][c["n"]], "2");
  EXPECT_NEAR(ToDouble(vt[3][c["mean_hours"]]), 183.4245, 5e-5);
  EXPECT_NEAR(ToDouble(vt[3][c["sd_hours"]]), 0.9 * 0.9705 * 20 / std::sqrt(2.0), 5e-5);

  // nondim_vs_factor: exactly 1.1, 1, 0.9 with sd 0.
  const CsvTable nd = ParseCsv(Named(figures, "nondim_vs_factor").csv);
  c = Columns(nd);
  ASSERT_EQ(nd.size(), 4u);
  EXPECT_NEAR(ToDouble(nd[1][c["nondim_mean"]]), 1.1, 5e-7);
  EXPECT_NEAR(ToDouble(nd[2][c["nondim_mean"]]), 1.0, 5e-7);
  EXPECT_NEAR(ToDouble(nd[3][c["nondim_mean"]]), 0.9, 5e-7);
  EXPECT_NEAR(ToDouble(nd[1][c["nondim_sd"]]), 0.0, 5e-7);
  EXPECT_EQ(nd[3][c["nondim_n"]], "2");

  // nondim_sd_vs_factor: mean GCI_fine is the NASA 0.1031 % everywhere.
  const CsvTable sd = ParseCsv(Named(figures, "nondim_sd_vs_factor").csv);
  c = Columns(sd);
  for (size_t r = 1; r < sd.size(); ++r) {
    EXPECT_NEAR(ToDouble(sd[r][c["mean_gci_fine_percent"]]), 0.1031, 5e-5);
    EXPECT_NEAR(ToDouble(sd[r][c["nondim_sd_percent"]]), 0.0, 5e-5);
  }
  EXPECT_EQ(sd[2][c["gci_n"]], "2");  // P = 1.0: departure 0 has no route on one grid

  // gci_vs_vt: departures 1 and 2.
  const CsvTable g = ParseCsv(Named(figures, "gci_vs_vt").csv);
  c = Columns(g);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g[1][c["departure"]], "1");
  EXPECT_EQ(g[1][c["departure_utc"]], "1985-01-01T06:00Z");
  EXPECT_NEAR(ToDouble(g[1][c["vt_hours"]]), 0.9705 * 220, 5e-5);
  EXPECT_NEAR(ToDouble(g[1][c["gci_fine_percent"]]), 0.1031, 5e-5);
  EXPECT_EQ(g[1][c["convergence"]], "monotone");
  EXPECT_NEAR(ToDouble(g[1][c["order"]]), 1.786170, 5e-7);

  // vt_vs_dn: three grids and the extrapolated value 0.971300 x 220 = 213.686 h at d_n = 0;
  // the finest grid carries +-GCI_fine V1 = 0.001031 x 213.51 = 0.2201 h.
  const CsvTable v = ParseCsv(Named(figures, "vt_vs_dn").csv);
  c = Columns(v);
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[1][c["kind"]], "grid");
  EXPECT_EQ(v[1][c["dn_nm"]], "1.000");
  EXPECT_NEAR(ToDouble(v[1][c["voyage_hours"]]), 0.97050 * 220, 5e-5);
  EXPECT_NEAR(ToDouble(v[1][c["half_width_hours"]]), 0.001031 * 0.9705 * 220, 5e-7 * 214);
  EXPECT_EQ(v[2][c["half_width_hours"]], "");
  EXPECT_EQ(v[4][c["kind"]], "extrapolated");
  EXPECT_NEAR(ToDouble(v[4][c["dn_nm"]]), 0.0, 0);
  EXPECT_NEAR(ToDouble(v[4][c["voyage_hours"]]), 0.971300 * 220, 5e-7 * 220);
}

TEST(StudyFiguresTest, VtVsDnDepartureOption) {
  const StudySpec spec = MakeSpec(3);
  const std::vector<StudySample> samples = KnownSamples();
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);
  FigureOptions options;
  options.departure = 0;  // two grids reachable: points, but no extrapolation or error bar
  const StudyFigure fig0 = Named(MakeStudyFigures(spec, stats, samples, options), "vt_vs_dn");
  ExpectValidSvg(fig0);
  EXPECT_THAT(fig0.svg, ::testing::HasSubstr("departure 0"));
  EXPECT_EQ(CountOf(fig0.svg, "<circle"), 2);
  EXPECT_THAT(fig0.svg, ::testing::HasSubstr("no_route"));
  const CsvTable t = ParseCsv(fig0.csv);
  auto c = Columns(t);
  ASSERT_EQ(t.size(), 4u);  // three grids, no extrapolated row
  EXPECT_EQ(t[3][c["reachable"]], "0");
  EXPECT_EQ(t[3][c["voyage_hours"]], "");

  options.departure = 7;  // not in the study
  const StudyFigure none = Named(MakeStudyFigures(spec, stats, samples, options), "vt_vs_dn");
  ExpectValidSvg(none);
  EXPECT_THAT(none.svg, ::testing::HasSubstr("no data yet"));
  EXPECT_EQ(ParseCsv(none.csv).size(), 1u);  // the header
}

// A least-squares study (five grids): vt_vs_dn draws every grid and the estimator's own bar, and
// the tables carry the estimator's columns. V = 100 + 0.5 h on h = 10 .. 20: U = 6.25 h, phi_0 =
// 100 (study_stats_test.cc works these out).
TEST(StudyFiguresTest, LeastSquaresStudyDrawsItsOwnBar) {
  StudySpec spec = MakeSpec(1);
  spec.factors = {1.0};
  spec.ladder_nm = {10, 12.5, 15, 17.5, 20};
  StudySample sample;
  for (double h : spec.ladder_nm) {
    StudyGridResult g;
    g.dn_nm = h;
    g.reachable = true;
    g.voyage_hours = 100 + 0.5 * h;
    sample.grids.push_back(g);
  }
  const std::vector<StudySample> samples = {sample};
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);
  const StudyFigure fig = Named(MakeStudyFigures(spec, stats, samples), "vt_vs_dn");
  ExpectValidSvg(fig);
  EXPECT_THAT(fig.svg, ::testing::HasSubstr("least squares over 5 grids"));
  EXPECT_THAT(fig.svg, ::testing::HasSubstr("power fit"));
  EXPECT_THAT(fig.svg, ::testing::HasSubstr("± U = 6.25 h"));
  EXPECT_THAT(fig.svg, ::testing::Not(::testing::HasSubstr("GCI_fine V_1")));
  const CsvTable v = ParseCsv(fig.csv);
  auto c = Columns(v);
  ASSERT_EQ(v.size(), 7u);  // five grids and phi_0
  EXPECT_NEAR(ToDouble(v[1][c["half_width_hours"]]), 6.25, 5e-4);
  EXPECT_EQ(v[6][c["kind"]], "extrapolated");
  EXPECT_NEAR(ToDouble(v[6][c["voyage_hours"]]), 100, 5e-4);
  EXPECT_EQ(CountOf(fig.svg, "<circle"), 5);

  const CsvTable d = ParseCsv(StudyDeparturesCsv(stats));
  c = Columns(d);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[1][c["estimator"]], "least_squares");
  EXPECT_EQ(d[1][c["bar_class"]], "good");
  EXPECT_EQ(d[1][c["fit"]], "power");
  EXPECT_EQ(d[1][c["no_bar"]], "none");
  EXPECT_NEAR(ToDouble(d[1][c["half_width_hours"]]), 6.25, 5e-4);
  EXPECT_NEAR(ToDouble(d[1][c["bar_fraction"]]), 6.25 / 105, 5e-6);
  EXPECT_EQ(c.count("nondim_1"), 1u);
  const CsvTable f = ParseCsv(StudyFactorsCsv(stats));
  c = Columns(f);
  EXPECT_EQ(f[1][c["bar_n"]], "1");
  EXPECT_NEAR(ToDouble(f[1][c["mean_half_width_hours"]]), 6.25, 5e-4);
  const CsvTable s = ParseCsv(StudySummaryCsv(stats));
  std::map<std::string, std::string> kv;
  for (size_t r = 1; r < s.size(); ++r) kv[s[r][0]] = s[r][1];
  EXPECT_EQ(kv["estimator"], "least_squares");
  EXPECT_EQ(kv["bar_class_good"], "1");
  EXPECT_EQ(kv["fit_power"], "1");
  EXPECT_EQ(kv["departures_bar_trusted"], "1");
  EXPECT_EQ(kv["samples_no_bar_none"], "1");
  EXPECT_NEAR(ToDouble(kv["median_half_width_fraction"]), 6.25 / 105, 5e-6);
  // The Celik columns stay.
  EXPECT_EQ(kv["departures_with_gci_analysis"], "1");
}

TEST(StudyFiguresTest, NoDataYet) {
  const StudySpec spec = MakeSpec(100);
  const std::vector<StudySample> none;
  const StudyStatistics stats = ComputeStudyStatistics(spec, none);
  const std::vector<StudyFigure> figures = MakeStudyFigures(spec, stats, none);
  ASSERT_EQ(figures.size(), 5u);
  for (const StudyFigure& f : figures) {
    ExpectValidSvg(f);
    EXPECT_THAT(f.svg, ::testing::HasSubstr("no data yet")) << f.name;
    EXPECT_EQ(CountOf(f.svg, "<circle"), 0) << f.name;
    const CsvTable t = ParseCsv(f.csv);
    ASSERT_GE(t.size(), 1u);
    Columns(t);
  }
  // The per-factor tables still list the factors, with empty values.
  const CsvTable vt = ParseCsv(Named(figures, "vt_vs_factor").csv);
  ASSERT_EQ(vt.size(), 4u);
  EXPECT_EQ(vt[1][Columns(vt)["mean_hours"]], "");
  EXPECT_EQ(ParseCsv(Named(figures, "gci_vs_vt").csv).size(), 1u);

  // All unreachable: still no data, still valid.
  std::vector<StudySample> lost;
  for (int f = 0; f < 3; ++f) lost.push_back(MakeSample(0, f, {kInf, kInf, kInf}));
  const StudyStatistics lost_stats = ComputeStudyStatistics(spec, lost);
  for (const StudyFigure& f : MakeStudyFigures(spec, lost_stats, lost)) {
    ExpectValidSvg(f);
    EXPECT_THAT(f.svg, ::testing::HasSubstr("no data yet")) << f.name;
  }
}

// A single departure: no standard deviations, so no sd series; still valid figures.
TEST(StudyFiguresTest, OneDepartureHasNoSpread) {
  const StudySpec spec = MakeSpec(1);
  std::vector<StudySample> samples;
  for (int f = 0; f < 3; ++f)
    samples.push_back(MakeSample(0, f, {100.0 + f, 101.0 + f, 103.0 + f}));
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);
  const std::vector<StudyFigure> figures = MakeStudyFigures(spec, stats, samples);
  for (const StudyFigure& f : figures) ExpectValidSvg(f);
  EXPECT_EQ(CountOf(Named(figures, "vt_vs_factor").svg, "<circle"), 3);
  // Only the mean-GCI series: sd needs two departures.
  EXPECT_EQ(CountOf(Named(figures, "nondim_sd_vs_factor").svg, "<circle"), 3);
  EXPECT_EQ(CountOf(Named(figures, "gci_vs_vt").svg, "<circle"), 1);
}

TEST(StudyFiguresTest, ResultsCsvHasEveryGrid) {
  const StudySpec spec = MakeSpec(3);
  std::vector<StudySample> samples = KnownSamples();
  std::reverse(samples.begin(), samples.end());  // rows come sorted anyway
  const CsvTable t = ParseCsv(StudyResultsCsv(spec, samples));
  auto c = Columns(t);
  EXPECT_EQ(t[0], (std::vector<std::string>{"departure", "departure_utc", "factor", "grid", "dn_nm",
                                            "reachable", "voyage_hours", "arcs", "solve_ms", "stop",
                                            "error"}));
  ASSERT_EQ(t.size(), 1u + 8 * 3 + 1);  // 8 samples of 3 grids and one failed sample
  EXPECT_EQ(t[1][c["departure"]], "0");
  EXPECT_EQ(t[1][c["departure_utc"]], "1985-01-01T00:00Z");
  EXPECT_EQ(t[1][c["factor"]], "0.9");
  EXPECT_EQ(t[1][c["grid"]], "0");
  EXPECT_EQ(t[1][c["dn_nm"]], "1.000");
  EXPECT_EQ(t[1][c["reachable"]], "1");
  EXPECT_NEAR(ToDouble(t[1][c["voyage_hours"]]), 0.9705 * 220, 5e-5);  // 1.1 x 200
  EXPECT_EQ(t[1][c["arcs"]], "1234");
  EXPECT_EQ(t[1][c["solve_ms"]], "12.3");
  EXPECT_EQ(t[1][c["stop"]], "none");
  // Departure 0, P = 1.0, coarsest grid: no route, an empty time.
  EXPECT_EQ(t[6][c["factor"]], "1");
  EXPECT_EQ(t[6][c["grid"]], "2");
  EXPECT_EQ(t[6][c["reachable"]], "0");
  EXPECT_EQ(t[6][c["voyage_hours"]], "");
  // The failed sample: one row, the error with its comma and quotes intact.
  const auto& last = t.back();
  EXPECT_EQ(last[c["departure"]], "2");
  EXPECT_EQ(last[c["departure_utc"]], "1985-01-01T12:00Z");
  EXPECT_EQ(last[c["factor"]], "1.1");
  EXPECT_EQ(last[c["grid"]], "");
  EXPECT_EQ(last[c["error"]], "weather ends at \"2000-07-31\", extend it");
}

TEST(StudyFiguresTest, DeparturesAndFactorsCsv) {
  const StudySpec spec = MakeSpec(3);
  const std::vector<StudySample> samples = KnownSamples();
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);

  const CsvTable d = ParseCsv(StudyDeparturesCsv(stats));
  auto c = Columns(d);
  ASSERT_EQ(d.size(), 4u);
  for (const char* name : {"nondim_0.9", "nondim_1", "nondim_1.1", "gci_fine", "convergence"}) {
    EXPECT_EQ(c.count(name), 1u) << name;
  }
  EXPECT_EQ(d[1][c["convergence"]], "no_route");
  EXPECT_EQ(d[1][c["gci_fine"]], "");
  EXPECT_EQ(d[1][c["reachable_grids"]], "2");
  EXPECT_EQ(d[2][c["convergence"]], "monotone");
  EXPECT_NEAR(ToDouble(d[2][c["gci_fine"]]), 0.001031, 5e-7);
  EXPECT_NEAR(ToDouble(d[2][c["extrapolated_hours"]]), 0.971300 * 220, 5e-7 * 220);
  EXPECT_NEAR(ToDouble(d[2][c["nondim_0.9"]]), 1.1, 5e-7);
  EXPECT_EQ(d[3][c["nondim_1.1"]], "");  // failed
  for (size_t r = 1; r < d.size(); ++r) {
    EXPECT_NEAR(ToDouble(d[r][c["reference_hours"]]), stats.departures[r - 1].reference_hours,
                5e-5);
  }

  const CsvTable f = ParseCsv(StudyFactorsCsv(stats));
  c = Columns(f);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[3][c["failed"]], "1");
  EXPECT_EQ(f[3][c["n"]], "2");
  EXPECT_EQ(f[2][c["gci_n"]], "2");
  EXPECT_NEAR(ToDouble(f[2][c["mean_gci_fine"]]), 0.001031, 5e-7);
  // Mean error at P = 1.0: 0.001031 x 0.9705 x (220 + 240) / 2 = 0.2301 h.
  EXPECT_NEAR(ToDouble(f[2][c["mean_error_hours"]]), 0.001031 * 0.9705 * 230, 5e-7 * 224);

  const CsvTable s = ParseCsv(StudySummaryCsv(stats));
  std::map<std::string, std::string> kv;
  for (size_t r = 1; r < s.size(); ++r) kv[s[r][0]] = s[r][1];
  EXPECT_EQ(kv["reference_factor"], "1");
  EXPECT_EQ(kv["departures"], "3");
  EXPECT_EQ(kv["departures_with_gci"], "2");
  EXPECT_EQ(kv["convergence_monotone"], "2");
  EXPECT_EQ(kv["convergence_no_route"], "1");
  EXPECT_EQ(kv["samples_expected"], "9");
  EXPECT_EQ(kv["samples_failed"], "1");
  EXPECT_NEAR(ToDouble(kv["median_gci_fine"]), 0.001031, 5e-7);
}

TEST(StudyFiguresTest, NiceTicks) {
  // 0.5..1.5 in about 6 steps: raw step 1/6 -> 0.2, from 0.4 to 1.6.
  std::vector<double> t = NiceTicks(0.5, 1.5, 6);
  ASSERT_EQ(t.size(), 7u);
  EXPECT_NEAR(t.front(), 0.4, 1e-12);
  EXPECT_NEAR(t.back(), 1.6, 1e-12);
  // 266.4..274.9 in about 5: raw 1.7 -> 2, from 266 to 276.
  t = NiceTicks(266.4, 274.9, 5);
  EXPECT_NEAR(t.front(), 266, 1e-9);
  EXPECT_NEAR(t.back(), 276, 1e-9);
  EXPECT_NEAR(t[1] - t[0], 2, 1e-9);
  // 0..0.3 in about 6: raw 0.05 -> 0.05.
  t = NiceTicks(0, 0.3, 6);
  EXPECT_NEAR(t[1] - t[0], 0.05, 1e-12);
  EXPECT_EQ(t.front(), 0.0);
  // 0..11 in about 5: raw 2.2 -> 2.5.
  t = NiceTicks(0, 11, 5);
  EXPECT_NEAR(t[1] - t[0], 2.5, 1e-12);
  EXPECT_NEAR(t.back(), 12.5, 1e-12);
  // A single value is widened around itself.
  for (const double v : {0.0, 213.51, -4.0}) {
    t = NiceTicks(v, v, 5);
    ASSERT_GE(t.size(), 2u);
    EXPECT_LT(t.front(), v);
    EXPECT_GT(t.back(), v);
  }
}

}  // namespace
}  // namespace wxroute
