// The arc cost c(i, j, t) of METHOD.md §3, split so that everything that depends only on the
// departure node and its time is computed once per node (NodeCost), and the per-arc work is a
// short branch-free loop over the destination nodes that the compiler vectorises.
//
// Angles inside NodeCost are in the route frame of the grid (see core/grid/route_grid.h): a
// frame bearing plus the node's north offset is a true bearing.
#pragma once

#include <cstdint>

#include "core/polar/polar.h"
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

// Everything the arc loop needs about one departure node.
struct NodeCost {
  PolarCurve curve;            // polar at the node's TWS, times P x wave factor
  double wind_from_frame_deg;  // TWD - north offset, in [0, 360)
  bool has_current;
  double current_x_kn;  // current towards frame east (c sin theta')
  double current_y_kn;  // current towards frame north (c cos theta')
};

void MakeNodeCost(const NodeConditions& conditions, const Polar& polar, double performance_scale,
                  double north_offset_deg, NodeCost* out);

// What sailing one arc looks like (scalar path, for waypoints and as the kernels' reference).
struct ArcSailing {
  bool feasible = false;
  double hours = 0;              // +inf when infeasible
  double heading_frame_deg = 0;  // heading through the water, frame bearing
  double twa_deg = 0;
  double stw_kn = 0;  // speed through water
  double sog_kn = 0;  // speed over ground along the arc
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

}  // namespace wxroute
