// Figures and tables of an uncertainty study (docs/paper-method.md §5): SVG plots of the statistics
// (study_stats.h), each with the CSV of the numbers it draws, and the CSV tables of the raw
// results, the departures and the factors. A figure without data (a study in progress) is still
// a valid SVG that says "no data yet". Pure functions of their arguments, safe from any thread.
//
// CSV: a header row, comma-separated, '.' decimals, fixed precision (hours 4 decimals,
// fractions 6, percentages 4, d_n 3, solve times 1), empty fields for undefined values (NaN,
// no route), fields quoted (with "" for a quote) when they hold a comma, quote or line break.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/study/study.h"
#include "core/study/study_stats.h"

namespace wxroute {

struct FigureOptions {
  double width = 720;  // SVG size in px
  double height = 480;
  // The departure (schedule index) of `vt_vs_dn`; by default the first departure whose
  // reference-factor sample has at least three reachable grids.
  std::optional<int64_t> departure;
};

struct StudyFigure {
  std::string name;   // file stem: "vt_vs_factor", "nondim_vs_factor", "nondim_sd_vs_factor",
                      // "gci_vs_vt", "vt_vs_dn"
  std::string title;  // one line for people
  std::string svg;    // a complete SVG document
  std::string csv;    // the numbers drawn, one row per point
};

// The five figures, in the order of the names above:
//  vt_vs_factor:        mean V_t (h) against P, +-1 sd bars, min..max as a faint band;
//  nondim_vs_factor:    mean V_t(P)/V_t(P_ref) against P, +-1 sd bars;
//  nondim_sd_vs_factor: sd of V_t(P)/V_t(P_ref) (%) and mean GCI_fine (%) against P;
//  gci_vs_vt:           GCI_fine (%) against V_t (h), one point per departure at P_ref;
//  vt_vs_dn:            V_t (h) against d_n (nm) for one departure at P_ref, every grid of its
//                       ladder, with the study's estimator: the least-squares fit that gave the
//                       bar, phi_0 at d_n = 0 and +-U at the finest grid; or (gci3) the
//                       Richardson extrapolation (dashed) and +-GCI_fine V_1.
// `stats` is ComputeStudyStatistics(spec, samples).
std::vector<StudyFigure> MakeStudyFigures(const StudySpec& spec, const StudyStatistics& stats,
                                          const std::vector<StudySample>& samples,
                                          const FigureOptions& options = {});

// Every grid of every sample, sorted by departure, factor and grid order, one row each:
// departure,departure_utc,factor,grid,dn_nm,reachable,voyage_hours,arcs,solve_ms,stop,error
// (a sample without grids is one row with grid, dn_nm, ... empty). `reachable` is 0 or 1.
std::string StudyResultsCsv(const StudySpec& spec, const std::vector<StudySample>& samples);

// One row per departure of `stats.departures`:
// departure,departure_utc,reference_hours,convergence,order,gci_fine,extrapolated_hours,
// error_hours,reachable_grids (Celik's GCI of the three finest grids), then the study's estimator
// on the reference sample: estimator,half_width_hours,bar_fraction,bar_extrapolated_hours,
// bar_class,no_bar,fit,fit_order, then nondim_<P> for each factor (P as in "%.6g").
std::string StudyDeparturesCsv(const StudyStatistics& stats);

// One row per factor:
// factor,n,unreachable,failed,mean_hours,sd_hours,min_hours,max_hours,nondim_n,nondim_mean,
// nondim_sd,gci_n,mean_gci_fine,mean_error_hours,bar_n,mean_half_width_hours,
// mean_half_width_fraction
std::string StudyFactorsCsv(const StudyStatistics& stats);

// The summary as key,value rows (departures, departures_with_gci, ..., samples_ignored; the
// convergence counts as convergence_<name>), then the study's estimator: estimator,
// departures_with_bar_analysis, ..., bar_class_<name>, fit_<name>, ..., samples_no_bar_<reason>.
std::string StudySummaryCsv(const StudyStatistics& stats);

// Tick values for an axis covering [lo, hi]: multiples of 1, 2, 2.5 or 5 x 10^k, about
// `target` of them, the first <= lo and the last >= hi. lo == hi is widened around the value.
// Precondition: lo and hi finite, lo <= hi.
std::vector<double> NiceTicks(double lo, double hi, int target = 5);

}  // namespace wxroute
