#include "core/router/passage.h"

#include <cmath>
#include <limits>

#include "core/common/units.h"
#include "core/cost/arc_cost.h"

namespace wxroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The node cost at p and t in true bearings (north offset 0); false when there is no weather.
bool MakeCost(const LatLon& p, double t, const Polar& polar, const WeatherSource& weather,
              const SolveOptions& options, NodeCost* node, NodeConditions* conditions) {
  WeatherSample sample;
  if (!weather.Sample(p.lat_deg, NormalizeLonDeg(p.lon_deg), t, options.time_interpolation,
                      {options.use_waves, options.use_currents}, &sample)) {
    return false;
  }
  *conditions = ConditionsFromSample(sample);
  MakeNodeCost(*conditions, polar, options.performance_scale, 0.0, options.arc_model, node);
  return true;
}

// Sails the arc a -> b from t like a lattice arc, filling the waypoint at a; the arc's hours
// (inf when it has no weather or no speed).
double SailPiece(const LatLon& a, const LatLon& b, double t, const Polar& polar,
                 const WeatherSource& weather, const SolveOptions& options, Waypoint* w) {
  const double d = HaversineNm(a, b);
  const double bearing = InitialBearingDeg(a, b);
  const double rad = DegToRad(bearing);
  w->position = a;
  w->time_hours = t;
  w->leg_nm = d;
  w->cog_deg = Wrap360(bearing);
  NodeCost node;
  NodeConditions c;
  if (!MakeCost(a, t, polar, weather, options, &node, &c)) return kInf;
  const ArcSailing s = SailArc(node, d, bearing, std::sin(rad), std::cos(rad));
  DescribeSailing(c, s, 0.0, w);
  if (!s.feasible) return kInf;
  if (options.arc_weather == ArcWeather::kStartNode) return s.hours;
  // The weather at both ends: the predictor's arrival time gives the end's weather, and the
  // hours are the mean of the start's and the end's, d / 2 (1 / SOG_start + 1 / SOG_end), with
  // the arc's bearing as it arrives at b.
  NodeCost end;
  NodeConditions ce;
  if (!MakeCost(b, t + s.hours, polar, weather, options, &end, &ce)) return kInf;
  const double arrive = Wrap360(InitialBearingDeg(b, a) + 180.0);
  const double ra = DegToRad(arrive);
  double end_hours = kInf;
  const double sn = std::sin(ra), cs = std::cos(ra);
  ArcHours(end, &d, &arrive, &sn, &cs, 1, &end_hours);
  const double hours = 0.5 * (s.hours + end_hours);
  w->sog_kn = hours < kInf ? d / hours : 0.0;
  return hours;
}

}  // namespace

const char* PathPartName(PathPart part) {
  switch (part) {
    case PathPart::kDepartureLeg:
      return "departure_leg";
    case PathPart::kArrivalLeg:
      return "arrival_leg";
    case PathPart::kLattice:
      break;
  }
  return "lattice";
}

PathPart PathPartFromName(std::string_view name) {
  if (name == "departure_leg") return PathPart::kDepartureLeg;
  if (name == "arrival_leg") return PathPart::kArrivalLeg;
  return PathPart::kLattice;
}

SailedLeg SailPolyline(const std::vector<LatLon>& points, double t0, double max_piece_nm,
                       const Polar& polar, const WeatherSource& weather,
                       const SolveOptions& options, PathPart part) {
  SailedLeg out;
  double t = t0;
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const LatLon a = points[i], b = points[i + 1];
    const double d = HaversineNm(a, b);
    if (!(d > 0)) continue;
    const int pieces = std::max(1, static_cast<int>(std::ceil(d / std::max(max_piece_nm, 0.01))));
    const double bearing = InitialBearingDeg(a, b);
    LatLon p = a;
    for (int k = 1; k <= pieces; ++k) {
      const LatLon q = k == pieces ? b : DestinationPoint(a, bearing, d * k / pieces);
      Waypoint w;
      w.part = part;
      const double h = SailPiece(p, q, t, polar, weather, options, &w);
      out.waypoints.push_back(w);
      if (!(h < kInf)) return out;  // infeasible
      t += h;
      out.distance_nm += w.leg_nm;
      p = q;
    }
  }
  out.feasible = true;
  out.hours = t - t0;
  return out;
}

Waypoint FinishWaypoint(const LatLon& p, double t, const WeatherSource& weather,
                        const SolveOptions& options, PathPart part) {
  Waypoint w;
  w.position = p;
  w.time_hours = t;
  w.part = part;
  WeatherSample sample;
  const bool has =
      weather.Sample(p.lat_deg, NormalizeLonDeg(p.lon_deg), t, options.time_interpolation,
                     {options.use_waves, options.use_currents}, &sample);
  const NodeConditions c = has ? ConditionsFromSample(sample) : NodeConditions{};
  DescribeEnd(has ? &c : nullptr, &w);
  return w;
}

}  // namespace wxroute
