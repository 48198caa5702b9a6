// The one way in: the façade that the CLI, the server and the tests all call.
//
// Router::Solve takes a route request, solves it on the fine grid and, with error bars on
// (the default), on the coarser grids of the ladder, and returns the fine route with its Grid
// Convergence Index analysis. Grids are cached (they depend only on start, finish, d_n,
// half-width and lattice) and shared by every departure and performance factor.
//
// Thread safety: Solve may be called from many threads at once; the cache is locked, grids,
// polars and weather are shared read-only.
#pragma once

#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/cancel.h"
#include "core/common/status.h"
#include "core/gci/gci.h"
#include "core/gci/least_squares.h"
#include "core/grid/route_grid.h"
#include "core/land/grid_land.h"
#include "core/land/land_mask.h"
#include "core/polar/polar.h"
#include "core/solver/earliest_arrival.h"
#include "core/solver/isochrones.h"
#include "core/weather/weather.h"

namespace wxroute {

// "converging" or "paper" (LatticeName's names).
StatusOr<Lattice> ParseLattice(std::string_view name);

// How the numerical error bar is estimated from the ladder's grids (docs/error-bars.md).
enum class ErrorEstimator {
  kLeastSquares,  // Eça & Hoekstra's least-squares fits over 4 or more grids (the default)
  kCelikGci,      // Celik's three-grid GCI (the paper's)
};
// "least_squares" or "gci3".
std::string_view ErrorEstimatorName(ErrorEstimator estimator);
StatusOr<ErrorEstimator> ParseErrorEstimator(std::string_view name);
// The coarser grids of the default ladder as multiples of d_n: 1.25, 1.5, 1.75, 2 for the least
// squares (five grids), 1.5, 2 for the GCI (the paper's three).
std::vector<double> DefaultLadderRatios(ErrorEstimator estimator);

struct RouteRequest {
  LatLon start;
  LatLon finish;
  double departure_hours = 0;  // epoch hours, UTC
  double dn_nm = 10;           // fine grid spacing, > 0
  std::optional<double> half_width_nm;
  SolveOptions solve;  // performance scale, time interpolation, waves, currents, threads
  bool error_bars = true;
  ErrorEstimator estimator = ErrorEstimator::kLeastSquares;
  // Coarser grids of the ladder as multiples of dn_nm: strictly increasing, the first > 1, at
  // most 10; 2 of them for the GCI, 3 to 15 for the least squares. Empty: the estimator's
  // default (DefaultLadderRatios).
  std::vector<double> ladder_ratios;
  // Explicit grid spacings, finest first and strictly increasing; when set they replace dn_nm
  // and ladder_ratios (the route is the first grid's). With fewer than 4 the least-squares
  // estimator falls back to the GCI of the first three, and the verdict says so.
  std::vector<double> grids_nm;
  int64_t max_arcs = kDefaultMaxArcs;  // per grid
  // The discretisation: the converging lattice (docs/lattice.md) or the paper's (both in
  // docs/lattice.md).
  Lattice lattice = Lattice::kConverging;
  // Land avoidance with GSHHG coastlines of this resolution; nullopt turns it off.
  std::optional<CoastResolution> land = CoastResolution::kIntermediate;
  // A start or finish on land, or in water closed off from the open sea (and from the other
  // end), is moved to the nearest water connected to the open sea (or to the other end) within
  // this distance (LandMask::SnapToConnectedSea). 0 to 50 nm.
  double max_snap_nm = 10.0;
  // Isochrones of the fine grid every this many hours after departure; 0 for none (traced on
  // the lattice of a route without via points, legs or spine only).
  double isochrone_every_hours = 0;
  // Points sailed through in order, 0..kMaxVia of them (docs/land.md, "Via points"): each finite,
  // latitude within +-90 and longitude within +-540 degrees, not within 0.1 nm of the point
  // before it (the start for via[0]), and the finish not within 0.1 nm of the last. The route
  // is solved segment by segment, each its own lattice at the request's d_n (a short one at a
  // scaled spacing, kMinSegmentRanks) departing at the previous segment's arrival; with land on,
  // a via point on land or in enclosed water is moved like the ends.
  std::vector<LatLon> via;
  // With land on, departure and arrival legs and a spine of via points around land where the
  // lattice alone finds no route (docs/land.md). false: the lattice alone.
  bool passages = true;
  // The beat and run angles the route sails by (docs/polars.md, "Beat and run angles"), in
  // degrees; 0 keeps the polar's own. A stated angle replaces the polar's at every TWS
  // (WithRequestAngles): the boat sails nothing closer to the wind than the beat angle. Bounded
  // by Plan: finite, beat within 20-90, run within 90-180, run above beat.
  RequestAngles angles;
};

inline constexpr size_t kMaxVia = 16;

// A start or finish that was on land or in enclosed water and has been moved to connected water.
struct MovedPoint {
  LatLon from;
  LatLon to;
  double distance_nm = 0;
  SnapReason reason = SnapReason::kOnLand;  // why it moved (never kNone)
};

struct GridRun {
  double dn_nm = 0;
  bool reachable = false;
  double voyage_hours = 0;
  SolveStats stats;
};

struct ErrorBar {
  std::vector<GridRun> grids;                                // finest first
  ErrorEstimator estimator = ErrorEstimator::kLeastSquares;  // the one used
  GciAnalysis gci;  // Celik's GCI of the three finest grids (the bar itself in the paper mode)
  std::optional<LeastSquaresUncertainty> least_squares;  // when the least squares were used
  // The bar: U of the least squares, or gci_fine * V1; NaN when no bound can be given.
  double half_width_hours = 0;
  double extrapolated_hours = 0;  // phi_0 of the chosen fit, or V_ext of the GCI (NaN if none)
  std::string verdict;            // what the bar says in words: estimator, why, how far to trust
};

struct LandReport {
  CoastResolution resolution = CoastResolution::kIntermediate;
  std::optional<MovedPoint> start_moved;
  std::optional<MovedPoint> finish_moved;
  int64_t land_nodes = 0;    // on the fine grid
  int64_t blocked_arcs = 0;  // on the fine grid
  double mask_ms = 0;        // building the land raster (0 when it came from the cache)
  double water_ms = 0;       // building its water graph for the snapping (0 when cached)
  double grid_land_ms = 0;   // flagging the grids' nodes and arcs (0 when cached)
};

// Where a solve's wall time went, in ms. The geometry's parts are 0 when they came from the
// router's caches (or, for the hull, from an earlier solve with the same polar). With threads > 1
// the geometry is built on the request's threads: the hull on the land raster's helper thread
// while the coastline loads, and, with error bars, each grid of the ladder built, flagged and
// solved in turn by one thread, several grids at a time; the wall time of that pipeline is
// shared out among grids_ms, grid_land_ms and solve_ms by the parts' times summed over the
// grids.
struct SolveTimings {
  double region_ms = 0;     // the grids' bounding boxes (RouteGrid::BoundingBoxFor)
  double land_mask_ms = 0;  // coastline and land raster, start and finish moved off land
  double grids_ms = 0;      // the ladder's RouteGrids (tables, nodes, north offsets)
  double grid_land_ms = 0;  // their land flags (GridLand)
  double hull_ms = 0;       // the polar's convex hull (the part not overlapped with the raster)
  double solve_ms = 0;      // the solves on every grid of the ladder, and the error bar
};

// Why the fine grid found no route (RouteResult::no_route), read from where the recursion
// stopped: the last rank any node was reached at, and the arcs out of it.
enum class NoRouteCause {
  kLandAtStart,   // every arc out of the start crosses land (or ends on it)
  kLandAtFinish,  // every arc into the finish from the nodes reached crosses land
  kLandCorridor,  // the corridor is closed by land: every arc onward from rank k crosses land
  kWeatherEnds,   // the weather data end before the route gets through
  kNoWeather,     // no weather where the route had got to (outside the dataset's area)
  kNoSpeed,       // the boat has no speed over ground on any arc onward
};
// "land_at_start", "land_at_finish", "land_corridor", "weather_ends", "no_weather", "no_speed".
std::string_view NoRouteCauseName(NoRouteCause cause);

struct NoRoute {
  NoRouteCause cause = NoRouteCause::kNoSpeed;
  // One paragraph naming the cause, where the route had got to and what the user can change.
  std::string message;
  int last_rank = 0;      // 1-based rank of the last nodes reached; 0 when not even the first
  int ranks = 0;          // ranks of the grid
  LatLon position;        // the earliest node reached at last_rank (the start when 0)
  double time_hours = 0;  // epoch hours, when the boat got there
  // Arcs out of those nodes: onto land or across it, without weather, without speed.
  int64_t onward_land = 0, onward_no_data = 0, onward_no_speed = 0;
  double weather_end_hours = 0;  // the end of the wind's time coverage
};

// A leg sailed between a harbour (a route's start or finish) and the lattice.
struct Leg {
  std::vector<LatLon> points;  // from the harbour outwards (departure), inwards (arrival)
  double distance_nm = 0;
  double hours = 0;
};

// A chain must give every grid of the ladder ranks to refine: a segment of a chain (between
// via or spine points) on which the ladder's coarsest grid would have fewer than this many
// ranks is solved at every grid's d_n times one factor (docs/land.md, "Short segments").
inline constexpr int kMinSegmentRanks = 4;
// The scaled coarsest spacing is at least this (nm): the fine lattices of segments of a few nm
// (a harbour's approach) cost more than they tell (measured: 1 nm against 0.25 nm gave the
// same bars at a third to a fifth of the CPU time).
inline constexpr double kMinScaledCoarsestNm = 1.0;

// A chain segment solved at a spacing scaled to its length.
struct ScaledSegment {
  int segment = 0;  // 0-based, in the chain as sailed (start, via and spine points, finish)
  LatLon from, to;
  double length_nm = 0;
  double scale = 1;  // every grid's d_n times this (< 1) on the segment
  double dn_nm = 0;  // the fine grid's spacing on it
  int ranks = 0;     // the fine grid's ranks on it
};

struct Passage {
  std::vector<LatLon> via;    // the request's via points as sailed (after snapping)
  std::vector<LatLon> spine;  // via points the router added to go around land
  std::optional<Leg> departure_leg, arrival_leg;  // of the fine grid's route, when needed
  std::vector<ScaledSegment> scaled_segments;     // the fine grid's chain, in order
};

// The true wind angles the route sails (docs/polars.md, "The TWA range sailed").
struct SailedTwa {
  // |TWA| over the route's legs as sailed (lattice and harbour legs), counting both headings of
  // a leg that tacks or gybes; degrees.
  double min_deg = 0;
  double max_deg = 0;
  // The TWS met at the legs' starts, kn.
  double tws_min_kn = 0;
  double tws_max_kn = 0;
  // The polar's own sailable range at those winds (Polar::SailableRangeAt at each leg's TWS:
  // the smallest start and the largest end); -1 when it sails nothing there.
  double polar_from_deg = -1;
  double polar_to_deg = -1;
  // Where the beat and run angles in force come from: "request" (RouteRequest::angles, for
  // every TWS), "polar" (the polar's own), or "none" (neither states one); and in words.
  std::string angles_source = "none";
  std::string angles_note;
};

struct RouteResult {
  RouteSolution route;              // on the fine grid
  std::optional<NoRoute> no_route;  // when the fine grid found no route: why
  std::optional<ErrorBar> error_bar;
  std::optional<LandReport> land;     // when land avoidance was on
  std::vector<Isochrone> isochrones;  // when asked for
  Passage passage;
  std::optional<SailedTwa> sailed_twa;  // when the route was found
  double total_ms = 0;
  SolveTimings timings;
};

// What a request would solve, found without building or solving anything.
struct RoutePlan {
  std::vector<double> grids_nm;  // finest first
  std::vector<GridPlan> grids;   // ranks, nodes and arcs of each (before land moves the ends)
  int64_t total_arcs = 0;        // saturated at INT64_MAX
};

// The error bar of a ladder's runs (finest first, at least 3): the least squares when asked
// for and there are 4 or more grids, Celik's GCI of the three finest otherwise.
StatusOr<ErrorBar> EstimateErrorBar(const std::vector<GridRun>& runs, ErrorEstimator estimator);

// Adds to the verdict of a route solved as a chain (via points or a spine) what its bar covers
// (docs/error-bars.md, "Routes through fixed points"): that a spine's turning points are fixed,
// which segments were solved at a scaled spacing, and, when every grid gives the same time
// although their lattices differ (their ranks), that this is no sign of a certain answer.
// A route with no chain keeps its verdict.
void AddChainVerdict(const Passage& passage, const std::vector<GridRun>& runs, ErrorBar* bar);

class Router {
 public:
  // Every check of Solve that needs neither data nor allocation: the ladder, the solve options
  // (P in (0, 10], threads 1..64, a finite departure), isochrones, the snap distance, and each
  // grid within the arc budget. Solve runs it first.
  static StatusOr<RoutePlan> Plan(const RouteRequest& request);

  explicit Router(size_t grid_cache_capacity = 64);

  // Validates the request, then solves it. Errors as SolveOnGrid and RouteGrid::Build, plus
  // InvalidArgument for a bad ladder. An unreachable finish is a result, not an error.
  StatusOr<RouteResult> Solve(const RouteRequest& request, const Polar& polar,
                              const WeatherSource& weather, const CancelToken* cancel = nullptr);

  // The grid for a spec, from the cache or built and cached.
  StatusOr<std::shared_ptr<const RouteGrid>> Grid(const GridSpec& spec);

  // The d_n of every grid a request solves on, finest first.
  static StatusOr<std::vector<double>> LadderFor(const RouteRequest& request);

  // The region every grid of the request covers (for choosing or generating weather).
  StatusOr<BoundingBox> Region(const RouteRequest& request);

  size_t cached_grids() const;

 private:
  // A small LRU cache of immutable values by key.
  template <typename T>
  class Cache {
   public:
    explicit Cache(size_t capacity) : capacity_(capacity) {}
    std::shared_ptr<const T> Get(const std::string& key);
    void Put(const std::string& key, std::shared_ptr<const T> value);
    size_t size() const { return lru_.size(); }

   private:
    size_t capacity_;
    std::list<std::pair<std::string, std::shared_ptr<const T>>> lru_;
    std::map<std::string, typename decltype(lru_)::iterator> index_;
  };

  // The bounding box of a spec's grid: the cached grid's, or RouteGrid::BoundingBoxFor (cached
  // too) without building it.
  StatusOr<BoundingBox> GridBox(const GridSpec& spec);
  StatusOr<std::shared_ptr<const LandMask>> Mask(CoastResolution resolution,
                                                 const BoundingBox& region, double* build_ms,
                                                 const LandMaskOptions& options = {});
  StatusOr<std::shared_ptr<const GridLand>> LandFor(const std::string& grid_key,
                                                    const RouteGrid& grid, const LandMask& mask,
                                                    double* build_ms);

  // One grid of the ladder solved as a chain of segments (router.cc).
  struct Chain;
  struct ChainRun;
  StatusOr<ChainRun> SolveChain(Chain& chain, double dn_nm, bool skip_plain_first);
  // The phases of Solve and of one segment of SolveChain, with the state they share (router.cc).
  struct LadderSolve;
  struct SegmentSolve;

  // A water path (a departure or arrival leg, or a spine), or none; cached per land raster and
  // ends so that a repeated solve runs no water search (docs/land.md, "Passages").
  struct WaterPath {
    std::optional<std::vector<LatLon>> points;
  };
  // The leg out of `from` to clearance r from land, towards `toward`, within radius_nm
  // (docs/land.md, "Departure and arrival legs").
  std::shared_ptr<const WaterPath> LegPath(const LandMask& mask, const LatLon& from, double r,
                                           const LatLon& toward, double radius_nm);
  // The spine's via points from a to b round the land (docs/land.md, "Routes around land").
  std::shared_ptr<const WaterPath> Spine(const LandMask& mask, const LatLon& a, const LatLon& b);

  // LandMask::SnapToConnectedSea(p, max_nm, also_connected), cached per land raster, point
  // (exact bits), limit and other end's component, so that a repeated request's ends and via
  // points are not searched for again (errors are not cached).
  StatusOr<SeaSnap> SnapToSea(const LandMask& mask, const LatLon& p, double max_nm,
                              int32_t also_connected);
  static constexpr size_t kSnapCacheCapacity = 1024;

  mutable std::mutex mu_;
  Cache<RouteGrid> grids_;
  Cache<LandMask> masks_;
  Cache<GridLand> grid_lands_;
  Cache<BoundingBox> boxes_;
  Cache<WaterPath> water_paths_;
  Cache<SeaSnap> snaps_;
  // Polars with a request's beat and run angles (WithRequestAngles), by the polar's content
  // and the angles, so their hulls are built once.
  Cache<Polar> polars_;
};

}  // namespace wxroute
