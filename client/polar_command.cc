// `wxroute polar lint FILE`, `wxroute polar show FILE|ID [--svg OUT]`, `wxroute polars`.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_format.h"
#include "client/cli_common.h"
#include "client/commands.h"
#include "client/server_client.h"
#include "core/common/data_dir.h"
#include "core/common/svg.h"
#include "core/common/units.h"
#include "core/polar/polar_catalog.h"
#include "core/polar/polar_io.h"

namespace wxroute::cli {

struct PolarArgs {
  bool local = false;
  std::string server = "localhost:50051", token;
  CLI::App* lint = nullptr;
  CLI::App* show = nullptr;
  CLI::App* list = nullptr;
  std::string file;
  std::string svg;
  std::string data_dir;
};

std::shared_ptr<PolarArgs> AddPolarCommands(CLI::App& app) {
  auto a = std::make_shared<PolarArgs>();
  CLI::App* polar = app.add_subcommand("polar", "Check or show a polar");
  polar->require_subcommand(1);
  a->lint =
      polar->add_subcommand("lint", "Report every defect of a polar file, with line and column");
  a->lint->add_option("file", a->file, "Polar file")->required();
  a->show = polar->add_subcommand("show", "Print a polar's table and write its SVG diagram");
  a->show->add_option("polar", a->file, "Polar file or id")->required();
  a->show->add_option("--svg", a->svg, "SVG output (default: <name>-polar.svg)");
  a->show->add_option("--data-dir", a->data_dir, "Data directory (default: the built-in one)");
  a->list = app.add_subcommand("polars", "List the shipped polars");
  a->list->add_option("--data-dir", a->data_dir, "Data directory (default: the built-in one)");
  a->list->add_flag("--local", a->local,
                    "Read the local data directory instead of asking the server");
  a->list->add_option("--server", a->server, "wxroute-server gRPC address")->capture_default_str();
  a->list->add_option("--token", a->token, "Bearer token, when the server needs one");
  return a;
}

namespace {

// "sails TWA 45-180 deg at TWS 6 kn, 39-180 at 16 kn (beat angles stated)": the TWA range at
// the first and last TWS with any speed, and how the lower end is set.
std::string SailedRangeText(const Polar& p) {
  std::vector<std::string> parts;
  size_t first = p.tws_kn().size(), last = 0;
  for (size_t j = 0; j < p.tws_kn().size(); ++j) {
    if (p.SailedRange(j).from_deg < 0) continue;
    first = std::min(first, j);
    last = j;
  }
  if (first == p.tws_kn().size()) return "sails nowhere: every speed is 0";
  auto one = [&](size_t j) {
    const Polar::TwaRange r = p.SailedRange(j);
    return absl::StrFormat("%g-%g deg at TWS %g kn", r.from_deg, r.to_deg, p.tws_kn()[j]);
  };
  std::string text = "sails TWA " + one(first);
  if (last != first) text += ", " + one(last);
  const Polar::TwaRange r = p.SailedRange(first);
  if (p.SpeedKn(r.from_deg, p.tws_kn()[first]) == 0) {
    text += " (the speed ramps up from the zero row: see the warning)";
  } else if (p.has_beat() && r.from_deg == p.angles().beat_deg[first]) {
    text += " (from the stated beat angles)";
  } else {
    text += " (from the first TWA row)";
  }
  if (!p.angles().run_deg.empty()) {
    text +=
        absl::StrFormat("; run angles %g-%g deg (reported only)",
                        *std::min_element(p.angles().run_deg.begin(), p.angles().run_deg.end()),
                        *std::max_element(p.angles().run_deg.begin(), p.angles().run_deg.end()));
  }
  return text;
}

int Lint(const PolarArgs& a) {
  std::ifstream in(a.file, std::ios::binary);
  if (!in) {
    return ReportError("polar lint", absl::NotFoundError(
                                         absl::StrFormat("cannot open polar file \"%s\"", a.file)));
  }
  std::stringstream text;
  text << in.rdbuf();
  const PolarLintReport report = LintPolarText(text.str(), a.file);
  for (const PolarDefect& d : report.defects) std::cout << FormatPolarDefect(d) << "\n";
  if (!report.ok()) {
    std::cerr << absl::StrFormat("wxroute polar lint: %d defect%s in %s\n", report.defects.size(),
                                 report.defects.size() == 1 ? "" : "s", a.file);
    return kExitBadInput;
  }
  for (const PolarDefect& w : report.warnings) std::cout << FormatPolarDefect(w) << "\n";
  auto polar = ParsePolarText(text.str(), a.file);
  std::cout << absl::StrFormat("%s: ok (%s, %d TWA x %d TWS%s); %s\n", a.file, report.dialect,
                               polar->twa_deg().size(), polar->tws_kn().size(),
                               report.warnings.empty()
                                   ? ""
                                   : absl::StrFormat(", %d warning%s", report.warnings.size(),
                                                     report.warnings.size() == 1 ? "" : "s"),
                               SailedRangeText(*polar));
  return kExitOk;
}

std::string PolarSvg(const Polar& p) {
  const double size = 640, margin = 60;
  const double cx = margin, cy = size / 2 + 10;
  const double radius = size / 2 - margin;
  double vmax = std::max(1.0, p.max_speed_kn());
  const double ring = vmax > 12 ? 4 : (vmax > 6 ? 2 : 1);
  vmax = std::ceil(vmax / ring) * ring;
  const double scale = radius / vmax;
  const double legend_x = cx + radius + 50;
  Svg svg(legend_x + 150, size + 20);
  svg.Text(cx, 28, "Polar " + p.name() + ": boat speed (kn) against true wind angle", 16);
  for (double r = ring; r <= vmax + 1e-9; r += ring) {
    std::vector<std::pair<double, double>> arc;
    for (int a = 0; a <= 180; a += 2) {
      arc.push_back(
          {cx + r * scale * std::sin(DegToRad(a)), cy - r * scale * std::cos(DegToRad(a))});
    }
    svg.Polyline(arc, "#ccc", 1);
    svg.Text(cx - 6, cy - r * scale + 4, absl::StrFormat("%g", r), 11, "end", "#666");
  }
  for (int a = 0; a <= 180; a += 30) {
    const double x = cx + radius * std::sin(DegToRad(a)), y = cy - radius * std::cos(DegToRad(a));
    svg.Line(cx, cy, x, y, "#ddd", 1);
    svg.Text(cx + (radius + 14) * std::sin(DegToRad(a)),
             cy - (radius + 14) * std::cos(DegToRad(a)) + 4, absl::StrFormat("%d°", a), 11,
             "middle", "#666");
  }
  for (size_t s = 0; s < p.tws_kn().size(); ++s) {
    const double tws = p.tws_kn()[s];
    std::vector<std::pair<double, double>> curve;
    for (double a = 0; a <= 180.0 + 1e-9; a += 1.0) {
      const double v = p.SpeedKn(a, tws);
      curve.push_back(
          {cx + v * scale * std::sin(DegToRad(a)), cy - v * scale * std::cos(DegToRad(a))});
    }
    svg.Polyline(curve, Svg::Colour(s), 2);
    svg.Line(legend_x, 60 + 20 * double(s), legend_x + 24, 60 + 20 * double(s), Svg::Colour(s), 3);
    svg.Text(legend_x + 30, 64 + 20 * double(s), absl::StrFormat("TWS %.1f kn", tws), 12);
  }
  svg.Text(legend_x, 44, "true wind speed", 12, "start", "#444");
  return svg.str();
}

int Show(const PolarArgs& a) {
  auto polar = LoadPolar(a.file, a.data_dir.empty() ? DefaultDataDir() : a.data_dir);
  if (!polar.ok()) return ReportError("polar show", polar.status());
  std::string table =
      absl::StrFormat("polar %s: boat speed (kn) by TWA (rows, deg) and TWS (columns, kn)\n%7s",
                      polar->name(), "TWA\\TWS");
  for (double tws : polar->tws_kn()) table += absl::StrFormat(" %6g", tws);
  table += "\n";
  for (size_t r = 0; r < polar->twa_deg().size(); ++r) {
    table += absl::StrFormat("%7g", polar->twa_deg()[r]);
    for (size_t c = 0; c < polar->tws_kn().size(); ++c)
      table += absl::StrFormat(" %6.2f", polar->At(r, c));
    table += "\n";
  }
  for (const auto& [name, list] :
       {std::pair{"beat", &polar->angles().beat_deg}, std::pair{"run", &polar->angles().run_deg}}) {
    if (list->empty()) continue;
    table += absl::StrFormat("%7s", name);
    for (double v : *list) table += absl::StrFormat(" %6g", v);
    table += "\n";
  }
  table += SailedRangeText(*polar) + "\n";
  std::cout << table;
  const std::string out = a.svg.empty() ? polar->name() + "-polar.svg" : a.svg;
  std::ofstream f(out);
  f << PolarSvg(*polar);
  if (!f) {
    return ReportError("polar show", absl::InvalidArgumentError(
                                         absl::StrFormat("cannot write the SVG to \"%s\"", out)));
  }
  std::cout << "diagram written to " << out << "\n";
  return kExitOk;
}

int ListFromServer(const PolarArgs& a) {
  ServerClient client(a.server, a.token);
  client.set_deadline_seconds(30);
  auto list = client.ListPolars();
  if (!list.ok()) return ReportError("polars", list.status());
  std::cout << absl::StrFormat("%-14s %5s %5s %8s  %-8s %s\n", "id", "TWA", "TWS", "max kn", "kind",
                               "sha256");
  for (const v1::PolarInfo& p : list->polars()) {
    std::cout << absl::StrFormat("%-14s %5d %5d %8.2f  %-8s %s\n", p.id(), p.twa_count(),
                                 p.tws_count(), p.max_speed_kn(), p.user() ? "user" : "shipped",
                                 p.sha256());
  }
  return kExitOk;
}

int List(const PolarArgs& a) {
  if (!a.local) return ListFromServer(a);
  const std::string dir = a.data_dir.empty() ? DefaultDataDir() : a.data_dir;
  const auto entries = ListPolars(dir);
  if (entries.empty()) {
    return ReportError("polars",
                       absl::NotFoundError(absl::StrFormat("no polars in %s/polars", dir)));
  }
  std::cout << absl::StrFormat("%-14s %5s %5s %8s  %s\n", "id", "TWA", "TWS", "max kn", "file");
  for (const PolarEntry& e : entries) {
    auto p = ReadPolarFile(e.path);
    if (!p.ok()) {
      std::cout << absl::StrFormat("%-14s invalid: %s\n", e.id, std::string(p.status().message()));
      continue;
    }
    std::cout << absl::StrFormat("%-14s %5d %5d %8.2f  %s\n", e.id, p->twa_deg().size(),
                                 p->tws_kn().size(), p->max_speed_kn(), e.path);
  }
  return kExitOk;
}

}  // namespace

int RunPolar(const PolarArgs& a) {
  if (a.lint->parsed()) return Lint(a);
  if (a.show->parsed()) return Show(a);
  return List(a);
}

bool PolarCommandParsed(const PolarArgs& a) {
  return a.lint->parsed() || a.show->parsed() || a.list->parsed();
}

}  // namespace wxroute::cli
