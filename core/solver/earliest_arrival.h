// The forward earliest-arrival recursion of docs/paper-method.md §2 on a RouteGrid, with the path
// read back and described waypoint by waypoint.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "core/common/cancel.h"
#include "core/common/status.h"
#include "core/cost/arc_cost.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/route_grid.h"
#include "core/land/grid_land.h"
#include "core/polar/polar.h"
#include "core/weather/weather.h"

namespace wxroute {

struct SolveOptions {
  double performance_scale = 1.0;  // P: multiplies every polar speed; > 0
  TimeInterpolation time_interpolation = TimeInterpolation::kLinear;
  bool use_waves = true;
  bool use_currents = true;
  int threads = 1;  // threads over the nodes of a rank, 1..64
  // The time along an arc: the polar's convex hull (tacking or gybing within the arc where that
  // is faster) or the paper's single heading (docs/method.md, "Arc costs").
  ArcModel arc_model = ArcModel::kHull;
  // Where an arc's weather is taken: at both ends with a predictor-corrector (second order) or
  // at its start node and time only (the paper's) (docs/method.md, "Arc costs: the weather along
  // an arc").
  ArcWeather arc_weather = ArcWeather::kTrapezoid;
  // Keep the weather's last time step beyond the end of its data (core/weather/held_weather.h),
  // for routing on one analysis on purpose. Off: no weather after the data end (a departure
  // there is OutOfRange, a route that outlasts the data has no route).
  bool hold_weather = false;
};

struct InfeasibleCounts {
  int64_t no_speed = 0;  // no positive speed over ground towards the next node
  int64_t no_data = 0;   // no weather at the departure node and time
  int64_t land = 0;      // the arc crosses land (only with a GridLand)
};

struct SolveStats {
  int ranks = 0;
  int nodes_per_rank = 0;
  int64_t arcs_in_grid = 0;
  int64_t arcs_evaluated = 0;  // arcs whose cost was computed (from reached nodes)
  InfeasibleCounts infeasible;
  double solve_ms = 0;
};

// Which part of a route a waypoint belongs to: the lattice, or a departure or arrival leg
// sailed between a harbour and the lattice (docs/land.md, "Departure and arrival legs").
enum class PathPart { kLattice, kDepartureLeg, kArrivalLeg };

// One point of the route. Sailing fields describe the leg that starts here; at the finish they
// are NaN. Conditions are those at the point and time (NaN where there is no weather).
// A leg may tack or gybe (ArcModel::kHull): `share1` of its time on heading_deg, the rest on
// heading2_deg; on a single heading share1 = 1 and the second heading equals the first.
struct Waypoint {
  double time_hours = 0;  // epoch hours
  LatLon position;
  double heading_deg = 0;  // heading through the water, true
  double cog_deg = 0;      // course over ground (the leg's initial bearing), true
  double sog_kn = 0;
  double stw_kn = 0;  // on heading_deg
  double heading2_deg = 0;
  double stw2_kn = 0;
  double twa2_deg = 0;
  double share1 = 1;
  double tws_kn = 0;   // water-relative
  double twd_deg = 0;  // from, true
  double twa_deg = 0;
  double hs_m = 0;
  double current_kn = 0;
  double current_towards_deg = 0;
  double leg_nm = 0;
  PathPart part = PathPart::kLattice;
};

// A waypoint's conditions (from `c`) and sailing (from `s`, frame headings turned true by
// `north_offset_deg`); its position, time, course and leg length are the caller's. Shared by the
// lattice's legs and the router's harbour legs.
void DescribeSailing(const NodeConditions& c, const ArcSailing& s, double north_offset_deg,
                     Waypoint* w);
// A waypoint with no leg after it (the finish): the conditions from `c`, or NaN when there is no
// weather (`c` null), and NaN sailing, leg 0.
void DescribeEnd(const NodeConditions* c, Waypoint* w);

struct RouteSolution {
  bool reachable = false;
  double dn_nm = 0;
  double departure_hours = 0;
  double voyage_hours = 0;          // +inf when not reachable
  double distance_nm = 0;           // sailed along the path
  std::vector<Waypoint> waypoints;  // start, one per rank, finish (empty when not reachable)
  SolveStats stats;
  ArcModel arc_model = ArcModel::kHull;  // what the solve used (SolveOptions)
  ArcWeather arc_weather = ArcWeather::kTrapezoid;
  // With SolveOptions::hold_weather: the time the wind data end, after which the weather was
  // held (+inf for weather without end), and the hours of the route sailed after it (0 when
  // the route ends before it or there is no route). NaN and 0 without hold_weather.
  bool hold_weather = false;
  double held_from_hours = std::numeric_limits<double>::quiet_NaN();
  double held_hours = 0;
};

// Per-solve buffers, reusable across solves of one thread (allocation-free after warm-up).
struct SolverScratch {
  std::vector<double> earliest;  // n x m labels, epoch hours
  std::vector<int64_t> pred;     // n x m predecessor node index in the previous rank
  std::vector<double> thread_f;  // per thread m labels for the rank being filled
  std::vector<int64_t> thread_pred;
  std::vector<double> masked_f;  // per thread m labels for arcs near land
  std::vector<int64_t> masked_pred;
  // ArcWeather::kTrapezoid: each node's predicted time, the start-node hours of the arcs into
  // two ranks' nodes (row j: from sources arc_lo(j)..arc_hi(j)), the arcs into each node (row j
  // holds the arcs from sources arc_lo(j)..arc_hi(j) as seen at j: frame bearing and its cosine;
  // the distance and the sine are row j's own), S's arcs as seen at rank 1 (distance, bearing,
  // sine, cosine), F's start-node hours, and per thread two rows of work space.
  std::vector<double> predicted;
  std::vector<double> rank_hours[2];
  std::vector<double> into[2];
  std::vector<double> start_hours, start_into[4], finish_hours;
  std::vector<double> end_hours;
};

// Solves one departure on one grid. With `land` (built for this grid), nodes on land are
// dropped and arcs that cross land are infeasible (reason `land`). Errors: InvalidArgument
// (P <= 0 or not finite, threads out of range, a GridLand of another grid), OutOfRange
// (departure outside the wind's time coverage), Cancelled. "No route" is a successful result
// with reachable == false and the reasons counted in stats.infeasible. With `describe` false a
// reachable route's waypoints are left empty and its distance 0 (the voyage time and counts
// only: what the coarser grids of an error bar need).
// Thread safety: the grid, land, polar and weather are shared read-only; scratch must not be
// shared.
// P finite and > 0, threads 1..64, a known arc model and arc weather; InvalidArgument naming
// the field.
Status ValidateSolveOptions(const SolveOptions& options);

StatusOr<RouteSolution> SolveOnGrid(const RouteGrid& grid, const Polar& polar,
                                    const WeatherSource& weather, double departure_hours,
                                    const SolveOptions& options, const CancelToken* cancel,
                                    SolverScratch* scratch = nullptr,
                                    const GridLand* land = nullptr, bool describe = true);

}  // namespace wxroute
