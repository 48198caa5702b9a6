#include "api/study_convert.h"

#include <cmath>
#include <limits>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "api/ensemble_convert.h"
#include "api/json.h"
#include "api/set_if_finite.h"
#include "api/timestamps.h"

namespace wxroute::api {
namespace {

Status PointFrom(const char* field, bool present, const v1::LatLon& p, LatLon* out) {
  if (!present) {
    return InvalidArgument("%s is required: {\"lat\": -90..90, \"lon\": -180..360}", field);
  }
  if (!std::isfinite(p.lat()) || p.lat() < -90 || p.lat() > 90) {
    return InvalidArgument("%s.lat = %g is out of range; allowed: -90 to 90 degrees", field,
                           p.lat());
  }
  if (!std::isfinite(p.lon()) || p.lon() < -180 || p.lon() > 360) {
    return InvalidArgument("%s.lon = %g is out of range; allowed: -180 to 360 degrees", field,
                           p.lon());
  }
  *out = {p.lat(), p.lon()};
  return absl::OkStatus();
}

}  // namespace

namespace {

// The conversion alone: field presence and what cannot be represented, no study checks.
StatusOr<StudySpec> ConvertStudySpec(const v1::StudySpec& in) {
  StudySpec s;
  // The member count first: nothing else is looked at for a list over the bound.
  if (in.members_size() > kMaxStudyMembers) {
    return InvalidArgument("members lists %d member numbers; at most %d are allowed in one study",
                           in.members_size(), kMaxStudyMembers);
  }
  if (in.ensemble() && in.members_size() == 0) {
    return absl::InvalidArgumentError(
        "ensemble asks for every member of dataset_id, but none were filled in; give the member "
        "numbers (members) or a dataset with members");
  }
  s.members.assign(in.members().begin(), in.members().end());
  if (in.has_performance_fraction()) s.performance_fraction = in.performance_fraction();
  if (Status st = PointFrom("start", in.has_start(), in.start(), &s.start); !st.ok()) return st;
  if (Status st = PointFrom("finish", in.has_finish(), in.finish(), &s.finish); !st.ok()) {
    return st;
  }
  if (!in.has_depart_from() || !in.has_depart_to()) {
    return absl::InvalidArgumentError(
        "depart_from and depart_to are required: RFC 3339 UTC times such as "
        "\"1985-01-01T00:00:00Z\"");
  }
  s.schedule.from_hours = ToEpochHours(in.depart_from());
  s.schedule.to_hours = ToEpochHours(in.depart_to());
  s.schedule.every_hours = in.every_hours() == 0 ? 6.0 : in.every_hours();
  s.factors.assign(in.factors().begin(), in.factors().end());
  s.ladder_nm.assign(in.ladder_nm().begin(), in.ladder_nm().end());
  if (in.dataset_id().empty()) {
    return absl::InvalidArgumentError(
        "dataset_id is required: a dataset id (see ListDatasets) or a generated spec");
  }
  s.weather = in.dataset_id();
  s.polar = in.polar_id().empty() ? "boeck-v2" : in.polar_id();
  const v1::RouteOptions& o = in.options();
  if (!std::isfinite(o.half_width_nm()) || o.half_width_nm() < 0) {
    return InvalidArgument("options.half_width_nm = %g is not allowed; use > 0, or 0 for default",
                           o.half_width_nm());
  }
  if (o.half_width_nm() > 0) s.half_width_nm = o.half_width_nm();
  s.time_interpolation = o.time_interpolation() == v1::TIME_INTERPOLATION_NEAREST
                             ? TimeInterpolation::kNearest
                             : TimeInterpolation::kLinear;
  s.use_waves = !o.no_waves();
  s.use_currents = !o.no_currents();
  if (o.land_resolution() == "off") {
    s.land.reset();
  } else if (!o.land_resolution().empty()) {
    auto r = ParseCoastResolution(o.land_resolution());
    if (!r.ok()) {
      return absl::InvalidArgumentError("options.land_resolution: " +
                                        std::string(r.status().message()));
    }
    s.land = *r;
  }
  if (o.max_snap_nm() != 0) s.max_snap_nm = o.max_snap_nm();
  if (!o.lattice().empty()) {
    auto lattice = ParseLattice(o.lattice());
    if (!lattice.ok()) {
      return absl::InvalidArgumentError("options.lattice: " +
                                        std::string(lattice.status().message()));
    }
    s.lattice = *lattice;
  }
  switch (o.arc_model()) {
    case v1::ARC_MODEL_UNSPECIFIED:
      break;  // the lattice's
    case v1::ARC_MODEL_HULL:
      s.arc_model = ArcModel::kHull;
      break;
    case v1::ARC_MODEL_PAPER:
      s.arc_model = ArcModel::kPaper;
      break;
    default:
      return InvalidArgument(
          "options.arc_model = %d is not allowed; use ARC_MODEL_HULL (1), ARC_MODEL_PAPER (2) or "
          "leave it out (the lattice's)",
          int(o.arc_model()));
  }
  if (!in.estimator().empty()) {
    auto estimator = ParseErrorEstimator(in.estimator());
    if (!estimator.ok()) {
      return absl::InvalidArgumentError("estimator: " + std::string(estimator.status().message()));
    }
    s.estimator = *estimator;
  }
  const v1::AdaptiveRefinement& a = in.adaptive();
  s.adaptive.enabled = a.enabled();
  if (a.target_gci() != 0) s.adaptive.target_gci = a.target_gci();
  if (a.max_arcs() != 0) s.adaptive.max_arcs = a.max_arcs();
  if (a.max_refinements() != 0) s.adaptive.max_refinements = a.max_refinements();
  return NormalizedStudySpec(s);
}

}  // namespace

StatusOr<StudySpec> StudySpecFromProto(const v1::StudySpec& in, const StudyLimits& limits) {
  auto s = ConvertStudySpec(in);
  if (!s.ok()) return s.status();
  if (Status st = ValidateStudySpec(*s, limits); !st.ok()) return st;
  return s;
}

Status CheckStoredStudySpec(const StudySpec& spec) {
  StudyLimits limits;
  limits.max_solves = std::numeric_limits<int64_t>::max();  // checked when it was created
  if (Status s = ValidateStudySpec(spec, limits); !s.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the stored study fails the checks a new study must pass, so it is not run: ",
                     s.message()));
  }
  return absl::OkStatus();
}

StatusOr<StudySpec> StudySpecFromStoredJson(const std::string& json) {
  v1::StudySpec proto;
  if (Status s = JsonToProto(json, &proto); !s.ok()) return s;
  // Rows stored before the converging lattice existed name no lattice: they were computed on
  // the paper's (new rows always name theirs).
  if (proto.options().lattice().empty()) proto.mutable_options()->set_lattice("paper");
  return ConvertStudySpec(proto);
}

void StudySpecToProto(const StudySpec& s, v1::StudySpec* out) {
  out->mutable_start()->set_lat(s.start.lat_deg);
  out->mutable_start()->set_lon(s.start.lon_deg);
  out->mutable_finish()->set_lat(s.finish.lat_deg);
  out->mutable_finish()->set_lon(s.finish.lon_deg);
  *out->mutable_depart_from() = ToTimestamp(s.schedule.from_hours);
  *out->mutable_depart_to() = ToTimestamp(s.schedule.to_hours);
  out->set_every_hours(s.schedule.every_hours);
  for (double f : s.factors) out->add_factors(f);
  for (double d : s.ladder_nm) out->add_ladder_nm(d);
  out->set_dataset_id(s.weather);
  out->set_polar_id(s.polar);
  v1::RouteOptions* o = out->mutable_options();
  if (s.half_width_nm) o->set_half_width_nm(*s.half_width_nm);
  if (s.time_interpolation == TimeInterpolation::kNearest) {
    o->set_time_interpolation(v1::TIME_INTERPOLATION_NEAREST);
  }
  o->set_no_waves(!s.use_waves);
  o->set_no_currents(!s.use_currents);
  o->set_land_resolution(s.land ? CoastResolutionLetter(*s.land) : "off");
  o->set_max_snap_nm(s.max_snap_nm);
  o->set_lattice(LatticeName(s.lattice));
  // Only a non-default arc model or estimator is written (NormalizedStudySpec clears defaults),
  // so the stored form of a default study is what it was before these fields existed.
  if (s.arc_model) {
    o->set_arc_model(*s.arc_model == ArcModel::kPaper ? v1::ARC_MODEL_PAPER : v1::ARC_MODEL_HULL);
  }
  if (s.estimator) out->set_estimator(std::string(ErrorEstimatorName(*s.estimator)));
  for (int m : s.members) out->add_members(m);
  if (s.performance_fraction) out->set_performance_fraction(*s.performance_fraction);
  if (s.adaptive.enabled) {
    v1::AdaptiveRefinement* a = out->mutable_adaptive();
    a->set_enabled(true);
    a->set_target_gci(s.adaptive.target_gci);
    a->set_max_arcs(s.adaptive.max_arcs);
    a->set_max_refinements(s.adaptive.max_refinements);
  }
}

void StudySampleToProto(const StudySpec& spec, const StudySample& s, v1::StudySample* out) {
  const SampleBar bar = ComputeSampleBar(s, StudyEstimator(spec));
  out->set_estimator(std::string(ErrorEstimatorName(bar.estimator)));
  SetIfFinite(bar.half_width_hours, [&](double v) { out->set_half_width_hours(v); });
  out->set_bar_class(BarClassName(bar.bar_class));
  out->set_no_bar(NoBarReasonName(bar.no_bar));
  if (bar.fit != ErrorFit::kNone) out->set_fit(std::string(ErrorFitName(bar.fit)));
  if (!spec.members.empty()) {
    out->set_member_index(s.member);
    if (s.member >= 0 && size_t(s.member) < spec.members.size()) {
      out->set_member(spec.members[size_t(s.member)]);
    }
  }
  out->set_departure(s.departure);
  *out->mutable_departure_time() = ToTimestamp(DepartureHours(spec.schedule, s.departure));
  out->set_factor_index(s.factor);
  if (s.factor >= 0 && size_t(s.factor) < spec.factors.size()) {
    out->set_factor(spec.factors[size_t(s.factor)]);
  }
  for (const StudyGridResult& g : s.grids) {
    v1::StudyGrid* p = out->add_grids();
    p->set_dn_nm(g.dn_nm);
    p->set_reachable(g.reachable);
    if (g.reachable) p->set_voyage_hours(g.voyage_hours);
    p->set_arcs(g.arcs);
    p->set_solve_ms(g.solve_ms);
  }
  out->set_stop(RefineStopName(s.stop));
  out->set_error(s.error);
  if (auto gci = SampleGci(s); gci.ok()) {
    out->set_convergence(std::string(ConvergenceCaseName(gci->convergence)));
    SetIfFinite(gci->gci_fine, [&](double v) { out->set_gci_fine(v); });
  }
}

StudySample StudySampleFromProto(const v1::StudySample& in) {
  StudySample s;
  s.departure = in.departure();
  s.factor = in.factor_index();
  s.member = in.member_index();
  for (const v1::StudyGrid& g : in.grids()) {
    StudyGridResult r;
    r.dn_nm = g.dn_nm();
    r.reachable = g.reachable() && g.has_voyage_hours();
    r.voyage_hours = r.reachable ? g.voyage_hours() : std::numeric_limits<double>::infinity();
    r.arcs = g.arcs();
    r.solve_ms = g.solve_ms();
    s.grids.push_back(r);
  }
  for (RefineStop stop : {RefineStop::kNone, RefineStop::kTargetMet, RefineStop::kArcBudget,
                          RefineStop::kMaxRefinements, RefineStop::kNoRoute, RefineStop::kError}) {
    if (in.stop() == RefineStopName(stop)) s.stop = stop;
  }
  s.error = in.error();
  return s;
}

void StudyStatisticsToProto(const StudyStatistics& st, bool full, v1::StudyStatistics* out) {
  SetIfFinite(st.reference_factor, [&](double v) { out->set_reference_factor(v); });
  for (const FactorStatistics& f : st.factors) {
    v1::FactorStatistics* p = out->add_factors();
    p->set_factor(f.factor);
    p->set_n(int32_t(f.n));
    p->set_unreachable(int32_t(f.unreachable));
    p->set_failed(int32_t(f.failed));
    SetIfFinite(f.mean_hours, [&](double v) { p->set_mean_hours(v); });
    SetIfFinite(f.sd_hours, [&](double v) { p->set_sd_hours(v); });
    SetIfFinite(f.min_hours, [&](double v) { p->set_min_hours(v); });
    SetIfFinite(f.max_hours, [&](double v) { p->set_max_hours(v); });
    SetIfFinite(f.nondim_mean, [&](double v) { p->set_nondim_mean(v); });
    SetIfFinite(f.nondim_sd, [&](double v) { p->set_nondim_sd(v); });
    p->set_nondim_n(int32_t(f.nondim_n));
    SetIfFinite(f.mean_gci_fine, [&](double v) { p->set_mean_gci_fine(v); });
    SetIfFinite(f.mean_error_hours, [&](double v) { p->set_mean_numerical_error_hours(v); });
    p->set_bar_n(int32_t(f.bar_n));
    SetIfFinite(f.mean_half_width_hours, [&](double v) { p->set_mean_half_width_hours(v); });
    SetIfFinite(f.mean_half_width_fraction, [&](double v) { p->set_mean_half_width_fraction(v); });
  }
  if (full) {
    for (const DepartureStatistics& d : st.departures) {
      v1::DepartureStatistics* p = out->add_departures();
      p->set_departure(int32_t(d.index));
      *p->mutable_time() = ToTimestamp(d.departure_hours);
      SetIfFinite(d.reference_hours, [&](double v) { p->set_reference_hours(v); });
      if (d.has_gci_analysis) {
        p->set_convergence(std::string(ConvergenceCaseName(d.convergence)));
      }
      SetIfFinite(d.order, [&](double v) { p->set_order(v); });
      SetIfFinite(d.gci_fine, [&](double v) { p->set_gci_fine(v); });
      SetIfFinite(d.extrapolated_hours, [&](double v) { p->set_extrapolated_hours(v); });
      SetIfFinite(d.error_hours, [&](double v) { p->set_numerical_error_hours(v); });
      if (d.has_bar) {
        p->set_estimator(std::string(ErrorEstimatorName(d.bar.estimator)));
        SetIfFinite(d.bar.half_width_hours, [&](double v) { p->set_half_width_hours(v); });
        SetIfFinite(d.bar.extrapolated_hours, [&](double v) { p->set_bar_extrapolated_hours(v); });
        p->set_bar_class(BarClassName(d.bar.bar_class));
        p->set_no_bar(NoBarReasonName(d.bar.no_bar));
        if (d.bar.fit != ErrorFit::kNone) p->set_fit(std::string(ErrorFitName(d.bar.fit)));
        SetIfFinite(d.bar.order, [&](double v) { p->set_fit_order(v); });
      }
    }
  }
  const StudySummary& s = st.summary;
  v1::GciSummary* g = out->mutable_gci();
  g->set_departures(int32_t(s.departures_with_gci));
  SetIfFinite(s.monotone_order_above_one_share,
              [&](double v) { g->set_share_monotone_order_above_1(v); });
  for (int c = 0; c < kConvergenceCaseCount; ++c) {
    (*g->mutable_cases())[std::string(ConvergenceCaseName(static_cast<ConvergenceCase>(c)))] =
        int32_t(s.convergence_counts[size_t(c)]);
  }
  SetIfFinite(s.mean_gci_fine, [&](double v) { g->set_mean_gci_fine(v); });
  SetIfFinite(s.median_gci_fine, [&](double v) { g->set_median_gci_fine(v); });
  SetIfFinite(s.mean_error_hours, [&](double v) { g->set_mean_numerical_error_hours(v); });
  SetIfFinite(s.mean_hours, [&](double v) { g->set_mean_hours(v); });
  g->set_departures_trusted(int32_t(s.departures_trusted));
  SetIfFinite(s.trusted_mean_gci_fine, [&](double v) { g->set_trusted_mean_gci_fine(v); });
  SetIfFinite(s.trusted_median_gci_fine, [&](double v) { g->set_trusted_median_gci_fine(v); });
  SetIfFinite(s.trusted_mean_error_hours,
              [&](double v) { g->set_trusted_mean_numerical_error_hours(v); });
  v1::ErrorBarSummary* e = out->mutable_error_bars();
  e->set_estimator(std::string(ErrorEstimatorName(s.estimator)));
  e->set_departures(int32_t(s.departures_with_bar_analysis));
  e->set_departures_with_bar(int32_t(s.departures_with_bar));
  for (int c = 0; c < kBarClassCount; ++c) {
    if (s.bar_class_counts[size_t(c)] == 0) continue;
    (*e->mutable_classes())[BarClassName(static_cast<BarClass>(c))] =
        int32_t(s.bar_class_counts[size_t(c)]);
  }
  for (size_t f = 1; f < s.fit_counts.size(); ++f) {
    if (s.fit_counts[f] == 0) continue;
    (*e->mutable_fits())[std::string(ErrorFitName(static_cast<ErrorFit>(f)))] =
        int32_t(s.fit_counts[f]);
  }
  e->set_fits_weighted(int32_t(s.fit_weighted));
  SetIfFinite(s.mean_half_width_hours, [&](double v) { e->set_mean_half_width_hours(v); });
  SetIfFinite(s.median_half_width_hours, [&](double v) { e->set_median_half_width_hours(v); });
  SetIfFinite(s.mean_half_width_fraction, [&](double v) { e->set_mean_half_width_fraction(v); });
  SetIfFinite(s.median_half_width_fraction,
              [&](double v) { e->set_median_half_width_fraction(v); });
  e->set_departures_trusted(int32_t(s.departures_bar_trusted));
  SetIfFinite(s.trusted_mean_half_width_fraction,
              [&](double v) { e->set_trusted_mean_half_width_fraction(v); });
  SetIfFinite(s.trusted_median_half_width_fraction,
              [&](double v) { e->set_trusted_median_half_width_fraction(v); });
  SetIfFinite(s.trusted_mean_half_width_hours,
              [&](double v) { e->set_trusted_mean_half_width_hours(v); });
  for (int r = 0; r < kNoBarReasonCount; ++r) {
    if (s.samples_no_bar[size_t(r)] == 0) continue;
    (*e->mutable_samples_no_bar())[NoBarReasonName(static_cast<NoBarReason>(r))] =
        int32_t(s.samples_no_bar[size_t(r)]);
  }
  out->set_samples_expected(s.samples_expected);
  out->set_samples_present(s.samples_present);
  out->set_samples_failed(s.samples_failed);
}

void EnsembleStatisticsToProto(const EnsembleStudyStatistics& st, bool full,
                               v1::EnsembleStudyStatistics* out) {
  for (int m : st.member_numbers) out->add_members(m);
  out->set_performance_fraction(st.performance_fraction);
  const size_t shown = full ? std::numeric_limits<size_t>::max() : 20;
  std::set<size_t> rows;
  for (size_t k = 0; k < st.by_p50.size() && k < shown; ++k) {
    out->add_by_p50(int32_t(st.departures[st.by_p50[k]].index));
    rows.insert(st.by_p50[k]);
  }
  for (size_t k = 0; k < st.by_p90.size() && k < shown; ++k) {
    out->add_by_p90(int32_t(st.departures[st.by_p90[k]].index));
    rows.insert(st.by_p90[k]);
  }
  if (full) {
    for (size_t i = 0; i < st.departures.size(); ++i) rows.insert(i);
  }
  const int control = st.member_numbers.empty() ? 0 : st.member_numbers[size_t(st.control_member)];
  for (size_t i : rows) {
    const EnsembleDepartureStatistics& d = st.departures[i];
    v1::EnsembleDepartureStatistics* p = out->add_departures();
    p->set_departure(int32_t(d.index));
    *p->mutable_departure_time() = ToTimestamp(d.departure_hours);
    ArrivalToProto(d.arrival, d.departure_hours, p->mutable_arrival());
    for (const MemberArrival& m : d.members) {
      if (!m.present || m.arrived) continue;
      v1::MemberNotArrived* n = p->mutable_arrival()->add_not_arrived();
      n->set_number(m.number);
      n->set_reason(m.why);
    }
    SetIfFinite(d.p90_arrival_hours, [&](double v) { *p->mutable_p90_eta() = ToTimestamp(v); });
    p->set_rank_p50(d.rank_p50);
    p->set_rank_p90(d.rank_p90);
    BudgetToProto(d.budget, d.performance_low_hours, d.performance_high_hours, control,
                  p->mutable_budget());
  }
  BudgetToProto(st.summary, std::numeric_limits<double>::quiet_NaN(),
                std::numeric_limits<double>::quiet_NaN(), control, out->mutable_summary());
}

}  // namespace wxroute::api
