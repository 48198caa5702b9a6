#include "core/study/study_figures.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/common/svg.h"
#include "core/common/time_utc.h"
#include "core/study/study_ensemble.h"

namespace wxroute {
namespace {

// ---- CSV ----

// A number with fixed decimals, or an empty field when it is undefined.
std::string Num(double v, int decimals) {
  if (!std::isfinite(v)) return "";
  std::string s = absl::StrFormat("%.*f", decimals, v);
  if (s.size() > 1 && s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) {
    s.erase(0, 1);  // "-0.0000" would read as a sign where there is none
  }
  return s;
}

std::string Field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string Row(const std::vector<std::string>& fields) {
  std::string line;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) line += ',';
    line += Field(fields[i]);
  }
  return line + "\n";
}

std::string FactorText(double factor) { return absl::StrFormat("%.6g", factor); }
std::string Hours(double v) { return Num(v, 4); }
std::string Fraction(double v) { return Num(v, 6); }
std::string Percent(double v) { return Num(100.0 * v, 4); }
std::string Count(int64_t n) { return absl::StrFormat("%d", n); }
std::string CaseName(ConvergenceCase c) { return std::string(ConvergenceCaseName(c)); }

// ---- Plot: axes, ticks and the mapping from data to pixels ----

int TickDecimals(double step) {
  if (!(step > 0)) return 0;
  const double exponent = std::floor(std::log10(step) + 1e-9);
  const double mantissa = step / std::pow(10.0, exponent);
  int decimals = std::max(0, static_cast<int>(-exponent));
  if (std::fabs(mantissa - 2.5) < 1e-6 && exponent <= 0) ++decimals;
  return decimals;
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Include(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool Empty() const { return !(lo <= hi); }
};

struct LegendEntry {
  std::string colour;
  std::string label;
  bool band = false;    // a faint filled swatch instead of a line
  bool dashed = false;  // a dashed line
  bool marker = false;  // a filled square swatch (a series of markers without a line)
};

class Plot {
 public:
  Plot(const FigureOptions& options, std::string title, std::string subtitle, std::string x_label,
       std::string y_label)
      : svg_(options.width, options.height),
        width_(options.width),
        height_(options.height),
        title_(std::move(title)),
        subtitle_(std::move(subtitle)),
        x_label_(std::move(x_label)),
        y_label_(std::move(y_label)) {
    // The subtitle is "; "-separated facts, wrapped to the width (about 6.6 px a character).
    const size_t max_chars =
        static_cast<size_t>(std::max(20.0, (width_ - 2 * kTextLeft) / kSmallCharWidth));
    size_t start = 0;
    std::string line;
    while (start <= subtitle_.size() && !subtitle_.empty()) {
      size_t end = subtitle_.find("; ", start);
      if (end == std::string::npos) end = subtitle_.size();
      const std::string piece = subtitle_.substr(start, end - start);
      if (!line.empty() && line.size() + 2 + piece.size() > max_chars) {
        subtitle_lines_.push_back(line);
        line.clear();
      }
      line += (line.empty() ? "" : "; ") + piece;
      start = end + 2;
    }
    if (!line.empty()) subtitle_lines_.push_back(line);
    left_ = 84;
    right_ = width_ - 24;
    top_ = 44 + 16 * static_cast<double>(subtitle_lines_.size()) + 8;
    bottom_ = height_ - 58;
  }

  Range& x() { return x_; }
  Range& y() { return y_; }
  bool HasData() const { return !x_.Empty() && !y_.Empty(); }

  // Fixes the axes on the ranges included so far and draws the frame, grid and labels.
  void DrawAxes() {
    x_ticks_ = NiceTicks(x_.lo, x_.hi, 6);
    y_ticks_ = NiceTicks(y_.lo, y_.hi, 6);
    x_.lo = x_ticks_.front();
    x_.hi = x_ticks_.back();
    y_.lo = y_ticks_.front();
    y_.hi = y_ticks_.back();
    DrawTitles();
    const int xd = TickDecimals(x_ticks_.size() > 1 ? x_ticks_[1] - x_ticks_[0] : 0);
    const int yd = TickDecimals(y_ticks_.size() > 1 ? y_ticks_[1] - y_ticks_[0] : 0);
    for (const double t : x_ticks_) {
      const double px = X(t);
      svg_.Line(px, top_, px, bottom_, "#e4e4e4", 1);
      svg_.Line(px, bottom_, px, bottom_ + 5, "#444", 1);
      svg_.Text(px, bottom_ + 19, Num(t, xd), 12, "middle", "#333");
    }
    for (const double t : y_ticks_) {
      const double py = Y(t);
      svg_.Line(left_, py, right_, py, "#e4e4e4", 1);
      svg_.Line(left_ - 5, py, left_, py, "#444", 1);
      svg_.Text(left_ - 8, py + 4, Num(t, yd), 12, "end", "#333");
    }
    svg_.Rect(left_, top_, right_ - left_, bottom_ - top_, "#444", 1);
    svg_.Text(0.5 * (left_ + right_), height_ - 16, x_label_, 13, "middle", "#222");
    svg_.RotatedText(20, 0.5 * (top_ + bottom_), -90, y_label_, 13, "middle", "#222");
  }

  // Data to pixels; only called with finite values inside the fixed ranges.
  double X(double v) const { return left_ + (v - x_.lo) / (x_.hi - x_.lo) * (right_ - left_); }
  double Y(double v) const { return bottom_ - (v - y_.lo) / (y_.hi - y_.lo) * (bottom_ - top_); }

  void Marker(double x, double y, const std::string& colour, bool filled = true) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    Occupy(X(x), Y(y));
    svg_.Circle(X(x), Y(y), 4, colour, 1.5, filled ? colour : "white");
  }

  // A vertical error bar from y_lo to y_hi at x, with caps.
  void ErrorBar(double x, double y_lo, double y_hi, const std::string& colour) {
    if (!std::isfinite(x) || !std::isfinite(y_lo) || !std::isfinite(y_hi)) return;
    const double px = X(x);
    for (int i = 0; i <= 4; ++i) Occupy(px, Y(y_lo + (y_hi - y_lo) * static_cast<double>(i) / 4));
    svg_.Line(px, Y(y_lo), px, Y(y_hi), colour, 1.2);
    svg_.Line(px - 4, Y(y_lo), px + 4, Y(y_lo), colour, 1.2);
    svg_.Line(px - 4, Y(y_hi), px + 4, Y(y_hi), colour, 1.2);
  }

  void Curve(const std::vector<std::pair<double, double>>& points, const std::string& colour,
             double width, const std::string& dash = "") {
    std::vector<std::pair<double, double>> pixels;
    for (const auto& [x, y] : points) {
      if (std::isfinite(x) && std::isfinite(y)) {
        pixels.emplace_back(X(x), Y(y));
        Occupy(X(x), Y(y));
      }
    }
    if (pixels.size() >= 2) svg_.Polyline(pixels, colour, width, dash);
  }

  // A faint band between lower and upper curves sharing the x values.
  void Band(const std::vector<double>& xs, const std::vector<double>& lower,
            const std::vector<double>& upper, const std::string& colour) {
    std::vector<std::pair<double, double>> pixels;
    for (size_t i = 0; i < xs.size(); ++i) pixels.emplace_back(X(xs[i]), Y(lower[i]));
    for (size_t i = xs.size(); i-- > 0;) pixels.emplace_back(X(xs[i]), Y(upper[i]));
    for (const auto& [px, py] : pixels) Occupy(px, py);
    if (pixels.size() >= 4) svg_.Polygon(pixels, colour, 0.15);
  }

  void HorizontalLine(double y, const std::string& colour, const std::string& dash) {
    if (!std::isfinite(y)) return;
    svg_.Line(left_, Y(y), right_, Y(y), colour, 1, dash);
  }

  void Diamond(double x, double y, const std::string& colour) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    const double px = X(x), py = Y(y), r = 6;
    Occupy(px, py);
    svg_.Polygon({{px, py - r}, {px + r, py}, {px, py + r}, {px - r, py}}, "white", 1.0, colour,
                 1.5);
  }

  // A legend box in the corner of the plot area that covers the fewest drawn points (top right
  // first on a tie). Call after drawing the data.
  void Legend(const std::vector<LegendEntry>& entries) {
    if (entries.empty()) return;
    size_t longest = 0;
    for (const LegendEntry& e : entries) longest = std::max(longest, e.label.size());
    const double w = 44 + kSmallCharWidth * static_cast<double>(longest);
    const double h = 8 + 18 * static_cast<double>(entries.size());
    const std::pair<double, double> corners[] = {{right_ - w - 8, top_ + 8},
                                                 {left_ + 8, top_ + 8},
                                                 {right_ - w - 8, bottom_ - h - 8},
                                                 {left_ + 8, bottom_ - h - 8}};
    double x0 = corners[0].first, y0 = corners[0].second;
    size_t fewest = std::numeric_limits<size_t>::max();
    for (const auto& [cx, cy] : corners) {
      size_t covered = 0;
      for (const auto& [px, py] : occupied_) {
        if (px >= cx - 6 && px <= cx + w + 6 && py >= cy - 6 && py <= cy + h + 6) ++covered;
      }
      if (covered < fewest) {
        fewest = covered;
        x0 = cx;
        y0 = cy;
      }
    }
    svg_.Polygon({{x0, y0}, {x0 + w, y0}, {x0 + w, y0 + h}, {x0, y0 + h}}, "white", 0.85, "#999",
                 1);
    for (size_t i = 0; i < entries.size(); ++i) {
      const LegendEntry& e = entries[i];
      const double cy = y0 + 13 + 18 * static_cast<double>(i);
      if (e.band) {
        svg_.Polygon({{x0 + 8, cy - 5}, {x0 + 32, cy - 5}, {x0 + 32, cy + 5}, {x0 + 8, cy + 5}},
                     e.colour, 0.15);
      } else if (e.marker) {
        svg_.Rect(x0 + 16, cy - 4, 8, 8, e.colour, 1, e.colour);
      } else {
        svg_.Line(x0 + 8, cy, x0 + 32, cy, e.colour, 2.5, e.dashed ? "6,4" : "");
      }
      svg_.Text(x0 + 38, cy + 4, e.label, 12, "start", "#222");
    }
  }

  // The whole figure when there is nothing to draw yet.
  std::string NoData() {
    DrawTitles();
    svg_.Rect(left_, top_, right_ - left_, bottom_ - top_, "#bbb", 1);
    svg_.Text(0.5 * (left_ + right_), 0.5 * (top_ + bottom_), "no data yet", 18, "middle", "#777");
    return svg_.str();
  }

  std::string str() const { return svg_.str(); }

 private:
  void DrawTitles() {
    svg_.Text(kTextLeft, 26, title_, 16, "start", "#111");
    for (size_t i = 0; i < subtitle_lines_.size(); ++i) {
      svg_.Text(kTextLeft, 46 + 16 * static_cast<double>(i), subtitle_lines_[i], 12, "start",
                "#555");
    }
  }

  void Occupy(double px, double py) { occupied_.emplace_back(px, py); }

  static constexpr double kTextLeft = 16;
  static constexpr double kSmallCharWidth = 6.6;  // at 12 px sans-serif, on average

  Svg svg_;
  double width_, height_;
  double left_, right_, top_, bottom_;
  std::string title_, subtitle_, x_label_, y_label_;
  Range x_, y_;
  std::vector<double> x_ticks_, y_ticks_;
  std::vector<std::string> subtitle_lines_;
  std::vector<std::pair<double, double>> occupied_;  // pixels drawn on, for the legend
};

std::string Subtitle(const StudySpec& spec, const StudyStatistics& stats) {
  std::string s =
      absl::StrFormat("%.2f,%.2f to %.2f,%.2f; %s; %s", spec.start.lat_deg, spec.start.lon_deg,
                      spec.finish.lat_deg, spec.finish.lon_deg, spec.weather, spec.polar);
  if (!spec.ladder_nm.empty()) s += absl::StrFormat("; d_n %g nm", spec.ladder_nm.front());
  s += absl::StrFormat("; %d of %d departures", static_cast<int64_t>(stats.departures.size()),
                       stats.summary.departures);
  return s;
}

std::string ReferenceText(const StudyStatistics& stats) {
  return absl::StrFormat("P = %s", std::isfinite(stats.reference_factor)
                                       ? FactorText(stats.reference_factor)
                                       : std::string("1"));
}

// Svg::Colour(0) and (1), and a neutral grey.
constexpr const char* kBlue = "#1f77b4";
constexpr const char* kOrange = "#ff7f0e";
constexpr const char* kGrey = "#7f7f7f";

// ---- The figures ----

StudyFigure VtVsFactor(const StudySpec& spec, const StudyStatistics& stats,
                       const FigureOptions& options) {
  StudyFigure fig;
  fig.name = "vt_vs_factor";
  fig.title = "Voyage time against performance factor";
  fig.csv = Row({"factor", "n", "mean_hours", "sd_hours", "min_hours", "max_hours"});
  Plot plot(options, fig.title + " (mean ± 1 sd, min to max)", Subtitle(spec, stats),
            "performance factor P", "voyage time V_t (h)");
  std::vector<double> xs, lo, hi;
  for (const FactorStatistics& f : stats.factors) {
    fig.csv += Row({FactorText(f.factor), Count(f.n), Hours(f.mean_hours), Hours(f.sd_hours),
                    Hours(f.min_hours), Hours(f.max_hours)});
    if (f.n < 1 || !std::isfinite(f.mean_hours)) continue;
    plot.x().Include(f.factor);
    plot.y().Include(f.min_hours);
    plot.y().Include(f.max_hours);
    if (std::isfinite(f.sd_hours)) {
      plot.y().Include(f.mean_hours - f.sd_hours);
      plot.y().Include(f.mean_hours + f.sd_hours);
    }
    xs.push_back(f.factor);
    lo.push_back(f.min_hours);
    hi.push_back(f.max_hours);
  }
  if (!plot.HasData()) {
    fig.svg = plot.NoData();
    return fig;
  }
  plot.DrawAxes();
  plot.Band(xs, lo, hi, kBlue);
  if (xs.size() == 1) plot.ErrorBar(xs[0], lo[0], hi[0], "#b9d3ea");  // a band of one factor
  std::vector<std::pair<double, double>> means;
  for (const FactorStatistics& f : stats.factors) {
    if (f.n < 1 || !std::isfinite(f.mean_hours)) continue;
    means.emplace_back(f.factor, f.mean_hours);
    if (std::isfinite(f.sd_hours)) {
      plot.ErrorBar(f.factor, f.mean_hours - f.sd_hours, f.mean_hours + f.sd_hours, kBlue);
    }
  }
  plot.Curve(means, kBlue, 1.5);
  for (const auto& [x, y] : means) plot.Marker(x, y, kBlue);
  plot.Legend({{kBlue, "mean ± 1 sd"}, {kBlue, "min to max", true}});
  fig.svg = plot.str();
  return fig;
}

StudyFigure NondimVsFactor(const StudySpec& spec, const StudyStatistics& stats,
                           const FigureOptions& options) {
  StudyFigure fig;
  fig.name = "nondim_vs_factor";
  fig.title = "Non-dimensional voyage time against performance factor";
  fig.csv = Row({"factor", "nondim_n", "nondim_mean", "nondim_sd"});
  const std::string ref = ReferenceText(stats);
  Plot plot(options, fig.title + " (mean ± 1 sd)", Subtitle(spec, stats), "performance factor P",
            "V_t(P) / V_t(" + ref + ") (-)");
  std::vector<std::pair<double, double>> means;
  for (const FactorStatistics& f : stats.factors) {
    fig.csv += Row(
        {FactorText(f.factor), Count(f.nondim_n), Fraction(f.nondim_mean), Fraction(f.nondim_sd)});
    if (f.nondim_n < 1 || !std::isfinite(f.nondim_mean)) continue;
    plot.x().Include(f.factor);
    plot.y().Include(f.nondim_mean);
    if (std::isfinite(f.nondim_sd)) {
      plot.y().Include(f.nondim_mean - f.nondim_sd);
      plot.y().Include(f.nondim_mean + f.nondim_sd);
    }
    means.emplace_back(f.factor, f.nondim_mean);
  }
  if (!plot.HasData()) {
    fig.svg = plot.NoData();
    return fig;
  }
  plot.y().Include(1.0);
  plot.DrawAxes();
  plot.HorizontalLine(1.0, kGrey, "4,4");
  for (const FactorStatistics& f : stats.factors) {
    if (f.nondim_n < 1 || !std::isfinite(f.nondim_mean) || !std::isfinite(f.nondim_sd)) continue;
    plot.ErrorBar(f.factor, f.nondim_mean - f.nondim_sd, f.nondim_mean + f.nondim_sd, kBlue);
  }
  plot.Curve(means, kBlue, 1.5);
  for (const auto& [x, y] : means) plot.Marker(x, y, kBlue);
  fig.svg = plot.str();
  return fig;
}

StudyFigure NondimSdVsFactor(const StudySpec& spec, const StudyStatistics& stats,
                             const FigureOptions& options) {
  StudyFigure fig;
  fig.name = "nondim_sd_vs_factor";
  fig.title = "Standard deviation of non-dimensional time, and numerical error";
  fig.csv = Row({"factor", "nondim_n", "nondim_sd_percent", "gci_n", "mean_gci_fine_percent"});
  Plot plot(options, fig.title, Subtitle(spec, stats), "performance factor P",
            "standard deviation or GCI_fine (% of V_t)");
  std::vector<std::pair<double, double>> sd, gci;
  for (const FactorStatistics& f : stats.factors) {
    fig.csv += Row({FactorText(f.factor), Count(f.nondim_n), Percent(f.nondim_sd), Count(f.gci_n),
                    Percent(f.mean_gci_fine)});
    if (std::isfinite(f.nondim_sd)) sd.emplace_back(f.factor, 100.0 * f.nondim_sd);
    if (std::isfinite(f.mean_gci_fine)) gci.emplace_back(f.factor, 100.0 * f.mean_gci_fine);
  }
  for (const auto& series : {sd, gci}) {
    for (const auto& [x, y] : series) {
      plot.x().Include(x);
      plot.y().Include(y);
    }
  }
  if (!plot.HasData()) {
    fig.svg = plot.NoData();
    return fig;
  }
  plot.y().Include(0.0);
  plot.DrawAxes();
  plot.Curve(sd, kBlue, 1.5);
  plot.Curve(gci, kOrange, 1.5, "6,4");
  for (const auto& [x, y] : sd) plot.Marker(x, y, kBlue);
  for (const auto& [x, y] : gci) plot.Marker(x, y, kOrange, false);
  plot.Legend({{kBlue, "sd of V_t(P) / V_t(" + ReferenceText(stats) + ")"},
               {kOrange, "mean GCI_fine (numerical error)", false, true}});
  fig.svg = plot.str();
  return fig;
}

StudyFigure GciVsVt(const StudySpec& spec, const StudyStatistics& stats,
                    const FigureOptions& options) {
  StudyFigure fig;
  fig.name = "gci_vs_vt";
  fig.title = "Numerical error against voyage time, one point per departure";
  fig.csv = Row({"departure", "departure_utc", "vt_hours", "gci_fine_percent", "error_hours",
                 "convergence", "order"});
  Plot plot(options, fig.title + " (" + ReferenceText(stats) + ")", Subtitle(spec, stats),
            "voyage time V_t (h)", "GCI_fine (% of V_t)");
  // Colour by convergence case, with a legend of the cases present.
  std::array<bool, kConvergenceCaseCount> present = {};
  for (const DepartureStatistics& d : stats.departures) {
    if (!std::isfinite(d.gci_fine) || !std::isfinite(d.reference_hours)) continue;
    fig.csv +=
        Row({Count(d.index), FormatUtcHours(d.departure_hours), Hours(d.reference_hours),
             Percent(d.gci_fine), Hours(d.error_hours), CaseName(d.convergence), Num(d.order, 6)});
    plot.x().Include(d.reference_hours);
    plot.y().Include(100.0 * d.gci_fine);
    present[static_cast<size_t>(d.convergence)] = true;
  }
  if (!plot.HasData()) {
    fig.svg = plot.NoData();
    return fig;
  }
  plot.y().Include(0.0);
  plot.DrawAxes();
  std::vector<LegendEntry> legend;
  for (size_t c = 0; c < present.size(); ++c) {
    if (present[c]) {
      legend.push_back(
          {Svg::Colour(c), CaseName(static_cast<ConvergenceCase>(c)), false, false, true});
    }
  }
  for (const DepartureStatistics& d : stats.departures) {
    if (!std::isfinite(d.gci_fine) || !std::isfinite(d.reference_hours)) continue;
    plot.Marker(d.reference_hours, 100.0 * d.gci_fine,
                Svg::Colour(static_cast<size_t>(d.convergence)));
  }
  plot.Legend(legend);
  fig.svg = plot.str();
  return fig;
}

const StudySample* FindSample(const std::vector<StudySample>& samples, int64_t departure,
                              int32_t factor) {
  for (const StudySample& s : samples) {
    if (s.departure == departure && s.factor == factor && s.error.empty()) return &s;
  }
  return nullptr;
}

int ReachableGrids(const StudySample& s) {
  int n = 0;
  for (const StudyGridResult& g : s.grids) {
    if (g.reachable && std::isfinite(g.voyage_hours)) ++n;
  }
  return n;
}

// The sample the figure shows: the reference factor's at the asked departure, else its first
// departure with at least 3 grids reached.
const StudySample* VtVsDnSample(const StudyStatistics& stats,
                                const std::vector<StudySample>& samples,
                                const FigureOptions& options) {
  const int32_t ref = stats.reference_factor_index;
  if (options.departure.has_value()) return FindSample(samples, *options.departure, ref);
  for (const DepartureStatistics& d : stats.departures) {  // by increasing index
    const StudySample* s = FindSample(samples, d.index, ref);
    if (s != nullptr && ReachableGrids(*s) >= 3) return s;
  }
  return nullptr;
}

// A sample's error bar as the figure draws it.
struct SampleBarView {
  double half_width = kGciUndefined, extrapolated = kGciUndefined, order = kGciUndefined;
  std::string verdict = "no GCI";
  std::optional<LeastSquaresFit> lsq_fit;  // the least-squares fit that gave the bar
  bool least_squares = false;              // the bar is a least-squares one
};

// A least-squares study draws its own bar and the fit that gave it; a GCI study its GCI and
// Richardson extrapolation.
SampleBarView ViewSampleBar(const StudySpec& spec, const StudySample& sample,
                            const StudyGridResult* finest) {
  SampleBarView view;
  const StatusOr<GciAnalysis> analysis = SampleGci(sample);
  const StatusOr<ErrorBar> bar = SampleErrorBar(sample, StudyEstimator(spec));
  view.least_squares = bar.ok() && bar->least_squares;
  if (bar.ok() && bar->estimator == ErrorEstimator::kLeastSquares && bar->least_squares) {
    const LeastSquaresUncertainty& l = *bar->least_squares;
    view.verdict = absl::StrFormat("least squares over %d grids: ", bar->grids.size());
    if (l.bound_available && finest != nullptr && finest->reachable) {
      view.half_width = l.uncertainty;
      view.extrapolated = l.phi0;
      for (const LeastSquaresFit& f : l.fits) {
        if (f.kind == l.fit && f.weighted == l.weighted) view.lsq_fit = f;
      }
      view.verdict += absl::StrFormat("%s fit%s, U %.3f %% of V_1, safety factor %.3g",
                                      ErrorFitName(l.fit), l.weighted ? " (weighted)" : "",
                                      100.0 * l.relative_uncertainty, l.safety_factor);
      if (std::isfinite(l.order)) view.verdict += absl::StrFormat(", order %.2f", l.order);
    } else {
      view.verdict += "no bound";
    }
  } else if (analysis.ok()) {
    view.verdict = CaseName(analysis->convergence);
    if (finest != nullptr && finest->reachable && std::isfinite(analysis->gci_fine)) {
      view.half_width = analysis->gci_fine * finest->voyage_hours;
      view.verdict += absl::StrFormat(", GCI_fine %.3f %%", 100.0 * analysis->gci_fine);
    }
    if (std::isfinite(analysis->extrapolated) && std::isfinite(analysis->order)) {
      view.extrapolated = analysis->extrapolated;
      view.order = analysis->order;
      view.verdict += absl::StrFormat(", order %.2f", view.order);
    }
  }
  return view;
}

// The least-squares fit that gave the bar, or the Richardson fit V(h) = V_ext + (V_1 - V_ext)
// (h / h_1)^p through the two finest grids, from d_n = 0 to the coarsest grid.
std::vector<std::pair<double, double>> VtFitCurve(
    const SampleBarView& view, const StudyGridResult* finest,
    const std::vector<std::pair<double, double>>& points, Plot* plot) {
  std::vector<std::pair<double, double>> fit;
  if (!(std::isfinite(view.extrapolated) && finest != nullptr && finest->dn_nm > 0 &&
        (view.lsq_fit || std::isfinite(view.order)))) {
    return fit;
  }
  double h_max = 0;
  for (const auto& [h, v] : points) h_max = std::max(h_max, h);
  constexpr int kSteps = 60;
  for (int i = 0; i <= kSteps; ++i) {
    const double h = h_max * static_cast<double>(i) / kSteps;
    const double v = view.lsq_fit ? view.lsq_fit->At(h)
                                  : view.extrapolated + (finest->voyage_hours - view.extrapolated) *
                                                            std::pow(h / finest->dn_nm, view.order);
    if (!std::isfinite(v)) continue;
    fit.emplace_back(h, v);
    plot->y().Include(v);
  }
  return fit;
}

// The grids' points, the fit and the bar drawn on the plot, whose data ranges are set.
void DrawVtVsDn(const SampleBarView& view, const StudyGridResult* finest,
                const std::vector<std::pair<double, double>>& points, Plot* plot) {
  const double half_width = view.half_width, extrapolated = view.extrapolated;
  plot->x().Include(0.0);
  plot->y().Include(extrapolated);
  if (std::isfinite(half_width)) {
    plot->y().Include(finest->voyage_hours - half_width);
    plot->y().Include(finest->voyage_hours + half_width);
  }
  const std::vector<std::pair<double, double>> fit = VtFitCurve(view, finest, points, plot);
  plot->DrawAxes();
  std::vector<LegendEntry> legend = {{kBlue, "solved grids", false, false, true}};
  if (std::isfinite(extrapolated)) {
    plot->Curve(fit, kOrange, 1.5, "6,4");
    plot->Diamond(0.0, extrapolated, kOrange);
    legend.push_back(
        {kOrange,
         absl::StrFormat(
             "%s %.2f h",
             view.lsq_fit ? absl::StrCat("least-squares fit (",
                                         std::string(ErrorFitName(view.lsq_fit->kind)), "), phi_0")
                          : std::string("Richardson extrapolation"),
             extrapolated),
         false, true});
  }
  if (std::isfinite(half_width)) {
    plot->ErrorBar(finest->dn_nm, finest->voyage_hours - half_width,
                   finest->voyage_hours + half_width, kBlue);
    legend.push_back({kBlue, view.lsq_fit || view.least_squares
                                 ? absl::StrFormat("± U = %.2f h", half_width)
                                 : absl::StrFormat("± GCI_fine V_1 = %.2f h", half_width)});
  }
  for (const auto& [x, y] : points) plot->Marker(x, y, kBlue);
  plot->Legend(legend);
}

StudyFigure VtVsDn(const StudySpec& spec, const StudyStatistics& stats,
                   const std::vector<StudySample>& samples, const FigureOptions& options) {
  StudyFigure fig;
  fig.name = "vt_vs_dn";
  fig.title = "Voyage time against grid spacing";
  fig.csv = Row({"departure", "departure_utc", "kind", "grid", "dn_nm", "reachable", "voyage_hours",
                 "half_width_hours"});
  const StudySample* sample = VtVsDnSample(stats, samples, options);
  std::string subtitle = Subtitle(spec, stats);
  if (sample == nullptr) {
    Plot plot(options, fig.title, subtitle, "grid spacing d_n (nm)", "voyage time V_t (h)");
    fig.svg = plot.NoData();
    return fig;
  }
  const std::string departure_utc =
      FormatUtcHours(DepartureHours(spec.schedule, sample->departure));
  const StudyGridResult* finest = FinestGrid(*sample);
  const SampleBarView view = ViewSampleBar(spec, *sample, finest);
  Plot plot(options,
            absl::StrFormat("%s: departure %d (%s), %s", fig.title, sample->departure,
                            departure_utc, ReferenceText(stats)),
            subtitle + "; " + view.verdict, "grid spacing d_n (nm)", "voyage time V_t (h)");
  const std::string dep = Count(sample->departure);
  std::vector<std::pair<double, double>> points;
  for (size_t i = 0; i < sample->grids.size(); ++i) {
    const StudyGridResult& g = sample->grids[i];
    const bool ok = g.reachable && std::isfinite(g.voyage_hours);
    const bool is_finest = &g == finest;
    fig.csv += Row({dep, departure_utc, "grid", Count(static_cast<int64_t>(i)), Num(g.dn_nm, 3),
                    ok ? "1" : "0", ok ? Hours(g.voyage_hours) : "",
                    is_finest ? Hours(view.half_width) : ""});
    if (!ok || !std::isfinite(g.dn_nm)) continue;
    points.emplace_back(g.dn_nm, g.voyage_hours);
    plot.x().Include(g.dn_nm);
    plot.y().Include(g.voyage_hours);
  }
  if (std::isfinite(view.extrapolated)) {
    fig.csv += Row(
        {dep, departure_utc, "extrapolated", "", Num(0.0, 3), "", Hours(view.extrapolated), ""});
  }
  if (!plot.HasData()) {
    fig.svg = plot.NoData();
    return fig;
  }
  DrawVtVsDn(view, finest, points, &plot);
  fig.svg = plot.str();
  return fig;
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (lo > hi) std::swap(lo, hi);
  if (hi - lo <= 1e-12 * std::max(1.0, std::fabs(lo))) {
    const double pad = lo != 0 ? 0.05 * std::fabs(lo) : 0.5;
    lo -= pad;
    hi += pad;
  }
  target = std::clamp(target, 1, 100);
  const double raw = (hi - lo) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10 * magnitude;
  for (const double m : {1.0, 2.0, 2.5, 5.0}) {
    if (m * magnitude >= raw * (1 - 1e-9)) {
      step = m * magnitude;
      break;
    }
  }
  const double first = std::floor(lo / step + 1e-9);
  const double last = std::ceil(hi / step - 1e-9);
  std::vector<double> ticks;
  for (double k = first; k <= last && ticks.size() < 1000; k += 1) {
    const double t = k * step;
    ticks.push_back(std::fabs(t) < 1e-9 * step ? 0.0 : t);
  }
  if (ticks.size() < 2) ticks.push_back(ticks.empty() ? lo : ticks.back() + step);
  return ticks;
}

std::vector<StudyFigure> MakeStudyFigures(const StudySpec& spec, const StudyStatistics& stats,
                                          const std::vector<StudySample>& samples,
                                          const FigureOptions& options) {
  std::vector<StudyFigure> figures;
  figures.push_back(VtVsFactor(spec, stats, options));
  figures.push_back(NondimVsFactor(spec, stats, options));
  figures.push_back(NondimSdVsFactor(spec, stats, options));
  figures.push_back(GciVsVt(spec, stats, options));
  figures.push_back(VtVsDn(spec, stats, samples, options));
  return figures;
}

std::string StudyResultsCsv(const StudySpec& spec, const std::vector<StudySample>& samples) {
  std::vector<const StudySample*> sorted;
  sorted.reserve(samples.size());
  for (const StudySample& s : samples) sorted.push_back(&s);
  std::stable_sort(sorted.begin(), sorted.end(), [](const StudySample* a, const StudySample* b) {
    return std::tuple(a->departure, a->member, a->factor) <
           std::tuple(b->departure, b->member, b->factor);
  });
  // An ensemble study's rows name the member (index and number) after the departure.
  const bool ensemble = !spec.members.empty();
  std::string csv =
      ensemble ? Row({"departure", "departure_utc", "member", "number", "factor", "grid", "dn_nm",
                      "reachable", "voyage_hours", "arcs", "solve_ms", "stop", "error"})
               : Row({"departure", "departure_utc", "factor", "grid", "dn_nm", "reachable",
                      "voyage_hours", "arcs", "solve_ms", "stop", "error"});
  for (const StudySample* s : sorted) {
    const std::string departure = Count(s->departure);
    const std::string utc = FormatUtcHours(DepartureHours(spec.schedule, s->departure));
    std::vector<std::string> head = {departure, utc};
    if (ensemble) {
      const bool known = s->member >= 0 && size_t(s->member) < spec.members.size();
      head.push_back(Count(s->member));
      head.push_back(known ? Count(spec.members[size_t(s->member)]) : std::string());
    }
    auto row = [&head](std::vector<std::string> rest) {
      std::vector<std::string> all = head;
      all.insert(all.end(), rest.begin(), rest.end());
      return Row(all);
    };
    const std::string factor =
        s->factor >= 0 && static_cast<size_t>(s->factor) < spec.factors.size()
            ? FactorText(spec.factors[static_cast<size_t>(s->factor)])
            : "";
    const std::string stop = RefineStopName(s->stop);
    if (s->grids.empty()) {
      csv += row({factor, "", "", "", "", "", "", stop, s->error});
      continue;
    }
    for (size_t i = 0; i < s->grids.size(); ++i) {
      const StudyGridResult& g = s->grids[i];
      const bool ok = g.reachable && std::isfinite(g.voyage_hours);
      csv +=
          row({factor, Count(static_cast<int64_t>(i)), Num(g.dn_nm, 3), ok ? "1" : "0",
               ok ? Hours(g.voyage_hours) : "", Count(g.arcs), Num(g.solve_ms, 1), stop, s->error});
    }
  }
  return csv;
}

std::string StudyDeparturesCsv(const StudyStatistics& stats) {
  std::vector<std::string> header = {"departure",
                                     "departure_utc",
                                     "reference_hours",
                                     "convergence",
                                     "order",
                                     "gci_fine",
                                     "extrapolated_hours",
                                     "error_hours",
                                     "reachable_grids",
                                     "estimator",
                                     "half_width_hours",
                                     "bar_fraction",
                                     "bar_extrapolated_hours",
                                     "bar_class",
                                     "no_bar",
                                     "fit",
                                     "fit_order"};
  for (const FactorStatistics& f : stats.factors)
    header.push_back("nondim_" + FactorText(f.factor));
  std::string csv = Row(header);
  for (const DepartureStatistics& d : stats.departures) {
    std::vector<std::string> row = {Count(d.index),
                                    FormatUtcHours(d.departure_hours),
                                    Hours(d.reference_hours),
                                    d.has_gci_analysis ? CaseName(d.convergence) : "",
                                    Num(d.order, 6),
                                    Fraction(d.gci_fine),
                                    Hours(d.extrapolated_hours),
                                    Hours(d.error_hours),
                                    Count(d.reachable_grids)};
    if (d.has_bar) {
      const SampleBar& b = d.bar;
      for (std::string v :
           {std::string(ErrorEstimatorName(b.estimator)), Hours(b.half_width_hours),
            Fraction(b.half_width_hours / d.reference_hours), Hours(b.extrapolated_hours),
            std::string(BarClassName(b.bar_class)), std::string(NoBarReasonName(b.no_bar)),
            b.fit == ErrorFit::kNone ? std::string() : std::string(ErrorFitName(b.fit)),
            Num(b.order, 6)}) {
        row.push_back(std::move(v));
      }
    } else {
      row.insert(row.end(), 8, std::string());
    }
    for (const double v : d.nondim) row.push_back(Fraction(v));
    csv += Row(row);
  }
  return csv;
}

std::string StudyFactorsCsv(const StudyStatistics& stats) {
  std::string csv =
      Row({"factor", "n", "unreachable", "failed", "mean_hours", "sd_hours", "min_hours",
           "max_hours", "nondim_n", "nondim_mean", "nondim_sd", "gci_n", "mean_gci_fine",
           "mean_error_hours", "bar_n", "mean_half_width_hours", "mean_half_width_fraction"});
  for (const FactorStatistics& f : stats.factors) {
    csv += Row({FactorText(f.factor), Count(f.n), Count(f.unreachable), Count(f.failed),
                Hours(f.mean_hours), Hours(f.sd_hours), Hours(f.min_hours), Hours(f.max_hours),
                Count(f.nondim_n), Fraction(f.nondim_mean), Fraction(f.nondim_sd), Count(f.gci_n),
                Fraction(f.mean_gci_fine), Hours(f.mean_error_hours), Count(f.bar_n),
                Hours(f.mean_half_width_hours), Fraction(f.mean_half_width_fraction)});
  }
  return csv;
}

std::string StudySummaryCsv(const StudyStatistics& stats) {
  const StudySummary& s = stats.summary;
  std::string csv = Row({"key", "value"});
  auto add = [&csv](const std::string& key, const std::string& value) { csv += Row({key, value}); };
  add("reference_factor",
      std::isfinite(stats.reference_factor) ? FactorText(stats.reference_factor) : std::string());
  add("reference_is_one", stats.reference_is_one ? "1" : "0");
  add("departures", Count(s.departures));
  add("departures_with_gci_analysis", Count(s.departures_with_gci_analysis));
  add("departures_with_gci", Count(s.departures_with_gci));
  add("monotone_order_above_one_share", Fraction(s.monotone_order_above_one_share));
  for (int c = 0; c < kConvergenceCaseCount; ++c) {
    add("convergence_" + CaseName(static_cast<ConvergenceCase>(c)),
        Count(s.convergence_counts[static_cast<size_t>(c)]));
  }
  add("mean_gci_fine", Fraction(s.mean_gci_fine));
  add("median_gci_fine", Fraction(s.median_gci_fine));
  add("mean_error_hours", Hours(s.mean_error_hours));
  add("departures_trusted", Count(s.departures_trusted));
  add("trusted_mean_gci_fine", Fraction(s.trusted_mean_gci_fine));
  add("trusted_median_gci_fine", Fraction(s.trusted_median_gci_fine));
  add("trusted_mean_error_hours", Hours(s.trusted_mean_error_hours));
  add("reference_reachable", Count(s.reference_reachable));
  add("mean_hours", Hours(s.mean_hours));
  add("samples_expected", Count(s.samples_expected));
  add("samples_present", Count(s.samples_present));
  add("samples_failed", Count(s.samples_failed));
  add("samples_ignored", Count(s.samples_ignored));
  // The study's own error bars (StudyEstimator): the numbers to read for a least-squares study.
  add("estimator", std::string(ErrorEstimatorName(s.estimator)));
  add("departures_with_bar_analysis", Count(s.departures_with_bar_analysis));
  add("departures_with_bar", Count(s.departures_with_bar));
  for (int c = 0; c < kBarClassCount; ++c) {
    add(std::string("bar_class_") + BarClassName(static_cast<BarClass>(c)),
        Count(s.bar_class_counts[static_cast<size_t>(c)]));
  }
  for (size_t f = 1; f < s.fit_counts.size(); ++f) {
    add("fit_" + std::string(ErrorFitName(static_cast<ErrorFit>(f))), Count(s.fit_counts[f]));
  }
  add("fit_weighted", Count(s.fit_weighted));
  add("mean_half_width_hours", Hours(s.mean_half_width_hours));
  add("median_half_width_hours", Hours(s.median_half_width_hours));
  add("mean_half_width_fraction", Fraction(s.mean_half_width_fraction));
  add("median_half_width_fraction", Fraction(s.median_half_width_fraction));
  add("departures_bar_trusted", Count(s.departures_bar_trusted));
  add("trusted_mean_half_width_fraction", Fraction(s.trusted_mean_half_width_fraction));
  add("trusted_median_half_width_fraction", Fraction(s.trusted_median_half_width_fraction));
  add("trusted_mean_half_width_hours", Hours(s.trusted_mean_half_width_hours));
  for (int r = 0; r < kNoBarReasonCount; ++r) {
    add(std::string("samples_no_bar_") + NoBarReasonName(static_cast<NoBarReason>(r)),
        Count(s.samples_no_bar[static_cast<size_t>(r)]));
  }
  return csv;
}

// ---- Departure planning (study_ensemble.h) ----

namespace {

std::string Opt(const std::optional<double>& v) { return v ? Hours(*v) : std::string(); }
std::string UtcOrEmpty(double hours) {
  return std::isfinite(hours) ? FormatUtcHours(hours) : std::string();
}

}  // namespace

std::string EnsembleRankingCsv(const EnsembleStudyStatistics& stats) {
  std::string csv = Row({"rank_p50", "rank_p90", "departure", "departure_utc", "members", "arrived",
                         "mean_hours", "sd_hours", "p10_hours", "p50_hours", "p90_hours",
                         "p50_arrival_utc", "p90_arrival_utc"});
  std::vector<size_t> order = stats.by_p50;
  for (size_t i = 0; i < stats.departures.size(); ++i) {
    if (stats.departures[i].rank_p50 == 0) order.push_back(i);
  }
  for (size_t i : order) {
    const EnsembleDepartureStatistics& d = stats.departures[i];
    const ArrivalDistribution& a = d.arrival;
    csv +=
        Row({d.rank_p50 ? Count(d.rank_p50) : "", d.rank_p90 ? Count(d.rank_p90) : "",
             Count(d.index), FormatUtcHours(d.departure_hours), Count(a.members), Count(a.arrived),
             Hours(a.mean_hours), Hours(a.sd_hours), Opt(a.p10_hours), Opt(a.p50_hours),
             Opt(a.p90_hours), UtcOrEmpty(d.p50_arrival_hours), UtcOrEmpty(d.p90_arrival_hours)});
  }
  return csv;
}

std::string EnsembleMembersCsv(const EnsembleStudyStatistics& stats) {
  std::string csv = Row({"departure", "departure_utc", "member", "number", "arrived",
                         "voyage_hours", "half_width_hours", "why"});
  for (const EnsembleDepartureStatistics& d : stats.departures) {
    for (const MemberArrival& m : d.members) {
      csv += Row({Count(d.index), FormatUtcHours(d.departure_hours), Count(m.member),
                  Count(m.number), m.arrived ? "1" : "0", m.arrived ? Hours(m.voyage_hours) : "",
                  Hours(m.half_width_hours), m.why});
    }
  }
  return csv;
}

std::string EnsembleBudgetCsv(const EnsembleStudyStatistics& stats) {
  std::string csv =
      Row({"departure", "departure_utc", "numerical_hours", "performance_hours", "weather_hours",
           "dominant", "performance_fraction", "performance_low_hours", "performance_high_hours"});
  for (const EnsembleDepartureStatistics& d : stats.departures) {
    const UncertaintyBudget& b = d.budget;
    csv += Row({Count(d.index), FormatUtcHours(d.departure_hours), Hours(b.numerical_hours),
                Hours(b.performance_hours), Hours(b.weather_hours), b.dominant,
                Fraction(b.performance_fraction), Hours(d.performance_low_hours),
                Hours(d.performance_high_hours)});
  }
  const UncertaintyBudget& b = stats.summary;
  csv += Row({"summary", "", Hours(b.numerical_hours), Hours(b.performance_hours),
              Hours(b.weather_hours), b.dominant, Fraction(b.performance_fraction), "", ""});
  return csv;
}

std::string EnsembleReportText(const EnsembleStudyStatistics& stats, int top) {
  std::string out;
  auto ranking = [&](const char* name, const std::vector<size_t>& order, bool p90) {
    absl::StrAppend(&out, absl::StrFormat("Departures by %s arrival (%d ranked of %d):\n", name,
                                          order.size(), stats.departures.size()));
    for (size_t k = 0; k < order.size() && int(k) < top; ++k) {
      const EnsembleDepartureStatistics& d = stats.departures[order[k]];
      const double voyage = p90 ? *d.arrival.p90_hours : *d.arrival.p50_hours;
      absl::StrAppend(
          &out, absl::StrFormat("  %2d. depart %s  arrive %s  (%s %.2f h, %d of %d arrived)\n",
                                int(k + 1), FormatUtcHours(d.departure_hours),
                                FormatUtcHours(p90 ? d.p90_arrival_hours : d.p50_arrival_hours),
                                name, voyage, d.arrival.arrived, d.arrival.members));
    }
  };
  ranking("P50", stats.by_p50, false);
  ranking("P90", stats.by_p90, true);
  int missing = 0;
  for (const EnsembleDepartureStatistics& d : stats.departures) {
    for (const MemberArrival& m : d.members) {
      if (!m.present || m.arrived) continue;
      if (missing++ == 0) absl::StrAppend(&out, "Members that do not arrive:\n");
      if (missing <= 50) {
        absl::StrAppend(&out, absl::StrFormat("  depart %s, member %d: %s\n",
                                              FormatUtcHours(d.departure_hours), m.number, m.why));
      }
    }
  }
  if (missing > 50) absl::StrAppend(&out, absl::StrFormat("  ... %d in all\n", missing));
  if (missing == 0) absl::StrAppend(&out, "Every member solved arrives.\n");
  absl::StrAppend(&out, "Uncertainty budget: ", stats.summary.verdict, "\n");
  return out;
}

StudyFigure EnsembleArrivalFigure(const StudySpec& spec, const EnsembleStudyStatistics& stats,
                                  const FigureOptions& options) {
  StudyFigure fig;
  fig.name = "arrival_by_departure";
  fig.title = "Arrival distribution per departure";
  fig.csv = Row({"departure", "departure_utc", "hours_from_first", "member", "number",
                 "voyage_hours", "p10_hours", "p50_hours", "p90_hours"});
  std::string subtitle = absl::StrFormat(
      "%.2f,%.2f to %.2f,%.2f; %s; %d members; P = 1; %d of %d departures", spec.start.lat_deg,
      spec.start.lon_deg, spec.finish.lat_deg, spec.finish.lon_deg, spec.weather,
      static_cast<int64_t>(stats.member_numbers.size()),
      static_cast<int64_t>(stats.departures.size()), DepartureCount(spec.schedule));
  Plot plot(options, fig.title + " (members, P10 to P90, P50)", subtitle,
            "departure (hours after the first)", "voyage time V_t (h)");
  const double first = spec.schedule.from_hours;
  for (const EnsembleDepartureStatistics& d : stats.departures) {
    const double x = d.departure_hours - first;
    for (const MemberArrival& m : d.members) {
      if (!m.present) continue;
      fig.csv +=
          Row({Count(d.index), FormatUtcHours(d.departure_hours), Hours(x), Count(m.member),
               Count(m.number), m.arrived ? Hours(m.voyage_hours) : "", Opt(d.arrival.p10_hours),
               Opt(d.arrival.p50_hours), Opt(d.arrival.p90_hours)});
      if (m.arrived) {
        plot.x().Include(x);
        plot.y().Include(m.voyage_hours);
      }
    }
  }
  if (!plot.HasData()) {
    fig.svg = plot.NoData();
    return fig;
  }
  // Room either side of the first and last departure for the markers.
  const double span = std::max(1.0, plot.x().hi - plot.x().lo);
  plot.x().Include(plot.x().lo - 0.03 * span);
  plot.x().Include(plot.x().hi + 0.03 * span);
  plot.DrawAxes();
  std::vector<std::pair<double, double>> medians;
  for (const EnsembleDepartureStatistics& d : stats.departures) {
    const double x = d.departure_hours - first;
    for (const MemberArrival& m : d.members) {
      if (m.arrived) plot.Marker(x, m.voyage_hours, kGrey, false);
    }
    if (d.arrival.p10_hours && d.arrival.p90_hours) {
      plot.ErrorBar(x, *d.arrival.p10_hours, *d.arrival.p90_hours, kBlue);
    }
    if (d.arrival.p50_hours) medians.emplace_back(x, *d.arrival.p50_hours);
  }
  plot.Curve(medians, kOrange, 1.2, "4,3");
  for (const auto& [x, y] : medians) plot.Diamond(x, y, kOrange);
  plot.Legend({{kGrey, "member", false, false, true},
               {kBlue, "P10 to P90"},
               {kOrange, "P50", false, true}});
  fig.svg = plot.str();
  return fig;
}

}  // namespace wxroute
