// Departure planning under forecast uncertainty (docs/ensembles.md, "Departure planning"): the
// statistics of a study over departures x ensemble members (x performance factors). For each
// departure, at P = 1, the members' arrival distribution (core/ensemble's ArrivalStatistics:
// type-7 percentiles, members that do not arrive counted as later than any that does), the
// members that do not arrive and why, and the uncertainty budget (core/ensemble's MakeBudget):
// numerical (the median of the members' error bars), performance (the control member's V_t at
// P = 1 - f and 1 + f, from the study's factors) and weather (half the P10-P90 range). Departures
// ranked by P50 and by P90 arrival. Pure functions, safe from any thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/ensemble/ensemble.h"
#include "core/study/study.h"
#include "core/study/study_figures.h"

namespace wxroute {

// One member of one departure at P = 1.
struct MemberArrival {
  int32_t member = 0;    // index into spec.members
  int number = 0;        // its member number
  bool present = false;  // a sample is stored
  bool arrived = false;
  double voyage_hours = 0;      // the finest grid's; +inf when it did not arrive
  double half_width_hours = 0;  // its error bar (ComputeSampleBar); NaN when none
  std::string why;              // why it did not arrive (or is missing); "" when it arrived
};

struct EnsembleDepartureStatistics {
  int64_t index = 0;                   // into the schedule
  double departure_hours = 0;          // epoch hours, UTC
  int members_present = 0;             // members with a P = 1 sample stored
  std::vector<MemberArrival> members;  // every member of the spec, in its order
  ArrivalDistribution arrival;         // of the present members' voyage times (hours)
  // Arrival times, epoch hours: the departure plus P50 / P90 voyage time; NaN when missing.
  double p50_arrival_hours = 0, p90_arrival_hours = 0;
  // The control member (number 0, else the lowest number) at P = 1 - f and 1 + f; NaN when f is
  // 0 or either did not arrive.
  double performance_low_hours = 0, performance_high_hours = 0;
  UncertaintyBudget budget;
  // 1-based ranks over the departures with the percentile (earliest arrival first; ties by
  // departure); 0 when unranked.
  int rank_p50 = 0, rank_p90 = 0;
};

struct EnsembleStudyStatistics {
  std::vector<int> member_numbers;            // spec.members
  int32_t nominal_factor = -1;                // index of P = 1 in spec.factors
  double performance_fraction = 0;            // f (StudyPerformanceFraction)
  int32_t low_factor = -1, high_factor = -1;  // indices of 1 - f and 1 + f; -1 when f is 0
  int32_t control_member = 0;                 // index into spec.members
  std::vector<EnsembleDepartureStatistics> departures;  // with any sample, by index
  // Positions in `departures`, best first; departures without the percentile are left out.
  std::vector<size_t> by_p50, by_p90;
  // Over departures: the median of each term of the departures' budgets (NaN terms left out),
  // the dominant of those, and a verdict.
  UncertaintyBudget summary;
  int64_t samples_ignored = 0;  // indices outside the spec, or repeats
};

// The statistics of an ensemble study (spec.members not empty). `spec` is normalised.
EnsembleStudyStatistics ComputeEnsembleStudyStatistics(const StudySpec& spec,
                                                       const std::vector<StudySample>& samples);

// The samples of one member (index into spec.members): what the deterministic statistics
// (ComputeStudyStatistics) read for an ensemble study, the control member's.
std::vector<StudySample> MemberSamples(const std::vector<StudySample>& samples, int32_t member);

// Tables (CSV as study_figures.h):
//  ranking: rank_p50,rank_p90,departure,departure_utc,members,arrived,mean_hours,sd_hours,
//           p10_hours,p50_hours,p90_hours,p50_arrival_utc,p90_arrival_utc (by P50 rank, then the
//           unranked by departure)
//  members: departure,departure_utc,member,number,arrived,voyage_hours,half_width_hours,why
//  budget:  departure,departure_utc,numerical_hours,performance_hours,weather_hours,dominant,
//           performance_fraction,performance_low_hours,performance_high_hours, then a last row
//           with departure "summary"
std::string EnsembleRankingCsv(const EnsembleStudyStatistics& stats);
std::string EnsembleMembersCsv(const EnsembleStudyStatistics& stats);
std::string EnsembleBudgetCsv(const EnsembleStudyStatistics& stats);
// Lines of text for people: the ranking by P50 and by P90 (at most `top` each), the members that
// do not arrive, and the budget summary.
std::string EnsembleReportText(const EnsembleStudyStatistics& stats, int top = 10);

// The figure "arrival_by_departure": for each departure, its members' voyage times (points),
// the P10-P90 bar and the P50 mark, against the departure time (hours from the first).
StudyFigure EnsembleArrivalFigure(const StudySpec& spec, const EnsembleStudyStatistics& stats,
                                  const FigureOptions& options = {});

}  // namespace wxroute
