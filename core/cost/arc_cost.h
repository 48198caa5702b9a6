// The arc cost c(i, j, t) of docs/paper-method.md §3, split so that everything that depends only on
// the departure node and its time is computed once per node (NodeCost), and the per-arc work is a
// short branch-free loop over the destination nodes that the compiler vectorises.
//
// Angles inside NodeCost are in the route frame of the grid (see core/grid/route_grid.h): a
// frame bearing plus the node's north offset is a true bearing.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/common/status.h"
#include "core/polar/polar.h"
#include "core/polar/polar_hull.h"
#include "core/weather/weather.h"

namespace wxroute {

// Conditions at a node, in true (geographic) terms, for reports.
struct NodeConditions {
  double tws_kn = 0;       // water-relative wind speed
  double twd_deg = 0;      // direction the water-relative wind blows from
  double hs_m = 0;         // 0 when waves are not used
  double wave_factor = 1;  // speed retained in these waves
  double current_kn = 0;   // current speed
  double current_towards_deg = 0;
  bool has_current = false;
};

// Water-relative wind (wind minus current), Hs and current from a weather sample.
NodeConditions ConditionsFromSample(const WeatherSample& sample);

// How the time along an arc is computed (docs/method.md, "Arc costs").
//  kHull: the speed made good along the arc's direction is the polar's convex hull r(β): the
//         best one- or two-heading mix (tacking or gybing within the arc where that is faster).
//  kPaper: one heading for the whole arc, the polar p(β) itself (the paper's method).
enum class ArcModel { kHull, kPaper };

const char* ArcModelName(ArcModel model);  // "hull", "paper"

// Where the weather of an arc is taken (docs/method.md, "Arc costs: the weather along an arc").
//  kTrapezoid: at both ends, the pace (hours per nm) averaged over the arc's two ends: a
//              predictor (start-node costs) gives each node's time, the weather is sampled
//              there once, and a corrector relaxes the ranks again with
//              d / 2 (1 / SOG_start + 1 / SOG_end). Second order in space and time.
//  kStartNode: at the arc's start node and start time only (the paper's; first order).
enum class ArcWeather { kTrapezoid, kStartNode };

const char* ArcWeatherName(ArcWeather weather);  // "trapezoid", "start"
// "trapezoid" or "start" (ArcWeatherName's names); InvalidArgument naming the choices otherwise.
StatusOr<ArcWeather> ParseArcWeather(std::string_view name);

// Everything the arc loop needs about one departure node.
struct NodeCost {
  ArcModel model = ArcModel::kPaper;
  PolarCurve curve;  // kPaper: polar at the node's TWS, times P x wave factor
  // kHull: the hull speed at the node's TWS times P x wave factor, as the blend of the polar's
  // two hull tables around that TWS (read per arc, every PolarHull::kStepDeg of TWA, linear in
  // between), and what SailArc needs to name the headings of a mix. The polar must outlive the
  // NodeCost.
  PolarHull::Blend hull{};
  const Polar* polar = nullptr;
  double tws_kn = 0;
  double scale = 1;
  double wind_from_frame_deg;  // TWD - north offset, in [0, 360)
  bool has_current;
  double current_x_kn;  // current towards frame east (c sin theta')
  double current_y_kn;  // current towards frame north (c cos theta')
};

// `hull`, when given, is polar.hull() (looked up once by a caller that makes many NodeCosts).
void MakeNodeCost(const NodeConditions& conditions, const Polar& polar, double performance_scale,
                  double north_offset_deg, ArcModel model, NodeCost* out,
                  const PolarHull* hull = nullptr);

// What sailing one arc looks like (scalar path, for waypoints and as the kernels' reference).
// With kHull an arc may be sailed on two headings: `share1` of the time on the first, the rest on
// the second (share1 = 1 and the second equal to the first on a single heading).
struct ArcSailing {
  bool feasible = false;
  double hours = 0;              // +inf when infeasible
  double heading_frame_deg = 0;  // heading through the water, frame bearing
  double twa_deg = 0;
  double stw_kn = 0;  // speed through water on that heading
  double heading2_frame_deg = 0;
  double twa2_deg = 0;
  double stw2_kn = 0;
  double share1 = 1;
  double made_good_frame_deg = 0;  // direction of the velocity made good through the water
  double made_good_kn = 0;         // its speed (the polar or hull speed in that direction)
  double sog_kn = 0;               // speed over ground along the arc
};

ArcSailing SailArc(const NodeCost& node, double distance_nm, double frame_bearing_deg,
                   double frame_bearing_sin, double frame_bearing_cos);

// Relaxes every arc from one node (earliest arrival f_i, index i) to the m destination nodes:
// for each j, candidate = f_i + d[j] / SOG; where it beats f_next[j], f_next[j] and pred[j] are
// replaced. Returns the number of arcs with no positive speed towards j (`no_speed`).
// sin/cos may be null when the node has no current.
int64_t RelaxArcs(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                  const double* frame_bearing_deg, const double* frame_bearing_sin,
                  const double* frame_bearing_cos, int m, double* f_next, int64_t* pred_next);

// The hours along m arcs from the node's conditions (d / SOG, +inf where there is no positive
// speed over ground), into hours[0..m): the same arithmetic as RelaxArcs and SailArc. Returns
// the number of infinite entries. sin/cos may be null when the node has no current.
int64_t ArcHours(const NodeCost& node, const double* distance_nm, const double* frame_bearing_deg,
                 const double* frame_bearing_sin, const double* frame_bearing_cos, int m,
                 double* hours);

// ArcHours for two sets of m arcs from one node that share their distances and the sines of
// their bearings (a lattice node's arcs out and, mirrored, its arcs in:
// core/solver/earliest_arrival.cc): set a (bearing_a, cos_a) into hours_a and set b into
// hours_b in one pass, bit for bit what two ArcHours calls give. no_speed[0] and no_speed[1]
// get the infinite entries of each. sin/cos may be null when the node has no current.
void ArcHoursPair(const NodeCost& node, const double* distance_nm, const double* sin_ab,
                  const double* bearing_a, const double* cos_a, double* hours_a,
                  const double* bearing_b, const double* cos_b, double* hours_b, int m,
                  int64_t no_speed[2]);

}  // namespace wxroute
