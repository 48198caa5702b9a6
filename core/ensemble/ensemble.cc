#include "core/ensemble/ensemble.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <set>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/common/units.h"
#include "core/geodesy/great_circle.h"

namespace wxroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The corridor is widened by this much on every side, so that a route point on its edge is
// inside after the round trip through latitude and longitude.
constexpr double kCorridorMarginNm = 0.01;

// Type 7 percentile of sorted values (+inf for members that did not arrive); nullopt when it
// needs one of those.
std::optional<double> Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::nullopt;
  const double h = double(sorted.size() - 1) * p;
  const size_t lo = size_t(std::floor(h));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double frac = h - double(lo);
  if (!std::isfinite(sorted[lo])) return std::nullopt;
  if (frac == 0) return sorted[lo];
  if (!std::isfinite(sorted[hi])) return std::nullopt;
  return sorted[lo] + frac * (sorted[hi] - sorted[lo]);
}

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The frame of the great circle from a to b: along-track angle from a, cross-track angle (to
// the left of the track positive), both in radians.
struct TrackFrame {
  Vec3 s, t, n;
  TrackFrame(const LatLon& a, const LatLon& b) {
    s = VecFromLatLon(a);
    const Vec3 f = VecFromLatLon(b);
    n = {s[1] * f[2] - s[2] * f[1], s[2] * f[0] - s[0] * f[2], s[0] * f[1] - s[1] * f[0]};
    double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 1e-12)) {  // a == b or antipodal: any perpendicular pole
      n = std::fabs(s[2]) < 0.9 ? Vec3{-s[1], s[0], 0} : Vec3{0, -s[2], s[1]};
      len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
    for (double& x : n) x /= len;
    t = {n[1] * s[2] - n[2] * s[1], n[2] * s[0] - n[0] * s[2], n[0] * s[1] - n[1] * s[0]};
  }
  static double Dot(const Vec3& a, const Vec3& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  }
  void ToFrame(const LatLon& p, double* along, double* cross) const {
    const Vec3 v = VecFromLatLon(p);
    *along = std::atan2(Dot(v, t), Dot(v, s));
    *cross = std::asin(std::clamp(Dot(v, n), -1.0, 1.0));
  }
  LatLon FromFrame(double along, double cross) const {
    const double cc = std::cos(cross), sc = std::sin(cross);
    const double ca = std::cos(along), sa = std::sin(along);
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = cc * (ca * s[i] + sa * t[i]) + sc * n[i];
    return LatLonFromVec(v);
  }
};

Status CheckEnsemble(const std::vector<EnsembleMember>& members, const EnsembleOptions& options) {
  if (members.empty() || members.size() > size_t(kMaxEnsembleMembers)) {
    return InvalidArgument("an ensemble has %d members; 1 to %d are allowed", members.size(),
                           kMaxEnsembleMembers);
  }
  if (options.threads < 1 || options.threads > 64) {
    return InvalidArgument("ensemble threads %d is not allowed; use 1 to 64", options.threads);
  }
  if (!(options.performance_fraction >= 0 && options.performance_fraction <= 0.5)) {
    return InvalidArgument(
        "performance fraction %g is not allowed; it is a fraction from 0 to 0.5 (0.05 = P "
        "+-5 %%)",
        options.performance_fraction);
  }
  std::set<int> seen;
  for (size_t i = 0; i < members.size(); ++i) {
    const EnsembleMember& m = members[i];
    if (m.number < 0 || m.number > 999) {
      return InvalidArgument("member %d's number %d is not allowed; use 0 (control) to 999", i,
                             m.number);
    }
    if (!seen.insert(m.number).second) {
      return InvalidArgument("member number %d appears twice; each member once", m.number);
    }
    if (!m.weather) return InvalidArgument("member %d has no weather", m.number);
  }
  return absl::OkStatus();
}

MemberRoute FromResult(const EnsembleMember& member, const RouteResult& r) {
  MemberRoute out;
  out.number = member.number;
  out.label = member.label;
  out.reachable = r.route.reachable;
  out.voyage_hours = r.route.reachable ? r.route.voyage_hours : kInf;
  out.waypoints = r.route.waypoints;
  out.no_route = r.no_route;
  out.arcs_evaluated = r.route.stats.arcs_evaluated;
  if (r.error_bar) {
    out.arcs_evaluated = 0;
    for (const GridRun& g : r.error_bar->grids) out.arcs_evaluated += g.stats.arcs_evaluated;
  }
  out.half_width_hours = kNaN;
  if (r.error_bar) {
    out.half_width_hours = r.error_bar->half_width_hours;
    out.bar_verdict = r.error_bar->verdict;
  } else {
    out.bar_verdict = "no error bar was asked for";
  }
  return out;
}

}  // namespace

StatusOr<std::vector<EnsembleMember>> ChooseMembers(const std::string& dataset_id,
                                                    const std::vector<DatasetMember>& all,
                                                    const std::vector<int>& numbers) {
  if (numbers.size() > size_t(kMaxEnsembleMembers)) {
    return InvalidArgument(
        "members lists %d member numbers; at most %d are allowed in one ensemble request",
        numbers.size(), kMaxEnsembleMembers);
  }
  if (all.empty()) {
    return InvalidArgument(
        "dataset %s is not an ensemble (it has no members); an ensemble route needs a dataset "
        "with members (docs/ensembles.md)",
        dataset_id);
  }
  std::vector<EnsembleMember> out;
  if (numbers.empty()) {
    if (all.size() > size_t(kMaxEnsembleMembers)) {
      return InvalidArgument(
          "dataset %s has %d members; at most %d can be solved at once: choose them by number",
          dataset_id, all.size(), kMaxEnsembleMembers);
    }
    for (const DatasetMember& m : all) out.push_back({m.number, m.label, m.weather});
    return out;
  }
  std::set<int> seen;
  for (int number : numbers) {
    if (!seen.insert(number).second) {
      return InvalidArgument("members: %d appears twice; list each member once", number);
    }
    auto it = std::find_if(all.begin(), all.end(),
                           [&](const DatasetMember& m) { return m.number == number; });
    if (it == all.end()) {
      std::vector<std::string> have;
      for (const DatasetMember& m : all) have.push_back(std::to_string(m.number));
      return InvalidArgument("members: dataset %s has no member %d; its members are %s", dataset_id,
                             number, absl::StrJoin(have, ", "));
    }
    out.push_back({it->number, it->label, it->weather});
  }
  return out;
}

ArrivalDistribution ArrivalStatistics(const std::vector<double>& voyage_hours) {
  ArrivalDistribution d;
  d.members = int(voyage_hours.size());
  std::vector<double> sorted;
  std::vector<double> arrived;
  for (double h : voyage_hours) {
    const bool ok = std::isfinite(h);
    sorted.push_back(ok ? h : kInf);
    if (ok) arrived.push_back(h);
  }
  std::sort(sorted.begin(), sorted.end());
  d.arrived = int(arrived.size());
  d.mean_hours = d.sd_hours = d.earliest_hours = d.latest_hours = kNaN;
  if (!arrived.empty()) {
    double sum = 0;
    for (double h : arrived) sum += h;
    d.mean_hours = sum / double(arrived.size());
    d.earliest_hours = *std::min_element(arrived.begin(), arrived.end());
    d.latest_hours = *std::max_element(arrived.begin(), arrived.end());
  }
  if (arrived.size() >= 2) {
    double ss = 0;
    for (double h : arrived) ss += (h - d.mean_hours) * (h - d.mean_hours);
    d.sd_hours = std::sqrt(ss / double(arrived.size() - 1));
  }
  d.p10_hours = Percentile(sorted, 0.1);
  d.p50_hours = Percentile(sorted, 0.5);
  d.p90_hours = Percentile(sorted, 0.9);
  return d;
}

UncertaintyBudget MakeBudget(const std::vector<double>& member_half_widths_hours,
                             double performance_low_hours, double performance_high_hours,
                             double performance_fraction, const ArrivalDistribution& arrival) {
  UncertaintyBudget b;
  std::vector<double> widths;
  for (double w : member_half_widths_hours) {
    if (std::isfinite(w)) widths.push_back(w);
  }
  b.numerical_hours = Median(widths);
  b.performance_fraction = performance_fraction;
  b.performance_hours = performance_fraction > 0 && std::isfinite(performance_low_hours) &&
                                std::isfinite(performance_high_hours)
                            ? 0.5 * std::fabs(performance_low_hours - performance_high_hours)
                            : kNaN;
  b.weather_hours = arrival.p10_hours && arrival.p90_hours
                        ? 0.5 * (*arrival.p90_hours - *arrival.p10_hours)
                        : kNaN;
  ChooseDominant(&b);
  auto figure = [](double h) {
    return std::isfinite(h) ? absl::StrFormat("+-%.2f h", h) : std::string("none");
  };
  const std::string figures = absl::StrFormat(
      "numerical %s (median member error bar), performance %s (P +-%.3g %%), weather %s (half "
      "the P10-P90 range over %d members, %d arrived)",
      figure(b.numerical_hours), figure(b.performance_hours), 100 * performance_fraction,
      figure(b.weather_hours), arrival.members, arrival.arrived);
  b.verdict = b.dominant.empty() ? "no source could be quantified: " + figures
                                 : b.dominant + " dominates: " + figures;
  return b;
}

void ChooseDominant(UncertaintyBudget* b) {
  const std::pair<const char*, double> terms[] = {{"numerical", b->numerical_hours},
                                                  {"performance", b->performance_hours},
                                                  {"weather", b->weather_hours}};
  double best = -1;
  b->dominant.clear();
  for (const auto& [name, hours] : terms) {
    if (std::isfinite(hours) && hours > best) {
      best = hours;
      b->dominant = name;
    }
  }
}

std::vector<LatLon> RouteCorridor(const LatLon& start, const LatLon& finish,
                                  const std::vector<std::vector<LatLon>>& routes, int bins) {
  const TrackFrame frame(start, finish);
  std::vector<std::vector<std::pair<double, double>>> framed;
  double lo = kInf, hi = -kInf;
  for (const auto& route : routes) {
    auto& f = framed.emplace_back();
    for (const LatLon& p : route) {
      double a, c;
      frame.ToFrame(p, &a, &c);
      f.emplace_back(a, c);
      lo = std::min(lo, a);
      hi = std::max(hi, a);
    }
  }
  if (!(lo <= hi)) return {};
  bins = std::clamp(bins, 1, 1000);
  const double margin = kCorridorMarginNm / kEarthRadiusNm;
  lo -= margin;
  hi += margin;
  const double width = (hi - lo) / bins;
  std::vector<double> top(size_t(bins), -kInf), bottom(size_t(bins), kInf);
  auto bin_of = [&](double a) { return std::clamp(int((a - lo) / width), 0, bins - 1); };
  auto add = [&](int k, double c) {
    top[size_t(k)] = std::max(top[size_t(k)], c);
    bottom[size_t(k)] = std::min(bottom[size_t(k)], c);
  };
  for (const auto& f : framed) {
    for (size_t i = 0; i < f.size(); ++i) {
      add(bin_of(f[i].first), f[i].second);
      if (i + 1 == f.size()) continue;
      // Where the segment to the next point crosses a bin edge (c linear in a along it).
      auto [a0, c0] = f[i];
      auto [a1, c1] = f[i + 1];
      if (a1 < a0) std::swap(a0, a1), std::swap(c0, c1);
      for (int k = bin_of(a0) + 1; k <= bin_of(a1); ++k) {
        const double edge = lo + k * width;
        const double c = a1 > a0 ? c0 + (c1 - c0) * (edge - a0) / (a1 - a0) : c0;
        add(k - 1, c);
        add(k, c);
      }
    }
  }
  std::vector<LatLon> ring;
  for (int k = 0; k < bins; ++k) {
    if (top[size_t(k)] < bottom[size_t(k)])
      continue;  // no route passes (cannot happen between
                 // routes that start and end in the frame)
    ring.push_back(frame.FromFrame(lo + k * width, top[size_t(k)] + margin));
    ring.push_back(frame.FromFrame(lo + (k + 1) * width, top[size_t(k)] + margin));
  }
  for (int k = bins - 1; k >= 0; --k) {
    if (top[size_t(k)] < bottom[size_t(k)]) continue;
    ring.push_back(frame.FromFrame(lo + (k + 1) * width, bottom[size_t(k)] - margin));
    ring.push_back(frame.FromFrame(lo + k * width, bottom[size_t(k)] - margin));
  }
  if (!ring.empty()) ring.push_back(ring.front());
  return ring;
}

EnsembleRun::EnsembleRun(Router& router, const RouteRequest& request, const Polar& polar,
                         std::vector<EnsembleMember> members, const EnsembleOptions& options)
    : router_(router),
      request_(request),
      polar_(polar),
      members_(std::move(members)),
      options_(options),
      routes_(members_.size()),
      performance_{kNaN, kNaN},
      started_(std::chrono::steady_clock::now()) {}

StatusOr<std::unique_ptr<EnsembleRun>> EnsembleRun::Start(Router& router,
                                                          const RouteRequest& request,
                                                          const Polar& polar,
                                                          std::vector<EnsembleMember> members,
                                                          const EnsembleOptions& options) {
  if (Status s = CheckEnsemble(members, options); !s.ok()) return s;
  auto plan = Router::Plan(request);
  if (!plan.ok()) return plan.status();
  // Every member's ladder, and the fine grid twice more for the performance term.
  const int64_t fine = plan->grids.empty() ? 0 : plan->grids.front().arcs;
  const int64_t jobs_extra = options.performance_fraction > 0 ? 2 : 0;
  const double total =
      double(plan->total_arcs) * double(members.size()) + double(fine) * double(jobs_extra);
  if (!(options.max_total_arcs > 0) || total > double(options.max_total_arcs)) {
    return absl::ResourceExhaustedError(absl::StrFormat(
        "the ensemble would evaluate up to %.4g arcs (%d members x %.4g arcs each%s), over its "
        "budget of %.4g; use fewer members, a coarser grid (larger d_n) or a narrower half-width",
        total, members.size(), double(plan->total_arcs),
        jobs_extra ? absl::StrFormat(", plus 2 x %.4g for the performance term", double(fine))
                   : std::string(),
        double(options.max_total_arcs)));
  }
  std::sort(members.begin(), members.end(),
            [](const EnsembleMember& a, const EnsembleMember& b) { return a.number < b.number; });
  auto run = std::unique_ptr<EnsembleRun>(
      new EnsembleRun(router, request, polar, std::move(members), options));
  run->planned_arcs_ = int64_t(total);
  return run;
}

Status EnsembleRun::Run(size_t job, const CancelToken* cancel) {
  const size_t n = members_.size();
  if (job >= jobs()) return InvalidArgument("ensemble job %d of %d", job, jobs());
  const double f = options_.performance_fraction;
  // The control is the lowest number: members_ are sorted.
  const EnsembleMember& member = members_[job < n ? job : 0];
  RouteRequest r = request_;
  r.solve.threads = 1;
  if (job >= n) {
    r.error_bars = false;
    r.isochrone_every_hours = 0;
    r.solve.performance_scale *= job == n ? 1 - f : 1 + f;
  }
  StatusOr<RouteResult> result = router_.Solve(r, polar_, *member.weather, cancel);
  if (!result.ok() &&
      (absl::IsCancelled(result.status()) || absl::IsDeadlineExceeded(result.status()))) {
    return result.status();
  }
  if (job >= n) {
    if (result.ok() && result->route.reachable) performance_[job - n] = result->route.voyage_hours;
    return absl::OkStatus();
  }
  if (result.ok()) {
    routes_[job] = FromResult(member, *result);
  } else {
    Fail(job, std::string(result.status().message()));
  }
  return absl::OkStatus();
}

void EnsembleRun::Fail(size_t job, const std::string& why) {
  if (job >= members_.size()) return;  // a performance solve: the term is absent
  MemberRoute& m = routes_[job];
  m = MemberRoute{};
  m.number = members_[job].number;
  m.label = members_[job].label;
  m.error = why;
  m.voyage_hours = kInf;
  m.half_width_hours = kNaN;
  m.bar_verdict = "the member was not solved";
}

EnsembleResult EnsembleRun::Finish() {
  EnsembleResult out;
  std::vector<double> hours, widths;
  std::vector<std::vector<LatLon>> paths;
  for (const MemberRoute& m : routes_) {
    hours.push_back(m.voyage_hours);
    if (!m.reachable) continue;
    widths.push_back(m.half_width_hours);
    auto& path = paths.emplace_back();
    for (const Waypoint& w : m.waypoints) path.push_back(w.position);
  }
  const double f = options_.performance_fraction;
  out.arrival = ArrivalStatistics(hours);
  out.budget = MakeBudget(widths, performance_[0], performance_[1], f, out.arrival);
  out.performance_low_hours = performance_[0];
  out.performance_high_hours = performance_[1];
  out.performance_member = members_.empty() ? 0 : members_.front().number;
  out.corridor = RouteCorridor(request_.start, request_.finish, paths);
  out.members = std::move(routes_);
  routes_.clear();
  out.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
          .count();
  return out;
}

StatusOr<EnsembleResult> SolveEnsemble(Router& router, const RouteRequest& request,
                                       const Polar& polar,
                                       const std::vector<EnsembleMember>& members,
                                       const EnsembleOptions& options, const CancelToken* cancel) {
  auto run = EnsembleRun::Start(router, request, polar, members, options);
  if (!run.ok()) return run.status();
  EnsembleRun& e = **run;
  const size_t jobs = e.jobs();
  std::atomic<size_t> next{0};
  std::atomic<bool> halt{false};
  std::mutex mu;
  Status stopped = absl::OkStatus();
  auto work = [&] {
    for (size_t job; !halt.load() && (job = next.fetch_add(1)) < jobs;) {
      if (Status s = e.Run(job, cancel); !s.ok()) {
        std::lock_guard lock(mu);
        stopped = s;
        halt.store(true);
        return;
      }
    }
  };
  const size_t threads = std::min(size_t(options.threads), jobs);
  std::vector<std::thread> pool;
  for (size_t i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (!stopped.ok()) return stopped;
  return e.Finish();
}

}  // namespace wxroute
