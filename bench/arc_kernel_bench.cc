// The inner loop: nanoseconds per arc of RelaxArcs over one rank transition of the
// Upolu -> Moorea grid at d_n = 10 nm (129 x 129 arcs), with node costs from real samples of
// the synthetic field, with wind and waves only and with currents as well, for the paper's
// single-heading arcs and the hull's; and the per-node work of each, and the per-node weather
// sample.
#include <benchmark/benchmark.h>

#include <vector>

#include "bench/bench_fixture.h"
#include "core/cost/arc_cost.h"

namespace wxroute::bench {
namespace {

struct RankCase {
  std::shared_ptr<const RouteGrid> grid;
  std::vector<NodeCost> nodes;
  std::vector<double> f;
};

RankCase MakeCase(bool currents, ArcModel model) {
  static Router router;
  RankCase c;
  GridSpec spec;
  spec.start = kUpolu;
  spec.finish = kMoorea;
  spec.dn_nm = 10;
  spec.lattice = Lattice::kPaper;  // the m x m transition these figures have always measured
  c.grid = *router.Grid(spec);
  static const Polar polar = LoadBoeck();  // outlives the node costs
  auto weather = SyntheticFor(router, 10, currents);
  const int m = c.grid->nodes_per_rank();
  const int k = c.grid->ranks() / 2;
  c.nodes.resize(m);
  c.f.resize(m);
  for (int i = 0; i < m; ++i) {
    WeatherSample s;
    const LatLon p = c.grid->node(k, i);
    const double t = kDeparture1985 + 100 + 0.01 * i;
    if (!weather->Sample(p.lat_deg, p.lon_deg, t, TimeInterpolation::kLinear, {true, currents},
                         &s)) {
      std::abort();
    }
    MakeNodeCost(ConditionsFromSample(s), polar, 1.0, c.grid->north_offset_deg(k, i), model,
                 &c.nodes[i]);
    c.f[i] = t;
  }
  return c;
}

void RunRank(benchmark::State& state, bool currents, ArcModel model) {
  const RankCase c = MakeCase(currents, model);
  const RouteGrid& g = *c.grid;
  const int m = g.nodes_per_rank();
  std::vector<double> f_next(m);
  std::vector<int64_t> pred(m);
  int64_t no_speed = 0;
  for (auto _ : state) {
    std::fill(f_next.begin(), f_next.end(), std::numeric_limits<double>::infinity());
    for (int i = 0; i < m; ++i) {
      no_speed += RelaxArcs(c.nodes[i], c.f[i], i, g.arc_distance_nm(i), g.arc_frame_bearing_deg(i),
                            g.arc_frame_bearing_sin(i), g.arc_frame_bearing_cos(i), m,
                            f_next.data(), pred.data());
    }
    benchmark::DoNotOptimize(f_next.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * int64_t{m} * m);
  // Seconds per arc, printed with an SI prefix ("2.5n" is 2.5 ns).
  state.counters["per_arc"] =
      benchmark::Counter(double(state.iterations()) * m * m,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  benchmark::DoNotOptimize(no_speed);
}

// The paper's single-heading arcs, and the hull's (tacking or gybing within an arc).
void BM_ArcsWindWaves(benchmark::State& state) { RunRank(state, false, ArcModel::kPaper); }
void BM_ArcsWindWavesCurrents(benchmark::State& state) { RunRank(state, true, ArcModel::kPaper); }
void BM_HullArcsWindWaves(benchmark::State& state) { RunRank(state, false, ArcModel::kHull); }
void BM_HullArcsWindWavesCurrents(benchmark::State& state) {
  RunRank(state, true, ArcModel::kHull);
}
// The per-node work: weather sample to NodeCost (the polar curve, or the blended hull table).
void MakeNodes(benchmark::State& state, ArcModel model) {
  static const Polar polar = LoadBoeck();
  NodeConditions c;
  c.wave_factor = 0.97;
  NodeCost node;
  double tws = 3;
  for (auto _ : state) {
    c.tws_kn = tws;
    tws = tws > 20 ? 3 : tws + 0.37;
    MakeNodeCost(c, polar, 1.0, 12.0, model, &node);
    benchmark::DoNotOptimize(&node);
    benchmark::ClobberMemory();
  }
}
// The per-node weather sample of a solve: wind and waves on the synthetic field (one location
// for both: they share the grid), without the wave direction (what solves ask for) and with it.
void SampleNodes(benchmark::State& state, bool wave_direction) {
  static Router router;
  static const auto weather = SyntheticFor(router, 10, false);
  double lat = -15, lon = -165, t = kDeparture1985 + 10;
  WeatherSample s;
  for (auto _ : state) {
    lat = lat > -14 ? -17 : lat + 0.013;
    lon = lon > -150 ? -170 : lon + 0.021;
    t = t > kDeparture1985 + 900 ? kDeparture1985 + 10 : t + 0.01;
    benchmark::DoNotOptimize(
        weather->Sample(lat, lon, t, TimeInterpolation::kLinear,
                        {.waves = true, .currents = false, .wave_direction = wave_direction}, &s));
    benchmark::ClobberMemory();
  }
}
void BM_SampleForSolve(benchmark::State& state) { SampleNodes(state, false); }
void BM_SampleWithWaveDirection(benchmark::State& state) { SampleNodes(state, true); }

void BM_NodeCostPaper(benchmark::State& state) { MakeNodes(state, ArcModel::kPaper); }
void BM_NodeCostHull(benchmark::State& state) { MakeNodes(state, ArcModel::kHull); }
BENCHMARK(BM_ArcsWindWaves);
BENCHMARK(BM_ArcsWindWavesCurrents);
BENCHMARK(BM_HullArcsWindWaves);
BENCHMARK(BM_HullArcsWindWavesCurrents);
BENCHMARK(BM_NodeCostPaper);
BENCHMARK(BM_NodeCostHull);
BENCHMARK(BM_SampleForSolve);
BENCHMARK(BM_SampleWithWaveDirection);

}  // namespace
}  // namespace wxroute::bench

BENCHMARK_MAIN();
