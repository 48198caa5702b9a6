// `wxroute study`: runs an uncertainty study in process (--local) or spread over one or more
// servers (gRPC round_robin over the addresses, or over the addresses a DNS name resolves to),
// merges the results into a local SQLite study store (nothing stored twice), shows progress,
// and writes the statistics, CSV tables and SVG figures. `study resume ID` runs what is missing;
// `study show ID` prints the statistics and rewrites the files.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "api/study_convert.h"
#include "client/cli_common.h"
#include "client/commands.h"
#include "client/server_client.h"
#include "client/study_remote.h"
#include "core/common/data_dir.h"
#include "core/common/time_utc.h"
#include "core/ensemble/ensemble.h"
#include "core/polar/polar_catalog.h"
#include "core/study/study.h"
#include "core/study/study_ensemble.h"
#include "core/study/study_figures.h"
#include "core/study/study_runner.h"
#include "core/study/study_stats.h"
#include "core/weather/open_weather.h"
#include "core/weather/weather_spec.h"
#include "store/study_store.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::cli {

struct StudyArgs {
  CLI::App* run = nullptr;
  CLI::App* resume = nullptr;
  CLI::App* show = nullptr;
  std::string from, to, depart_from, depart_to, every = "6h";
  std::string factors, ladder;  // empty: the lattice's default ladder
  std::string weather, polar = "boeck-v2";
  std::string land = "i";
  std::string interp = "linear";
  std::string lattice = "converging";
  std::string arcs;       // empty: the lattice's (hull, or paper with --lattice paper)
  std::string estimator;  // empty: least squares with 4 or more grids, gci3 with 3
  double adaptive_gci = 0;
  int64_t adaptive_max_arcs = 0;
  std::vector<std::string> servers;
  bool local = false;
  std::string out;
  std::string store;
  std::string token;
  std::string shard;
  int parallel = 0;
  int chunk = 1;
  int max_retries = 5;
  std::string data_dir;
  std::string id;
  bool quiet = false;
  // Departure planning: solve every departure on the dataset's members (all, or --members).
  bool ensemble = false;
  std::string members;
  double perf_fraction = -1;  // < 0: the default (StudyPerformanceFraction)
};

namespace {

using store::StudyRow;
using store::StudyStore;
using Clock = std::chrono::steady_clock;

std::string DefaultStorePath() {
  if (const char* p = std::getenv("WXROUTE_STUDY_STORE"); p && *p) return p;
  std::filesystem::path base;
  if (const char* x = std::getenv("XDG_DATA_HOME"); x && *x) {
    base = x;
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    base = std::filesystem::path(h) / ".local" / "share";
  } else {
    base = std::filesystem::temp_directory_path();
  }
  return (base / "wxroute" / "studies.db").string();
}

StatusOr<std::unique_ptr<StudyStore>> OpenStore(const std::string& path_in) {
  const std::string path = path_in.empty() ? DefaultStorePath() : path_in;
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  return StudyStore::Open(path);
}

// "6h", "30m", "1d" or a number of hours.
StatusOr<double> ParseHours(const std::string& text) {
  if (text.empty()) return InvalidArgument("--every is empty; give e.g. 6h, 90m or 1d");
  double scale = 1;
  std::string number = text;
  const char unit = text.back();
  if (unit == 'h' || unit == 'm' || unit == 'd') {
    scale = unit == 'm' ? 1.0 / 60 : unit == 'd' ? 24 : 1;
    number = text.substr(0, text.size() - 1);
  }
  double v = 0;
  if (!absl::SimpleAtod(number, &v) || !std::isfinite(v)) {
    return InvalidArgument("--every '%s' is not a duration; give e.g. 6h, 90m or 1d", text);
  }
  return v * scale;
}

// "0.5:1.5:0.05" (inclusive range) or "0.9,1,1.1".
StatusOr<std::vector<double>> ParseFactors(const std::string& text) {
  if (text.empty()) return DefaultStudyFactors();
  std::vector<std::string> parts = absl::StrSplit(text, ':');
  if (parts.size() == 3) {
    double a = 0, b = 0, step = 0;
    if (!absl::SimpleAtod(parts[0], &a) || !absl::SimpleAtod(parts[1], &b) ||
        !absl::SimpleAtod(parts[2], &step) || !(step > 0) || b < a) {
      return InvalidArgument("--factors '%s' is not FROM:TO:STEP with STEP > 0 and TO >= FROM",
                             text);
    }
    std::vector<double> out;
    for (int i = 0; a + i * step <= b + step * 1e-6 && i < 10000; ++i) {
      out.push_back(std::round((a + i * step) * 1e9) / 1e9);
    }
    return out;
  }
  return ParseNumberList(text, "--factors");
}

void ProgressLine(bool tty, int64_t done, int64_t total, double rate, bool final) {
  const double frac = total > 0 ? double(done) / double(total) : 1.0;
  const int width = 30;
  const int filled = int(std::lround(frac * width));
  std::string eta = "--:--";
  if (rate > 0 && total >= done) {
    const int64_t s = int64_t(double(total - done) / rate);
    eta = absl::StrFormat("%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60);
  }
  const std::string line = absl::StrFormat(
      "[%s%s] %d/%d solves %5.1f%%  %.1f solves/s  ETA %s", std::string(size_t(filled), '#'),
      std::string(size_t(width - filled), ' '), done, total, 100 * frac, rate, eta);
  if (tty) {
    std::cerr << "\r" << line << (final ? "\n" : "") << std::flush;
  } else {
    std::cerr << line << "\n";
  }
}

// Tracks solves done and prints the bar: on a terminal every 0.2 s, otherwise every 10 %.
class Progress {
 public:
  Progress(int64_t total, int64_t already, bool quiet)
      : total_(total),
        done_(already),
        start_done_(already),
        quiet_(quiet),
        tty_(isatty(STDERR_FILENO) != 0),
        started_(Clock::now()) {}
  // Solves done and planned now (refinements beyond the ladder add to the total).
  void Update(int64_t done, int64_t total) {
    std::lock_guard lock(mu_);
    done_ = done;
    total_ = total;
    Print(false);
  }
  void Finish() {
    std::lock_guard lock(mu_);
    Print(true);
  }
  double Rate() const {
    const double s = std::chrono::duration<double>(Clock::now() - started_).count();
    return s > 0 ? double(done_ - start_done_) / s : 0;
  }
  int64_t done() const { return done_; }

 private:
  void Print(bool final) {
    if (quiet_) return;
    const auto now = Clock::now();
    const int decile = total_ > 0 ? int(10 * done_ / std::max<int64_t>(1, total_)) : 10;
    const bool due = tty_ ? now - last_ > std::chrono::milliseconds(200) : decile > last_decile_;
    if (!final && !due) return;
    if (final && !tty_ && done_ == last_printed_) return;  // the last line says it already
    last_ = now;
    last_decile_ = decile;
    last_printed_ = done_;
    ProgressLine(tty_, done_, total_, Rate(), final);
  }
  std::mutex mu_;
  int64_t total_, done_, start_done_;
  bool quiet_, tty_;
  Clock::time_point started_, last_{};
  int last_decile_ = -1;
  int64_t last_printed_ = -1;
};

namespace {

// The estimator in a few words.
std::string StudyBarTitle(ErrorEstimator e) {
  return e == ErrorEstimator::kLeastSquares ? "least squares (Eca & Hoekstra)"
                                            : "Celik's three-grid GCI";
}

// The study's own error bars at the reference factor: U, the classes, the fits, the trusted
// subset and the samples without a bar, each with its reason.
std::string StudyBarSummaryText(const StudyStatistics& stats) {
  const StudySummary& s = stats.summary;
  std::vector<std::string> classes, fits, no_bar;
  for (int c = 0; c < kBarClassCount; ++c) {
    if (s.bar_class_counts[size_t(c)] > 0) {
      classes.push_back(absl::StrFormat("%d %s", s.bar_class_counts[size_t(c)],
                                        BarClassName(static_cast<BarClass>(c))));
    }
  }
  for (size_t f = 1; f < s.fit_counts.size(); ++f) {
    if (s.fit_counts[f] > 0) {
      fits.push_back(
          absl::StrFormat("%d %s", s.fit_counts[f], ErrorFitName(static_cast<ErrorFit>(f))));
    }
  }
  int64_t without = 0;
  for (int r = 1; r < kNoBarReasonCount; ++r) {
    if (s.samples_no_bar[size_t(r)] > 0) {
      without += s.samples_no_bar[size_t(r)];
      no_bar.push_back(absl::StrFormat("%d %s", s.samples_no_bar[size_t(r)],
                                       NoBarReasonName(static_cast<NoBarReason>(r))));
    }
  }
  std::string out = absl::StrFormat(
      "  error bar U at P = %.2f over %d departures (%d with a bound): mean U %.3f h, median "
      "%.3f h, mean %.3f %% of V_t, median %.3f %%\n",
      stats.reference_factor, s.departures_with_bar_analysis, s.departures_with_bar,
      s.mean_half_width_hours, s.median_half_width_hours, 100 * s.mean_half_width_fraction,
      100 * s.median_half_width_fraction);
  absl::StrAppend(&out, "  classes: ", classes.empty() ? "none" : absl::StrJoin(classes, ", "));
  if (s.estimator == ErrorEstimator::kLeastSquares) {
    absl::StrAppend(&out, "; fits: ", fits.empty() ? "none" : absl::StrJoin(fits, ", "),
                    absl::StrFormat(" (%d weighted)", s.fit_weighted));
  }
  absl::StrAppend(&out, "\n");
  absl::StrAppend(
      &out, absl::StrFormat(
                "  trusted (%s) over %d departures: mean U %.3f %% of V_t, median %.3f %%, "
                "mean %.3f h\n",
                s.estimator == ErrorEstimator::kLeastSquares ? "class good: safety factor 1.25"
                                                             : "monotone with 0.5 <= p <= 4",
                s.departures_bar_trusted, 100 * s.trusted_mean_half_width_fraction,
                100 * s.trusted_median_half_width_fraction, s.trusted_mean_half_width_hours));
  absl::StrAppend(
      &out,
      absl::StrFormat("  samples without an error bar: %d of %d%s\n", without, s.samples_present,
                      no_bar.empty() ? "" : " (" + absl::StrJoin(no_bar, ", ") + ")"));
  return out;
}

}  // namespace

// Writes the figures (SVG + CSV) and tables into `dir` and prints the statistics.
Status WriteOutputs(const StudySpec& spec, const std::string& id,
                    const std::vector<StudySample>& all, const std::string& dir, bool quiet) {
  // An ensemble study's deterministic tables and figures are its control member's (index 0).
  const bool ensemble = !spec.members.empty();
  const std::vector<StudySample> samples = ensemble ? MemberSamples(all, 0) : all;
  const StudyStatistics stats = ComputeStudyStatistics(spec, samples);
  EnsembleStudyStatistics planning;
  if (ensemble) planning = ComputeEnsembleStudyStatistics(spec, all);
  if (!quiet && ensemble) {
    std::cout << absl::StrFormat(
        "ensemble study %s: %d members (%s); the tables below are the control member's (%d)\n", id,
        spec.members.size(), absl::StrJoin(spec.members, ","), spec.members.front());
    std::cout << EnsembleReportText(planning);
    std::cout << "  departure              numerical h  performance h  weather h  dominant\n";
    for (const EnsembleDepartureStatistics& d : planning.departures) {
      std::cout << absl::StrFormat("  %-22s %11.3f %14.3f %10.3f  %s\n",
                                   FormatUtcHours(d.departure_hours), d.budget.numerical_hours,
                                   d.budget.performance_hours, d.budget.weather_hours,
                                   d.budget.dominant.empty() ? "-" : d.budget.dominant);
    }
  }
  if (!quiet) {
    std::cout << absl::StrFormat("study %s: %d of %d samples (%d failed)\n", id,
                                 stats.summary.samples_present, stats.summary.samples_expected,
                                 stats.summary.samples_failed);
    std::cout << absl::StrFormat("  %s lattice, %s arcs, %d grids (%s nm), error bars: %s\n",
                                 LatticeName(spec.lattice), ArcModelName(StudyArcModel(spec)),
                                 spec.ladder_nm.size(), absl::StrJoin(spec.ladder_nm, ","),
                                 StudyBarTitle(stats.summary.estimator));
    std::cout << "  factor    n   mean V_t h    sd h     min h     max h   V_t/V_t(ref)  sd %"
                 "   mean U h   U %\n";
    for (const FactorStatistics& f : stats.factors) {
      std::cout << absl::StrFormat(
          "  %6.3f %5d %11.2f %8.2f %9.2f %9.2f %12.4f %6.2f %10.3f %5.2f\n", f.factor, f.n,
          f.mean_hours, f.sd_hours, f.min_hours, f.max_hours, f.nondim_mean, 100 * f.nondim_sd,
          f.mean_half_width_hours, 100 * f.mean_half_width_fraction);
    }
    const StudySummary& s = stats.summary;
    std::cout << StudyBarSummaryText(stats);
    std::cout << absl::StrFormat(
        "  GCI at P = %.2f over %d departures: %.1f %% monotone with order > 1, mean GCI %.3f "
        "%%, median %.3f %%, mean numerical error %.2f h, mean V_t %.2f h\n",
        stats.reference_factor, s.departures_with_gci, 100 * s.monotone_order_above_one_share,
        100 * s.mean_gci_fine, 100 * s.median_gci_fine, s.mean_error_hours, s.mean_hours);
    std::cout << absl::StrFormat(
        "  over the %d departures converging monotonically with 0.5 <= p <= 4: mean GCI %.3f %%, "
        "median %.3f %%, "
        "mean numerical error %.2f h\n",
        s.departures_trusted, 100 * s.trusted_mean_gci_fine, 100 * s.trusted_median_gci_fine,
        s.trusted_mean_error_hours);
    if (spec.adaptive.enabled) {
      // Where and why refinement stopped.
      std::map<std::string, int64_t> stops;
      double finest_min = std::numeric_limits<double>::infinity(), finest_max = 0;
      for (const StudySample& sample : samples) {
        ++stops[RefineStopName(sample.stop)];
        if (const StudyGridResult* g = FinestGrid(sample)) {
          finest_min = std::min(finest_min, g->dn_nm);
          finest_max = std::max(finest_max, g->dn_nm);
        }
      }
      std::vector<std::string> parts;
      for (const auto& [name, n] : stops) parts.push_back(absl::StrFormat("%d %s", n, name));
      std::cout << absl::StrFormat(
          "  adaptive refinement to U/V < %.3g %% (%s): %s; finest d_n %.3g to %.3g nm\n",
          100 * spec.adaptive.target_gci, ErrorEstimatorName(StudyEstimator(spec)),
          absl::StrJoin(parts, ", "), finest_min, finest_max);
    }
  }
  if (dir.empty()) return absl::OkStatus();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return InvalidArgument("cannot create --out %s: %s", dir, ec.message());
  auto write = [&](const std::string& name, const std::string& text) -> Status {
    const auto path = std::filesystem::path(dir) / name;
    const auto tmp = path.string() + ".tmp";
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.close();
    if (!f) return absl::InternalError("cannot write " + tmp);
    std::filesystem::rename(tmp, path, ec);
    if (ec) return absl::InternalError("cannot write " + path.string() + ": " + ec.message());
    return absl::OkStatus();
  };
  int files = 0;
  for (const StudyFigure& fig : MakeStudyFigures(spec, stats, samples)) {
    if (Status s = write(fig.name + ".svg", fig.svg); !s.ok()) return s;
    if (Status s = write(fig.name + ".csv", fig.csv); !s.ok()) return s;
    files += 2;
  }
  std::vector<std::pair<std::string, std::string>> tables = {
      {"results.csv", StudyResultsCsv(spec, all)},
      {"departures.csv", StudyDeparturesCsv(stats)},
      {"factors.csv", StudyFactorsCsv(stats)},
      {"summary.csv", StudySummaryCsv(stats)}};
  if (ensemble) {
    const StudyFigure fig = EnsembleArrivalFigure(spec, planning);
    tables.push_back({fig.name + ".svg", fig.svg});
    tables.push_back({fig.name + ".csv", fig.csv});
    tables.push_back({"ranking.csv", EnsembleRankingCsv(planning)});
    tables.push_back({"members.csv", EnsembleMembersCsv(planning)});
    tables.push_back({"budget.csv", EnsembleBudgetCsv(planning)});
    tables.push_back({"report.txt", EnsembleReportText(planning, 1000000)});
  }
  for (const auto& [name, text] : tables) {
    if (Status s = write(name, text); !s.ok()) return s;
    ++files;
  }
  if (!quiet) std::cout << absl::StrFormat("  wrote %d files to %s\n", files, dir);
  return absl::OkStatus();
}

struct Plan {
  StudySpec spec;
  std::string id;
  std::vector<int32_t> todo;  // departures not yet complete in the store
  int64_t stored_solves = 0;
};

StatusOr<Plan> PlanStudy(const StudySpec& spec, StudyStore& store, const std::string& shard) {
  Plan plan;
  plan.spec = spec;
  plan.id = StudyId(spec);
  int shard_index = 0, shard_count = 1;
  if (!shard.empty()) {
    std::vector<std::string> p = absl::StrSplit(shard, '/');
    if (p.size() != 2 || !absl::SimpleAtoi(p[0], &shard_index) ||
        !absl::SimpleAtoi(p[1], &shard_count) || shard_count < 1 || shard_index < 0 ||
        shard_index >= shard_count) {
      return InvalidArgument("--shard '%s' is not INDEX/COUNT with 0 <= INDEX < COUNT", shard);
    }
  }
  auto complete = store.CompleteDepartures(plan.id, int(SamplesPerDeparture(spec)));
  if (!complete.ok()) return complete.status();
  const int64_t n = DepartureCount(spec.schedule);
  for (int64_t d = 0; d < n; ++d) {
    if (d % shard_count != shard_index) continue;
    if (!complete->count(int32_t(d))) plan.todo.push_back(int32_t(d));
  }
  auto solves = store.CountSolves(plan.id, int64_t(spec.ladder_nm.size()));
  if (!solves.ok()) return solves.status();
  plan.stored_solves = *solves;
  return plan;
}

// Where the CLI's solved departures go: into the local store, and into the progress bar. In
// process every solved departure counts; from servers, one whose rows were all stored already
// does not.
class StoreSink : public StudyRunSink {
 public:
  StoreSink(StudyStore& store, const std::string& id, Progress& progress, bool count_every)
      : store_(store), id_(id), progress_(progress), count_every_(count_every) {}
  StatusOr<bool> Put(int32_t /*departure*/, const std::vector<StudySample>& samples) override {
    auto put = store_.Put(id_, samples);
    if (!put.ok()) return put.status();
    return count_every_ || *put > 0;
  }
  bool Solved(int32_t /*departure*/, const std::vector<StudySample>& /*samples*/, bool counted,
              const StudyRunProgress& progress) override {
    if (counted) progress_.Update(progress.done, progress.total);
    return true;
  }

 private:
  StudyStore& store_;
  const std::string& id_;
  Progress& progress_;
  bool count_every_;
};

// The runner's plan for the CLI's: nothing replayed (the stored solves are counted as done).
StudyRunPlan RunPlanOf(const Plan& plan, int64_t total) {
  StudyRunPlan run;
  run.todo = plan.todo;
  run.ladder_size = plan.spec.ladder_nm.size();
  run.planned_per_departure = SamplesPerDeparture(plan.spec) * int64_t(plan.spec.ladder_nm.size());
  run.start.done = plan.stored_solves;
  run.start.total = total;
  return run;
}

Status Outcome(const StudyRunOutcome& outcome) {
  if (!outcome.failure.ok() || outcome.complete) return outcome.failure;
  return absl::InternalError("the study run stopped before every departure was solved");
}

// Solves the plan in process on `threads` threads.
Status RunLocal(const Plan& plan, StudyStore& store, const std::string& data_dir, int threads,
                Progress& progress, int64_t total) {
  const StudySpec& spec = plan.spec;
  auto polar = LoadPolar(spec.polar, data_dir);
  if (!polar.ok()) return polar.status();
  Router router;
  auto region = router.Region(StudyRouteRequest(spec, 0, 0));
  if (!region.ok()) return region.status();
  auto weather = OpenWeather(spec.weather, data_dir, *region, spec.schedule.from_hours);
  if (!weather.ok()) return weather.status();
  StudyContext context{&*polar, weather->get(), &router, 1, {}};
  std::vector<EnsembleMember> members;
  if (!spec.members.empty()) {
    auto dataset = LoadDataset(spec.weather, data_dir);
    if (!dataset.ok()) return dataset.status();
    auto chosen = ChooseMembers(spec.weather, (*dataset)->members(), spec.members);
    if (!chosen.ok()) return chosen.status();
    members = std::move(*chosen);
    for (const EnsembleMember& m : members) context.member_weather.push_back(m.weather.get());
  }
  StudyThreadsExecutor executor(threads, SolveDepartureIn(spec, context));
  StoreSink sink(store, plan.id, progress, true);
  return Outcome(RunStudyPlan(RunPlanOf(plan, total), executor, sink));
}

// Spreads the plan over the servers (client/study_remote.h) and prints the departures each
// solved.
Status RunRemote(const Plan& plan, StudyStore& store, const StudyArgs& a, Progress& progress,
                 int64_t total) {
  auto executor = RemoteStudyExecutor::Create(
      plan.spec, {a.servers, a.token, a.parallel, a.chunk, a.max_retries});
  if (!executor.ok()) return executor.status();
  StoreSink sink(store, plan.id, progress, false);
  const Status s = Outcome(RunStudyPlan(RunPlanOf(plan, total), **executor, sink));
  if (!a.quiet) {
    std::vector<std::string> parts;
    for (const auto& [peer, n] : (*executor)->SolvedPerServer()) {
      parts.push_back(absl::StrFormat("%s: %d", peer, n));
    }
    if (!parts.empty()) {
      std::cerr << "departures solved per server: " << absl::StrJoin(parts, ", ") << "\n";
    }
  }
  return (*executor)->Explain(s);
}

// --ensemble / --members / --perf-fraction: the members, checked against the dataset (read here
// with --local, listed by the server otherwise) before any work.
Status MembersFromArgs(const StudyArgs& a, StudySpec* spec) {
  if (!a.ensemble && a.members.empty()) {
    if (a.perf_fraction >= 0) {
      return InvalidArgument("--perf-fraction is for ensemble studies; add --ensemble");
    }
    return absl::OkStatus();
  }
  if (a.perf_fraction >= 0) spec->performance_fraction = a.perf_fraction;
  if (!a.members.empty()) {
    auto list = ParseNumberList(a.members, "--members");
    if (!list.ok()) return list.status();
    if (list->size() > size_t(kMaxStudyMembers)) {
      return InvalidArgument("--members lists %d members; at most %d are allowed in one study",
                             list->size(), kMaxStudyMembers);
    }
    for (double v : *list) {
      if (v != std::floor(v) || v < 0 || v > 999) {
        return InvalidArgument(
            "--members %s: %g is not a member number; use whole numbers 0 (the control) to 999",
            a.members, v);
      }
      spec->members.push_back(int(v));
    }
  }
  if (IsGeneratedWeatherSpec(a.weather)) {
    return InvalidArgument(
        "--weather %s is generated weather, not an ensemble; give an ensemble dataset or manifest",
        a.weather);
  }
  // The dataset's members: every one when none were named, and each named one checked.
  std::vector<int> numbers;
  if (a.local) {
    auto dataset = LoadDataset(a.weather, a.data_dir.empty() ? DefaultDataDir() : a.data_dir);
    if (!dataset.ok()) return dataset.status();
    for (const DatasetMember& m : (*dataset)->members()) numbers.push_back(m.number);
  } else {
    ServerClient client(a.servers.empty() ? std::string("localhost:50051") : a.servers.front(),
                        a.token);
    auto datasets = client.ListDatasets();
    if (!datasets.ok()) return datasets.status();
    bool found = false;
    for (const v1::DatasetInfo& d : datasets->datasets()) {
      if (d.id() != a.weather) continue;
      found = true;
      numbers.assign(d.members().begin(), d.members().end());
    }
    if (!found) {
      return absl::NotFoundError(absl::StrFormat(
          "the server has no dataset '%s' (wxroute datasets lists them)", a.weather));
    }
  }
  if (numbers.empty()) {
    return InvalidArgument(
        "dataset %s has no members, so it is not an ensemble (docs/ensembles.md)", a.weather);
  }
  if (spec->members.empty()) {
    spec->members = numbers;
    return absl::OkStatus();
  }
  for (int m : spec->members) {
    if (std::find(numbers.begin(), numbers.end(), m) == numbers.end()) {
      return InvalidArgument("--members: dataset %s has no member %d; its members are %s",
                             a.weather, m, absl::StrJoin(numbers, ","));
    }
  }
  return absl::OkStatus();
}

StatusOr<StudySpec> SpecFromArgs(const StudyArgs& a) {
  StudySpec spec;
  auto from = ParseLatLon(a.from, "--from");
  if (!from.ok()) return from.status();
  auto to = ParseLatLon(a.to, "--to");
  if (!to.ok()) return to.status();
  spec.start = *from;
  spec.finish = *to;
  auto d0 = ParseUtcHours(a.depart_from);
  if (!d0.ok()) return InvalidArgument("--depart-from: %s", std::string(d0.status().message()));
  auto d1 = ParseUtcHours(a.depart_to);
  if (!d1.ok()) return InvalidArgument("--depart-to: %s", std::string(d1.status().message()));
  auto every = ParseHours(a.every);
  if (!every.ok()) return every.status();
  spec.schedule = {*d0, *d1, *every};
  auto factors = ParseFactors(a.factors);
  if (!factors.ok()) return factors.status();
  spec.factors = *factors;
  if (!a.ladder.empty()) {
    auto ladder = ParseNumberList(a.ladder, "--ladder");
    if (!ladder.ok()) return ladder.status();
    spec.ladder_nm = *ladder;
  }
  auto lattice = ParseLattice(a.lattice);
  if (!lattice.ok()) return lattice.status();
  spec.lattice = *lattice;
  if (!a.arcs.empty()) {
    if (a.arcs != "hull" && a.arcs != "paper") {
      return InvalidArgument("--arcs %s is not allowed; use hull or paper", a.arcs);
    }
    spec.arc_model = a.arcs == "paper" ? ArcModel::kPaper : ArcModel::kHull;
  }
  if (!a.estimator.empty()) {
    auto estimator = ParseErrorEstimator(a.estimator);
    if (!estimator.ok()) return estimator.status();
    spec.estimator = *estimator;
  }
  spec.weather = a.weather;
  spec.polar = a.polar;
  if (a.land == "off") {
    spec.land.reset();
  } else {
    auto r = ParseCoastResolution(a.land);
    if (!r.ok()) return r.status();
    spec.land = *r;
  }
  if (a.interp != "linear" && a.interp != "nearest") {
    return InvalidArgument("--time-interp '%s' is not allowed; use linear or nearest", a.interp);
  }
  spec.time_interpolation =
      a.interp == "nearest" ? TimeInterpolation::kNearest : TimeInterpolation::kLinear;
  if (a.adaptive_gci != 0 || a.adaptive_max_arcs != 0) {
    spec.adaptive.enabled = true;
    if (a.adaptive_gci != 0) spec.adaptive.target_gci = a.adaptive_gci;
    if (a.adaptive_max_arcs != 0) spec.adaptive.max_arcs = a.adaptive_max_arcs;
  }
  if (Status s = MembersFromArgs(a, &spec); !s.ok()) return s;
  spec = NormalizedStudySpec(spec);
  if (Status s = ValidateStudySpec(spec); !s.ok()) return s;
  return spec;
}

void AddExecutionOptions(CLI::App* c, StudyArgs* a) {
  c->add_option("--server", a->servers,
                "wxroute-server HOST:PORT, repeatable (work spread round-robin), or one "
                "dns:///NAME:PORT (default localhost:50051)");
  c->add_flag("--local", a->local, "Solve in this process instead of on servers");
  c->add_option("--parallel", a->parallel,
                "Departures in flight (default: 2 per server; --local: the CPU count)");
  c->add_option("--chunk", a->chunk, "Departures per server request (default 1)");
  c->add_option("--retries", a->max_retries, "Attempts per departure after a server fails");
  c->add_option("--store", a->store,
                "Local study store (default $WXROUTE_STUDY_STORE or "
                "~/.local/share/wxroute/studies.db)");
  c->add_option("--token", a->token, "Bearer token for the servers");
  c->add_option("--data-dir", a->data_dir, "Data directory for --local (default built-in)");
  c->add_flag("--quiet", a->quiet, "No progress bar or statistics");
}

int Execute(const std::string& cmd, const StudySpec& spec, StudyStore& store, StudyArgs a,
            const std::string& out_dir) {
  auto plan = PlanStudy(spec, store, a.shard);
  if (!plan.ok()) return ReportError(cmd, plan.status());
  v1::StudySpec proto;
  api::StudySpecToProto(spec, &proto);
  StudyRow row;
  row.id = plan->id;
  row.spec_json = api::ProtoToJson(proto);
  row.origin = "client";
  row.state = "running";
  auto created = store.CreateIfAbsent(row);
  if (!created.ok()) return ReportError(cmd, created.status());
  const std::string servers = a.local ? "local" : absl::StrJoin(a.servers, ",");
  if (Status s = store.SetClient(plan->id, servers, out_dir); !s.ok()) return ReportError(cmd, s);
  if (!a.quiet) {
    // The members axis is named for an ensemble study only.
    const std::string members =
        spec.members.empty() ? "" : absl::StrFormat(" x %d members", spec.members.size());
    std::cerr << absl::StrFormat(
        "study %s: %d departures%s x %d factors x %d grids; %d departures to solve%s\n", plan->id,
        DepartureCount(spec.schedule), members, spec.factors.size(), spec.ladder_nm.size(),
        plan->todo.size(),
        a.local ? " in process" : " on " + (servers.empty() ? "localhost:50051" : servers));
  }
  const int64_t total = plan->stored_solves + int64_t(plan->todo.size()) *
                                                  SamplesPerDeparture(spec) *
                                                  int64_t(spec.ladder_nm.size());
  Progress progress(total, plan->stored_solves, a.quiet);
  const auto t0 = Clock::now();
  Status s = absl::OkStatus();
  if (!plan->todo.empty()) {
    if (a.local) {
      const std::string data_dir = a.data_dir.empty() ? DefaultDataDir() : a.data_dir;
      const int threads =
          a.parallel > 0 ? a.parallel : int(std::max(1u, std::thread::hardware_concurrency()));
      s = RunLocal(*plan, store, data_dir, threads, progress, total);
    } else {
      s = RunRemote(*plan, store, a, progress, total);
    }
  }
  progress.Finish();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!a.quiet) {
    std::cerr << absl::StrFormat(
        "solved %d new solves in %.1f s (%.1f solves/s)\n", progress.done() - plan->stored_solves,
        seconds, seconds > 0 ? double(progress.done() - plan->stored_solves) / seconds : 0.0);
  }
  (void)store.SetState(plan->id, s.ok() ? "done" : "partial",
                       s.ok() ? "" : std::string(s.message()));
  auto samples = store.Load(plan->id);
  if (!samples.ok()) return ReportError(cmd, samples.status());
  // A failed run with nothing stored has no statistics or figures to show.
  if (s.ok() || !samples->empty()) {
    if (Status w = WriteOutputs(spec, plan->id, *samples, out_dir, a.quiet); !w.ok()) {
      return ReportError(cmd, w);
    }
  }
  if (!s.ok()) {
    const int code = ReportError(cmd, s);
    std::cerr << "  what was solved is stored; continue with: wxroute study resume " << plan->id
              << (a.store.empty() ? "" : " --store " + a.store) << "\n";
    return code;
  }
  return kExitOk;
}

StatusOr<std::pair<StudySpec, StudyRow>> LoadStored(StudyStore& store, const std::string& id) {
  auto row = store.Get(id);
  if (!row.ok()) return row.status();
  auto spec = api::StudySpecFromStoredJson(row->spec_json);
  if (!spec.ok()) return spec.status();
  if (Status s = api::CheckStoredStudySpec(*spec); !s.ok()) return s;
  return std::make_pair(*spec, *row);
}

}  // namespace

std::shared_ptr<StudyArgs> AddStudyCommands(CLI::App& app) {
  auto a = std::make_shared<StudyArgs>();
  CLI::App* c = app.add_subcommand(
      "study",
      "An uncertainty study: departures x performance factors x grids, with statistics "
      "and figures");
  a->run = c;
  c->add_option("--from", a->from, "Start LAT,LON");
  c->add_option("--to", a->to, "Finish LAT,LON");
  c->add_option("--depart-from", a->depart_from, "First departure, UTC (2000-07-01T00:00Z)");
  c->add_option("--depart-to", a->depart_to, "Last departure at or before this, UTC");
  c->add_option("--every", a->every, "Interval between departures: 6h, 90m, 1d")
      ->capture_default_str();
  c->add_option("--factors", a->factors,
                "Performance factors: FROM:TO:STEP or a list (default 0.5:1.5:0.05)");
  c->add_option("--ladder", a->ladder,
                "Grid spacings d_n in nm, finest first (default 10,12.5,15,17.5,20; 10,15,20 "
                "with --lattice paper)");
  c->add_option("--lattice", a->lattice,
                "converging (docs/lattice.md) or paper (the paper's lattice and arcs)")
      ->capture_default_str();
  c->add_option("--arcs", a->arcs,
                "hull (tack or gybe within an arc) or paper (one heading); default: the "
                "lattice's");
  c->add_option("--estimator", a->estimator,
                "least_squares (4 or more grids) or gci3 (Celik's GCI of the 3 finest); default: "
                "least_squares with 4 or more grids, gci3 with 3");
  c->add_option("--weather", a->weather, "Dataset id (or manifest/generated spec with --local)");
  c->add_option("--polar", a->polar, "Polar id")->capture_default_str();
  c->add_option("--land", a->land, "Coastline resolution c|l|i|h|f or off")->capture_default_str();
  c->add_option("--time-interp", a->interp, "linear or nearest")->capture_default_str();
  c->add_option(
      "--adaptive-gci", a->adaptive_gci,
      "Refine (d_n <- 0.75 d_n) until the error bar over the voyage time (GCI_fine with 3 "
      "grids) is below this fraction (e.g. 0.005)");
  c->add_option("--adaptive-max-arcs", a->adaptive_max_arcs, "Arc budget per grid when refining");
  c->add_flag("--ensemble", a->ensemble,
              "Departure planning: solve every departure on each member of the --weather "
              "ensemble (all, or --members); rank departures by P50 and P90 arrival");
  c->add_option("--members", a->members,
                "Ensemble member numbers N,M,... (implies --ensemble; default all)");
  c->add_option("--perf-fraction", a->perf_fraction,
                "The budget's performance term: V_t at P = 1 -+ F, both among --factors (default "
                "0.05 when 0.95 and 1.05 are)");
  c->add_option("--shard", a->shard, "Only departures with index % COUNT == INDEX (INDEX/COUNT)");
  c->add_option("--out", a->out, "Write the CSV tables and SVG figures here");
  AddExecutionOptions(c, a.get());
  a->resume = c->add_subcommand("resume", "Solve what a stored study is missing");
  a->resume->add_option("id", a->id, "Study id")->required();
  a->resume->add_option("--out", a->out, "Output folder (default: the study's)");
  a->resume->add_option("--shard", a->shard, "INDEX/COUNT");
  AddExecutionOptions(a->resume, a.get());
  a->show = c->add_subcommand("show", "Print a stored study's statistics and write its files");
  a->show->add_option("id", a->id, "Study id")->required();
  a->show->add_option("--out", a->out, "Output folder (default: the study's)");
  a->show->add_option("--store", a->store, "Local study store");
  a->show->add_flag("--quiet", a->quiet, "Only write the files");
  return a;
}

bool StudyCommandParsed(const StudyArgs& a) { return a.run && a.run->parsed(); }

int RunStudy(const StudyArgs& a) {
  const bool resume = a.resume->parsed(), show = a.show->parsed();
  const std::string cmd = resume ? "study resume" : show ? "study show" : "study";
  auto store = OpenStore(a.store);
  if (!store.ok()) return ReportError(cmd, store.status());
  if (resume || show) {
    auto stored = LoadStored(**store, a.id);
    if (!stored.ok()) return ReportError(cmd, stored.status());
    const auto& [spec, row] = *stored;
    const std::string out = a.out.empty() ? row.out_dir : a.out;
    if (show) {
      auto samples = (*store)->Load(a.id);
      if (!samples.ok()) return ReportError(cmd, samples.status());
      Status s = WriteOutputs(spec, a.id, *samples, out, a.quiet);
      return s.ok() ? kExitOk : ReportError(cmd, s);
    }
    StudyArgs args = a;
    if (args.servers.empty() && !args.local) {
      if (row.servers == "local") {
        args.local = true;
      } else if (!row.servers.empty()) {
        args.servers = absl::StrSplit(row.servers, ',');
      }
    }
    return Execute(cmd, spec, **store, args, out);
  }
  for (const auto& [value, name] : {std::pair{a.from, "--from"},
                                    {a.to, "--to"},
                                    {a.depart_from, "--depart-from"},
                                    {a.depart_to, "--depart-to"},
                                    {a.weather, "--weather"}}) {
    if (value.empty()) {
      return ReportError(cmd, InvalidArgument("%s is required (see wxroute study --help)", name));
    }
  }
  auto spec = SpecFromArgs(a);
  if (!spec.ok()) return ReportError(cmd, spec.status());
  return Execute(cmd, *spec, **store, a, a.out);
}

}  // namespace wxroute::cli
