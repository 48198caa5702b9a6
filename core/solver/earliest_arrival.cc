#include "core/solver/earliest_arrival.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <thread>

#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/cost/arc_cost.h"
#include "core/cost/kernel_target.h"
#include "core/solver/spin_barrier.h"
#include "core/weather/held_weather.h"

namespace wxroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int64_t kFromStart = -1;

struct Counters {
  int64_t arcs = 0;
  int64_t no_speed = 0;
  int64_t no_data = 0;
  int64_t land = 0;
};

// Runs work(t) for t in 0..threads-1, t = 0 on this thread, then adds each thread's counters
// to *total.
template <typename Work>
void RunTeam(int threads, Work& work, const std::vector<Counters>& counters, Counters* total) {
  {
    std::vector<std::jthread> team;
    team.reserve(threads - 1);
    for (int t = 1; t < threads; ++t) team.emplace_back(work, t);
    work(0);
  }
  for (const Counters& c : counters) {
    total->arcs += c.arcs;
    total->no_speed += c.no_speed;
    total->no_data += c.no_data;
    total->land += c.land;
  }
}

// Relaxes the `m` arcs of one table row whose arcs cross land: the kernel fills (tmp_f,
// tmp_pred) and only the arcs that stay at sea are merged into (f_out, pred_out), all three
// aligned with the row (entry 0 = the row's first destination). Returns the no-speed count of
// the sea arcs; blocked arcs are counted as land.
int64_t RelaxMasked(const NodeCost& node, double f_i, int64_t i, const double* distance_nm,
                    const double* bearing, const double* sin_b, const double* cos_b,
                    const uint8_t* blocked, int m, double* f_out, int64_t* pred_out, double* tmp_f,
                    int64_t* tmp_pred, int64_t* land) {
  std::fill(tmp_f, tmp_f + m, kInf);
  int64_t no_speed =
      RelaxArcs(node, f_i, i, distance_nm, bearing, sin_b, cos_b, m, tmp_f, tmp_pred);
  for (int j = 0; j < m; ++j) {
    if (blocked[j]) {
      ++*land;
      no_speed -= tmp_f[j] < kInf ? 0 : 1;
      continue;
    }
    if (tmp_f[j] < f_out[j]) {
      f_out[j] = tmp_f[j];
      pred_out[j] = i;
    }
  }
  return no_speed;
}

// The predictor: min over s of f[s] + a[s] (+inf when len = 0). The same in any order (the
// entries are times or +inf, never NaN), so it is kept in eight running minima, which
// vectorise.
WXROUTE_KERNEL
double MinOfSums(const double* f, const double* a, int len) {
  double m[8] = {kInf, kInf, kInf, kInf, kInf, kInf, kInf, kInf};
  int s = 0;
  for (; s + 8 <= len; s += 8) {
    for (int q = 0; q < 8; ++q) m[q] = std::min(m[q], f[s + q] + a[s + q]);
  }
  for (; s < len; ++s) m[0] = std::min(m[0], f[s] + a[s]);
  for (int q = 1; q < 8; ++q) m[0] = std::min(m[0], m[q]);
  return m[0];
}

// Stores the start-node hours of node i's arcs out (hours[t]: to node arc_lo(i) + t of the next
// rank, len of them) where each destination j reads them, among its arcs in: entry
// i - arc_lo(j) of its row in `into` (rows `stride` apart), with arc_lo(j) = max(0, j - w).
// So a node's arcs in are one contiguous row for the predictor and the corrector, and these
// strided stores, which do not wait, replace strided loads, which did.
inline void ScatterInto(const double* hours, int i, int lo, int len, int stride, int w,
                        double* into) {
  const int below = std::clamp(w - lo, 0, len);  // destinations j = lo + t < w
  for (int t = 0; t < below; ++t) into[int64_t(lo + t) * stride + i] = hours[t];
  double* from = into + int64_t(i) + w;
  for (int t = below; t < len; ++t) from[int64_t(lo + t) * (stride - 1)] = hours[t];
}

// The trapezoid's corrector over the sources of a node: the earliest f[s] + (a[s] + b[s]) / 2
// into *best and the first s that gives it (-1 and +inf when none is finite), as one loop with
// a strict < would find it: per block of sources the times, their minimum (eight running
// minima, which vectorise; the same in any order, as the times are never NaN), and the first
// source at it in a block whose minimum beats the earlier blocks'. Counts into *no_speed the
// sources with start-node hours and no end-node hours.
WXROUTE_KERNEL
int EarliestThrough(const double* f, const double* a, const double* b, int len, double* best,
                    int64_t* no_speed) {
  constexpr int kChunk = 64;
  alignas(64) double t[kChunk];
  double best_t = kInf;
  int best_s = -1;
  int64_t none = 0;
  for (int s0 = 0; s0 < len; s0 += kChunk) {
    const int n = std::min(kChunk, len - s0);
    for (int s = 0; s < n; ++s) {
      const int e = s0 + s;
      none += a[e] < kInf && !(b[e] < kInf) ? 1 : 0;
      t[s] = f[e] + 0.5 * (a[e] + b[e]);
    }
    double m[8] = {kInf, kInf, kInf, kInf, kInf, kInf, kInf, kInf};
    int s = 0;
    for (; s + 8 <= n; s += 8) {
      for (int q = 0; q < 8; ++q) m[q] = std::min(m[q], t[s + q]);
    }
    for (; s < n; ++s) m[0] = std::min(m[0], t[s]);
    for (int q = 1; q < 8; ++q) m[0] = std::min(m[0], m[q]);
    if (m[0] < best_t) {
      best_t = m[0];
      int at = 0;
      while (t[at] != best_t) ++at;
      best_s = s0 + at;
    }
  }
  *no_speed += none;
  *best = best_t;
  return best_s;
}

// Samples the weather at a node and time and prepares the node's arc cost; false = no data.
class NodeCostMaker {
 public:
  NodeCostMaker(const Polar& polar, const WeatherSource& weather, const SolveOptions& options)
      : polar_(polar),
        weather_(weather),
        options_(options),
        fields_{
            .waves = options.use_waves, .currents = options.use_currents, .wave_direction = false},
        hull_(options.arc_model == ArcModel::kHull ? &polar.hull() : nullptr) {}

  bool Make(const LatLon& p, double t_hours, double north_offset_deg, NodeCost* out,
            NodeConditions* conditions = nullptr) const {
    WeatherSample sample;
    // The selection is built once: built here, its three bytes were stored and reloaded as one
    // word for every node, a store-forwarding stall.
    if (!weather_.Sample(p.lat_deg, p.lon_deg, t_hours, options_.time_interpolation, fields_,
                         &sample)) {
      return false;
    }
    const NodeConditions c = ConditionsFromSample(sample);
    MakeNodeCost(c, polar_, options_.performance_scale, north_offset_deg, options_.arc_model, out,
                 hull_);
    if (conditions) *conditions = c;
    return true;
  }

 private:
  const Polar& polar_;
  const WeatherSource& weather_;
  const SolveOptions& options_;
  const FieldSelection fields_;
  const PolarHull* const hull_;  // the polar's, looked up once (kHull)
};

// Relaxes one row of arcs (from a node with label f_i, `index` as its predecessor id) into the
// next rank's labels (f_next, pred_next: m entries, destination 0 first), with the row's land
// flags when some of its arcs cross land.
void RelaxRow(const RouteGrid::ArcRow& row, const NodeCost& node, double f_i, int64_t index,
              const uint8_t* blocked, double* f_next, int64_t* pred_next, double* tmp_f,
              int64_t* tmp_pred, Counters* c) {
  if (blocked) {
    c->no_speed += RelaxMasked(node, f_i, index, row.distance_nm, row.frame_bearing_deg,
                               row.frame_bearing_sin, row.frame_bearing_cos, blocked, row.len,
                               f_next + row.lo, pred_next + row.lo, tmp_f, tmp_pred, &c->land);
  } else {
    c->no_speed +=
        RelaxArcs(node, f_i, index, row.distance_nm, row.frame_bearing_deg, row.frame_bearing_sin,
                  row.frame_bearing_cos, row.len, f_next + row.lo, pred_next + row.lo);
  }
}

// Relaxes the arcs from nodes [i_begin, i_end) of rank k into (f_out, pred_out). Counts go to a
// local first: threads' counters share cache lines, and per-node updates would bounce them.
void RelaxRange(const RouteGrid& grid, const GridLand* land, const NodeCostMaker& maker,
                const double* earliest_k, int k, int i_begin, int i_end, double* f_out,
                int64_t* pred_out, double* tmp_f, int64_t* tmp_pred, Counters* counters) {
  NodeCost node;
  Counters local;
  for (int i = i_begin; i < i_end; ++i) {
    const double f_i = earliest_k[i];
    if (!(f_i < kInf)) continue;  // unreached, or on land (DropLandNodes)
    const int len = grid.arc_width(i);
    local.arcs += len;
    if (!maker.Make(grid.node(k, i), f_i, grid.north_offset_deg(k, i), &node)) {
      local.no_data += len;
      continue;
    }
    RelaxRow(grid.row(i), node, f_i, i, land ? land->BlockedArcs(k, i) : nullptr, f_out, pred_out,
             tmp_f, tmp_pred, &local);
  }
  counters->arcs += local.arcs;
  counters->no_speed += local.no_speed;
  counters->no_data += local.no_data;
  counters->land += local.land;
}

// Nodes on land keep no label: nothing may leave from them or be read back through them.
void DropLandNodes(const GridLand* land, int k, int m, double* f_k) {
  if (!land) return;
  for (int j = 0; j < m; ++j) {
    if (land->NodeOnLand(k, j)) f_k[j] = kInf;
  }
}

// Fills in the sailing and the conditions of a waypoint for the leg from it along `arc`;
// returns the leg's hours (inf when infeasible or no data).
double DescribeLeg(const RouteGrid::Arc& arc, const NodeCostMaker& maker, double north_offset_deg,
                   Waypoint* w) {
  NodeCost node;
  NodeConditions c;
  if (!maker.Make(w->position, w->time_hours, north_offset_deg, &node, &c)) return kInf;
  const ArcSailing s = SailArc(node, arc.distance_nm, arc.frame_bearing_deg, arc.frame_bearing_sin,
                               arc.frame_bearing_cos);
  DescribeSailing(c, s, north_offset_deg, w);
  w->cog_deg = Wrap360(arc.frame_bearing_deg + north_offset_deg);
  w->leg_nm = arc.distance_nm;
  return s.hours;
}

void DescribeFinish(const NodeCostMaker& maker, Waypoint* w) {
  NodeCost node;
  NodeConditions c;
  const bool has = maker.Make(w->position, w->time_hours, 0.0, &node, &c);
  DescribeEnd(has ? &c : nullptr, w);
}

// The arc i -> j as seen at its end j, from the arc j -> i of the same two nodes (`reverse`):
// the lattice is symmetric under the reflection of the route frame that swaps S and F (rank k
// with rank n + 1 - k, node index kept), which maps the arc i -> j onto the reverse of j -> i,
// so the arrival frame bearing at j is 180 - (frame bearing of j -> i) and the distance is the
// same (checked against the great circle by tests/solver_test.cc).
RouteGrid::Arc ArrivalFrom(const RouteGrid::Arc& reverse) {
  double b = 180.0 - reverse.frame_bearing_deg;
  b += b < 0 ? 360.0 : 0.0;
  return {reverse.distance_nm, b, reverse.frame_bearing_sin, -reverse.frame_bearing_cos};
}

// The arc from node i of the last rank to F as seen at F, in true bearings (F's conditions are
// taken with north offset 0).
RouteGrid::Arc ArrivalAtFinish(const RouteGrid& grid, int i) {
  const double b = Wrap360(InitialBearingDeg(grid.finish(), grid.node(grid.ranks() - 1, i)) + 180);
  const double r = DegToRad(b);
  return {grid.finish_arc(i).distance_nm, b, std::sin(r), std::cos(r)};
}

// ArcWeather::kTrapezoid, per rank: a predictor (the start-node hours of every arc into a node)
// gives each node's time, the node's weather is sampled there once, and a corrector takes the
// arc's hours as the mean of its start-node and end-node hours,
// d / 2 (1 / SOG_start + 1 / SOG_end). The work is split by destination node, so each label is
// computed by exactly one thread in the same order whatever the thread count.
class Trapezoid {
 public:
  Trapezoid(const RouteGrid& grid, const GridLand* land, const NodeCostMaker& maker,
            SolverScratch& buf)
      : grid_(grid),
        land_(land),
        maker_(maker),
        buf_(buf),
        n_(grid.ranks()),
        m_(grid.nodes_per_rank()),
        stride_(grid.row_stride()) {}

  // Buffers, the arcs into every node, and the start-node hours of S's arcs; false when S has
  // no weather at departure.
  bool Start(double departure_hours, int threads, Counters* c) {
    const size_t rows = size_t(m_) * stride_;
    buf_.predicted.assign(size_t(n_) * m_, kInf);
    for (auto& h : buf_.rank_hours) h.resize(rows);
    for (auto& t : buf_.into) t.resize(rows);
    for (auto& t : buf_.start_into) t.resize(m_);
    buf_.start_hours.assign(m_, kInf);
    buf_.finish_hours.assign(m_, kInf);
    buf_.end_hours.resize(size_t(threads) * 2 * stride_);
    for (int j = 0; j < m_; ++j) {
      const int lo = grid_.arc_lo(j), len = grid_.arc_width(j);
      for (int s = 0; s < len; ++s) {
        const RouteGrid::Arc a = ArrivalFrom(grid_.arc(j, lo + s));
        const size_t e = size_t(j) * stride_ + s;
        buf_.into[0][e] = a.frame_bearing_deg;  // distance and sine: row j's own
        buf_.into[1][e] = a.frame_bearing_cos;
      }
      // S -> node j of rank 1 mirrors node j of rank n -> F.
      const RouteGrid::Arc a = ArrivalFrom(grid_.finish_arc(j));
      buf_.start_into[0][j] = grid_.start_arc(j).distance_nm;
      buf_.start_into[1][j] = a.frame_bearing_deg;
      buf_.start_into[2][j] = a.frame_bearing_sin;
      buf_.start_into[3][j] = a.frame_bearing_cos;
    }
    departure_ = departure_hours;
    NodeCost node;
    c->arcs += m_;
    if (!maker_.Make(grid_.start(), departure_hours, grid_.start_north_offset_deg(), &node)) {
      c->no_data += m_;
      return false;
    }
    const RouteGrid::ArcRow row = grid_.start_row();
    c->no_speed += ArcHours(node, row.distance_nm, row.frame_bearing_deg, row.frame_bearing_sin,
                            row.frame_bearing_cos, m_, buf_.start_hours.data());
    if (land_) Block(land_->BlockedFromStart(), m_, buf_.start_hours.data(), c);
    return true;
  }

  // Nodes [j_begin, j_end) of rank k from the labels of rank k - 1 (S for k = 0).
  void Rank(int k, int j_begin, int j_end, double* work, Counters* counters) const {
    Counters c;
    NodeCost node;  // one for the whole range: its construction clears ~500 bytes
    for (int j = j_begin; j < j_end; ++j) Node(k, j, work, &node, &c);
    counters->arcs += c.arcs;
    counters->no_speed += c.no_speed;
    counters->no_data += c.no_data;
    counters->land += c.land;
  }

  // Rank n -> F; returns the best last-rank node (-1: none) and its arrival time.
  int Finish(Counters* c, double* best_finish) {
    const double* last = &buf_.earliest[size_t(n_ - 1) * m_];
    double predicted = kInf;
    for (int i = 0; i < m_; ++i) predicted = std::min(predicted, last[i] + buf_.finish_hours[i]);
    *best_finish = kInf;
    finish_predicted_ = predicted;
    if (!(predicted < kInf)) return -1;
    NodeCost node;
    if (!maker_.Make(grid_.finish(), predicted, 0.0, &node)) {
      for (int i = 0; i < m_; ++i) c->no_data += last[i] + buf_.finish_hours[i] < kInf ? 1 : 0;
      return -1;
    }
    int best_i = -1;
    for (int i = 0; i < m_; ++i) {
      const double start_hours = buf_.finish_hours[i];
      if (!(last[i] + start_hours < kInf)) continue;
      const RouteGrid::Arc a = ArrivalAtFinish(grid_, i);
      double end_hours = kInf;
      ArcHours(node, &a.distance_nm, &a.frame_bearing_deg, &a.frame_bearing_sin,
               &a.frame_bearing_cos, 1, &end_hours);
      if (!(end_hours < kInf)) {
        ++c->no_speed;
        continue;
      }
      const double t = last[i] + 0.5 * (start_hours + end_hours);
      if (t < *best_finish) {
        *best_finish = t;
        best_i = i;
      }
    }
    return best_i;
  }

  double finish_predicted() const { return finish_predicted_; }

 private:
  // Arcs that cross land get no hours (counted as land, not as without speed).
  static void Block(const uint8_t* blocked, int len, double* hours, Counters* c) {
    if (!blocked) return;
    for (int t = 0; t < len; ++t) {
      if (!blocked[t]) continue;
      ++c->land;
      c->no_speed -= hours[t] < kInf ? 0 : 1;
      hours[t] = kInf;
    }
  }

  // Node j of rank k: `work` holds 2 x row_stride() doubles (the end-node hours of the arcs
  // into j, the start-node hours of the arcs out of j).
  void Node(int k, int j, double* work, NodeCost* node_cost, Counters* c) const {
    double* f = &buf_.earliest[size_t(k) * m_];
    int64_t* pred = &buf_.pred[size_t(k) * m_];
    // The start-node hours of the arcs out of j (work space), stored among the next rank's arcs
    // in (ScatterInto).
    double* out = k + 1 < n_ ? work + stride_ : nullptr;
    const int out_lo = grid_.arc_lo(j), out_len = grid_.arc_width(j);
    const int w = grid_.cone_half_nodes();
    double* next_into = out ? buf_.rank_hours[k & 1].data() : nullptr;
    auto unreached = [&] {
      f[j] = kInf;
      if (out) {
        std::fill(out, out + out_len, kInf);
        ScatterInto(out, j, out_lo, out_len, stride_, w, next_into);
      }
      if (!out) buf_.finish_hours[j] = kInf;
    };
    // The sources (S for rank 0), their labels and their start-node hours into j.
    const double* a;
    double* b = work;
    const double* f_src;
    int lo, len;
    if (k == 0) {
      lo = 0;
      len = 1;
      f_src = &departure_;
      a = &buf_.start_hours[j];
    } else {
      lo = grid_.arc_lo(j);
      len = grid_.arc_width(j);
      f_src = &buf_.earliest[size_t(k - 1) * m_ + lo];
      a = &buf_.rank_hours[(k - 1) & 1][size_t(j) * stride_];
    }
    // Predictor.
    const double predicted = k == 0 ? departure_ + a[0] : MinOfSums(f_src, a, len);
    if (!(predicted < kInf) || (land_ && land_->NodeOnLand(k, j))) {
      unreached();
      return;
    }
    NodeCost& node = *node_cost;
    if (!maker_.Make(grid_.node(k, j), predicted, grid_.north_offset_deg(k, j), &node)) {
      for (int s = 0; s < len; ++s) c->no_data += f_src[s] + a[s] < kInf ? 1 : 0;
      unreached();
      return;
    }
    // Corrector: the end-node hours of every arc into j (b), and with them, in one pass, the
    // start-node hours of the arcs out of j for the next rank (out): the arcs into j, mirrored,
    // share row j's distances and sines, and row j is as wide as the arcs into j.
    const RouteGrid::ArcRow row = grid_.row(j);
    int64_t out_no_speed = -1;  // -1: the arcs out of j are still to be costed
    if (k == 0) {
      ArcHours(node, &buf_.start_into[0][j], &buf_.start_into[1][j], &buf_.start_into[2][j],
               &buf_.start_into[3][j], 1, b);
    } else if (out) {
      const size_t e = size_t(j) * stride_;
      int64_t none[2];
      ArcHoursPair(node, row.distance_nm, row.frame_bearing_sin, &buf_.into[0][e], &buf_.into[1][e],
                   b, row.frame_bearing_deg, row.frame_bearing_cos, out, len, none);
      out_no_speed = none[1];
    } else {
      const size_t e = size_t(j) * stride_;
      ArcHours(node, row.distance_nm, &buf_.into[0][e], row.frame_bearing_sin, &buf_.into[1][e],
               len, b);
    }
    double best = kInf;
    const int best_s = EarliestThrough(f_src, a, b, len, &best, &c->no_speed);
    if (!(best < kInf)) {
      unreached();
      return;
    }
    f[j] = best;
    pred[j] = k == 0 ? kFromStart : lo + best_s;
    buf_.predicted[size_t(k) * m_ + j] = predicted;
    // The start-node hours of the arcs out of j, for the next rank (or F).
    if (out) {
      c->arcs += row.len;
      if (out_no_speed < 0) {
        out_no_speed = ArcHours(node, row.distance_nm, row.frame_bearing_deg, row.frame_bearing_sin,
                                row.frame_bearing_cos, row.len, out);
      }
      c->no_speed += out_no_speed;
      if (land_) Block(land_->BlockedArcs(k, j), row.len, out, c);
      ScatterInto(out, j, out_lo, out_len, stride_, w, next_into);
    } else {
      ++c->arcs;
      double h = kInf;
      if (land_ && land_->BlockedToFinish(j)) {
        ++c->land;
      } else {
        const RouteGrid::Arc arc = grid_.finish_arc(j);
        c->no_speed += ArcHours(node, &arc.distance_nm, &arc.frame_bearing_deg,
                                &arc.frame_bearing_sin, &arc.frame_bearing_cos, 1, &h);
      }
      buf_.finish_hours[j] = h;
    }
  }

  const RouteGrid& grid_;
  const GridLand* land_;
  const NodeCostMaker& maker_;
  SolverScratch& buf_;
  const int n_, m_, stride_;
  double departure_ = 0;
  double finish_predicted_ = kInf;
};

// A leg sailed with ArcWeather::kTrapezoid: the sailing at its start node (conditions at the
// node's predicted time, where the solver sampled them) and hours as the solver counted them,
// the mean of the start-node and end-node hours. Returns the leg's hours (inf when infeasible
// or no data).
double DescribeTrapezoidLeg(const RouteGrid::Arc& arc, const NodeCostMaker& maker,
                            double north_offset_deg, double sampled_hours,
                            const RouteGrid::Arc& arrival, const LatLon& end,
                            double end_north_offset_deg, double end_sampled_hours, Waypoint* w) {
  const double label = w->time_hours;
  w->time_hours = sampled_hours;
  const double start = DescribeLeg(arc, maker, north_offset_deg, w);
  w->time_hours = label;
  NodeCost node;
  if (!maker.Make(end, end_sampled_hours, end_north_offset_deg, &node)) return kInf;
  double end_hours = kInf;
  ArcHours(node, &arrival.distance_nm, &arrival.frame_bearing_deg, &arrival.frame_bearing_sin,
           &arrival.frame_bearing_cos, 1, &end_hours);
  const double hours = 0.5 * (start + end_hours);
  w->sog_kn = hours < kInf ? arc.distance_nm / hours : 0.0;
  return hours;
}

// Every rank of the trapezoid scheme, on `threads` threads split by destination node with a
// barrier between ranks; false when cancelled.
bool SolveTrapezoidRanks(const Trapezoid& trap, int n, int m, int stride, int threads,
                         const CancelToken* cancel, SolverScratch& buf, Counters* total) {
  if (threads == 1) {
    for (int k = 0; k < n; ++k) {
      if (cancel && cancel->IsCancelled()) return false;
      trap.Rank(k, 0, m, buf.end_hours.data(), total);
    }
    return true;
  }
  std::vector<Counters> counters(threads);
  int k = 0;  // the rank being solved; advanced by the barrier's completion step
  bool stop = cancel && cancel->IsCancelled();
  bool cancelled = stop;
  auto next = [&]() noexcept {
    ++k;
    stop = k >= n || (cancel && cancel->IsCancelled());
    if (k < n && stop) cancelled = true;
  };
  SpinBarrier sync(threads, next);
  auto work = [&](int t) {
    const int begin = int(int64_t{t} * m / threads), end = int(int64_t{t + 1} * m / threads);
    while (!stop) {
      trap.Rank(k, begin, end, &buf.end_hours[size_t(t) * 2 * stride], &counters[t]);
      sync.ArriveAndWait();
    }
  };
  // Counters of threads that never ran are zero: adding them or not is the same.
  if (!stop) RunTeam(threads, work, counters, total);
  return !cancelled;
}

}  // namespace

void DescribeSailing(const NodeConditions& c, const ArcSailing& s, double north_offset_deg,
                     Waypoint* w) {
  w->tws_kn = c.tws_kn;
  w->twd_deg = c.twd_deg;
  w->hs_m = c.hs_m;
  w->current_kn = c.current_kn;
  w->current_towards_deg = c.has_current ? c.current_towards_deg : 0.0;
  w->twa_deg = s.twa_deg;
  w->stw_kn = s.stw_kn;
  w->sog_kn = s.sog_kn;
  w->heading_deg = Wrap360(s.heading_frame_deg + north_offset_deg);
  w->heading2_deg = Wrap360(s.heading2_frame_deg + north_offset_deg);
  w->twa2_deg = s.twa2_deg;
  w->stw2_kn = s.stw2_kn;
  w->share1 = s.share1;
}

void DescribeEnd(const NodeConditions* c, Waypoint* w) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  w->tws_kn = c ? c->tws_kn : nan;
  w->twd_deg = c ? c->twd_deg : nan;
  w->hs_m = c ? c->hs_m : nan;
  w->current_kn = c ? c->current_kn : nan;
  w->current_towards_deg = c && c->has_current ? c->current_towards_deg : (c ? 0.0 : nan);
  w->heading_deg = w->cog_deg = w->sog_kn = w->stw_kn = w->twa_deg = nan;
  w->heading2_deg = w->stw2_kn = w->twa2_deg = w->share1 = nan;
  w->leg_nm = 0;
}

Status ValidateSolveOptions(const SolveOptions& options) {
  if (!std::isfinite(options.performance_scale) || options.performance_scale <= 0) {
    return InvalidArgument(
        "performance scale P = %g is not allowed; it must be a number > 0 "
        "(1.0 sails the polar as published)",
        options.performance_scale);
  }
  if (options.threads < 1 || options.threads > 64) {
    return InvalidArgument("threads = %d is not allowed; use 1 to 64", options.threads);
  }
  if (options.arc_model != ArcModel::kHull && options.arc_model != ArcModel::kPaper) {
    return InvalidArgument("arc model %d is not allowed; use hull or paper",
                           static_cast<int>(options.arc_model));
  }
  if (options.arc_weather != ArcWeather::kTrapezoid &&
      options.arc_weather != ArcWeather::kStartNode) {
    return InvalidArgument("arc weather %d is not allowed; use trapezoid or start",
                           static_cast<int>(options.arc_weather));
  }
  return absl::OkStatus();
}

namespace {

// The departure inside the weather's time coverage, and land flags built for this grid.
Status CheckSolveInputs(const RouteGrid& grid, const GridLand* land, const WeatherSource& weather,
                        double departure_hours) {
  if (!std::isfinite(departure_hours)) {
    return InvalidArgument("departure time is not a finite time");
  }
  const TimeCoverage coverage = weather.wind_time_coverage();
  if (!coverage.Contains(departure_hours)) {
    return absl::OutOfRangeError(absl::StrFormat(
        "departure %s is outside the weather's time coverage (%s to %s); choose a departure "
        "inside it or other weather",
        FormatUtcHours(departure_hours), FormatUtcHours(coverage.begin_hours),
        FormatUtcHours(coverage.end_hours)));
  }
  if (land && (land->ranks() != grid.ranks() || land->nodes_per_rank() != grid.nodes_per_rank() ||
               land->cone_half_nodes() != grid.cone_half_nodes())) {
    return InvalidArgument("the land flags were built for a %d x %d grid, not this %d x %d one",
                           land->ranks(), land->nodes_per_rank(), grid.ranks(),
                           grid.nodes_per_rank());
  }
  return absl::OkStatus();
}

// The solution's description of the solve, before any arc is relaxed.
RouteSolution EmptySolution(const RouteGrid& grid, double departure_hours,
                            const SolveOptions& options, const HeldWeather* held) {
  RouteSolution result;
  result.dn_nm = grid.dn_nm();
  result.departure_hours = departure_hours;
  result.arc_model = options.arc_model;
  result.arc_weather = options.arc_weather;
  result.hold_weather = options.hold_weather;
  if (held) result.held_from_hours = held->held_from_hours();
  result.stats.ranks = grid.ranks();
  result.stats.nodes_per_rank = grid.nodes_per_rank();
  result.stats.arcs_in_grid = grid.arc_count();
  return result;
}

// S -> rank 1: S is the centre node of a virtual rank 0, joined to every node of rank 1.
void RelaxFromStart(const RouteGrid& grid, const GridLand* land, const NodeCostMaker& maker,
                    double departure_hours, SolverScratch& buf, Counters* total) {
  const int m = grid.nodes_per_rank();
  NodeCost node;
  total->arcs += m;
  if (!maker.Make(grid.start(), departure_hours, grid.start_north_offset_deg(), &node)) {
    total->no_data += m;
  } else {
    RelaxRow(grid.start_row(), node, departure_hours, kFromStart,
             land ? land->BlockedFromStart() : nullptr, buf.earliest.data(), buf.pred.data(),
             buf.masked_f.data(), buf.masked_pred.data(), total);
  }
  DropLandNodes(land, 0, m, buf.earliest.data());
}

// Rank k -> rank k+1 on one thread; false when cancelled.
bool RelaxRanksSerial(const RouteGrid& grid, const GridLand* land, const NodeCostMaker& maker,
                      const CancelToken* cancel, SolverScratch& buf, Counters* total) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  for (int k = 0; k + 1 < n; ++k) {
    if (cancel && cancel->IsCancelled()) return false;
    RelaxRange(grid, land, maker, &buf.earliest[size_t(k) * m], k, 0, m,
               &buf.earliest[size_t(k + 1) * m], &buf.pred[size_t(k + 1) * m], buf.masked_f.data(),
               buf.masked_pred.data(), total);
    DropLandNodes(land, k + 1, m, &buf.earliest[size_t(k + 1) * m]);
  }
  return true;
}

// Rank k -> rank k+1 on `threads` threads, each relaxing a slice of rank k's nodes into rows of
// its own, merged at a barrier per rank; false when cancelled.
bool RelaxRanksThreaded(const RouteGrid& grid, const GridLand* land, const NodeCostMaker& maker,
                        int threads, int stride, const CancelToken* cancel, SolverScratch& buf,
                        Counters* total) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  bool cancelled = false;
  buf.thread_f.assign(size_t(threads) * m, kInf);
  buf.thread_pred.assign(size_t(threads) * m, kFromStart);
  std::vector<Counters> counters(threads);
  int k = 0;  // the rank being relaxed; advanced by the barrier's completion step
  bool stop = cancel && cancel->IsCancelled();
  auto merge = [&]() noexcept {
    double* f_next = &buf.earliest[size_t(k + 1) * m];
    int64_t* p_next = &buf.pred[size_t(k + 1) * m];
    for (int t = 0; t < threads; ++t) {
      double* tf = &buf.thread_f[size_t(t) * m];
      int64_t* tp = &buf.thread_pred[size_t(t) * m];
      for (int j = 0; j < m; ++j) {
        if (tf[j] < f_next[j]) {
          f_next[j] = tf[j];
          p_next[j] = tp[j];
        }
        tf[j] = kInf;
      }
    }
    DropLandNodes(land, k + 1, m, f_next);
    ++k;
    stop = k + 1 >= n || (cancel && cancel->IsCancelled());
    if (k + 1 < n && stop) cancelled = true;
  };
  SpinBarrier sync(threads, merge);
  auto work = [&](int t) {
    const int begin = int(int64_t{t} * m / threads), end = int(int64_t{t + 1} * m / threads);
    while (!stop) {
      RelaxRange(grid, land, maker, &buf.earliest[size_t(k) * m], k, begin, end,
                 &buf.thread_f[size_t(t) * m], &buf.thread_pred[size_t(t) * m],
                 &buf.masked_f[size_t(t) * stride], &buf.masked_pred[size_t(t) * stride],
                 &counters[t]);
      sync.ArriveAndWait();
    }
  };
  if (stop) return false;
  RunTeam(threads, work, counters, total);
  return !cancelled;
}

// Rank n -> F: F is the centre node of a virtual rank n+1, reached from every node of rank n.
// The earliest arrival at F in *best_finish, from node *best_i of rank n.
void RelaxToFinish(const RouteGrid& grid, const GridLand* land, const NodeCostMaker& maker,
                   const SolverScratch& buf, Counters* total, double* best_finish, int* best_i) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  NodeCost node;
  const double* last = &buf.earliest[size_t(n - 1) * m];
  for (int i = 0; i < m; ++i) {
    if (!(last[i] < kInf)) continue;
    ++total->arcs;
    if (land && land->BlockedToFinish(i)) {
      ++total->land;
      continue;
    }
    if (!maker.Make(grid.node(n - 1, i), last[i], grid.north_offset_deg(n - 1, i), &node)) {
      ++total->no_data;
      continue;
    }
    const RouteGrid::Arc arc = grid.finish_arc(i);
    const ArcSailing s = SailArc(node, arc.distance_nm, arc.frame_bearing_deg,
                                 arc.frame_bearing_sin, arc.frame_bearing_cos);
    if (!s.feasible) {
      ++total->no_speed;
      continue;
    }
    if (last[i] + s.hours < *best_finish) {
      *best_finish = last[i] + s.hours;
      *best_i = i;
    }
  }
}

// The route read back through the predecessors from node best_i of the last rank: its
// waypoints (S, one per rank, F), each describing the leg sailed from it, and its distance.
void DescribeRoute(const RouteGrid& grid, const NodeCostMaker& maker, const SolverScratch& buf,
                   const Trapezoid* trap, double departure_hours, int best_i, double best_finish,
                   RouteSolution* result) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  std::vector<int> path(n);
  path[n - 1] = best_i;
  for (int k = n - 1; k > 0; --k) path[k - 1] = int(buf.pred[size_t(k) * m + path[k]]);
  result->waypoints.resize(size_t(n) + 2);
  Waypoint& s = result->waypoints.front();
  s.time_hours = departure_hours;
  s.position = grid.start();
  if (trap) {
    DescribeTrapezoidLeg(grid.start_arc(path[0]), maker, grid.start_north_offset_deg(),
                         departure_hours, ArrivalFrom(grid.finish_arc(path[0])),
                         grid.node(0, path[0]), grid.north_offset_deg(0, path[0]),
                         buf.predicted[size_t(path[0])], &s);
  } else {
    DescribeLeg(grid.start_arc(path[0]), maker, grid.start_north_offset_deg(), &s);
  }
  double distance = s.leg_nm;
  for (int k = 0; k < n; ++k) {
    Waypoint& w = result->waypoints[size_t(k) + 1];
    w.time_hours = buf.earliest[size_t(k) * m + path[k]];
    w.position = grid.node(k, path[k]);
    const RouteGrid::Arc arc =
        k + 1 < n ? grid.arc(path[k], path[k + 1]) : grid.finish_arc(path[k]);
    if (trap) {
      const double sampled = buf.predicted[size_t(k) * m + path[k]];
      if (k + 1 < n) {
        DescribeTrapezoidLeg(arc, maker, grid.north_offset_deg(k, path[k]), sampled,
                             ArrivalFrom(grid.arc(path[k + 1], path[k])),
                             grid.node(k + 1, path[k + 1]),
                             grid.north_offset_deg(k + 1, path[k + 1]),
                             buf.predicted[size_t(k + 1) * m + path[k + 1]], &w);
      } else {
        DescribeTrapezoidLeg(arc, maker, grid.north_offset_deg(k, path[k]), sampled,
                             ArrivalAtFinish(grid, path[k]), grid.finish(), 0.0,
                             trap->finish_predicted(), &w);
      }
    } else {
      DescribeLeg(arc, maker, grid.north_offset_deg(k, path[k]), &w);
    }
    distance += w.leg_nm;
  }
  Waypoint& f = result->waypoints.back();
  f.time_hours = best_finish;
  f.position = grid.finish();
  DescribeFinish(maker, &f);
  result->distance_nm = distance;
}

}  // namespace

StatusOr<RouteSolution> SolveOnGrid(const RouteGrid& grid, const Polar& polar,
                                    const WeatherSource& data, double departure_hours,
                                    const SolveOptions& options, const CancelToken* cancel,
                                    SolverScratch* scratch, const GridLand* land, bool describe) {
  const auto started = std::chrono::steady_clock::now();
  if (Status s = ValidateSolveOptions(options); !s.ok()) return s;
  // Every weather lookup of the solve goes through `weather`: the data, or the data with their
  // last step held (only the times looked up change).
  std::optional<HeldWeather> held;
  if (options.hold_weather) held.emplace(data);
  const WeatherSource& weather = held ? static_cast<const WeatherSource&>(*held) : data;
  if (options.arc_model == ArcModel::kHull) polar.hull();  // built once, before the threads
  if (Status s = CheckSolveInputs(grid, land, weather, departure_hours); !s.ok()) return s;

  SolverScratch local_scratch;
  SolverScratch& buf = scratch ? *scratch : local_scratch;
  const int n = grid.ranks();
  const int m = grid.nodes_per_rank();
  const int threads = std::min(options.threads, m);
  buf.earliest.assign(size_t(n) * m, kInf);
  buf.pred.assign(size_t(n) * m, kFromStart);
  const int stride = std::max(m, grid.row_stride());  // rows and the start's row
  buf.masked_f.resize(size_t(threads) * stride);
  buf.masked_pred.resize(size_t(threads) * stride);
  const NodeCostMaker maker(polar, weather, options);

  RouteSolution result = EmptySolution(grid, departure_hours, options, held ? &*held : nullptr);
  Counters total;

  const bool trapezoid = options.arc_weather == ArcWeather::kTrapezoid;
  Trapezoid trap(grid, land, maker, buf);
  bool cancelled = false;
  double best_finish = kInf;
  int best_i = -1;
  if (trapezoid) {
    if (trap.Start(departure_hours, threads, &total)) {
      cancelled = !SolveTrapezoidRanks(trap, n, m, grid.row_stride(), threads, cancel, buf, &total);
      if (!cancelled) best_i = trap.Finish(&total, &best_finish);
    }
  } else {
    RelaxFromStart(grid, land, maker, departure_hours, buf, &total);
    if (threads == 1) {
      cancelled = !RelaxRanksSerial(grid, land, maker, cancel, buf, &total);
    } else if (n > 1) {
      cancelled = !RelaxRanksThreaded(grid, land, maker, threads, stride, cancel, buf, &total);
    }
  }
  if (cancelled) return absl::CancelledError("the solve was cancelled");
  if (!trapezoid) RelaxToFinish(grid, land, maker, buf, &total, &best_finish, &best_i);

  result.stats.arcs_evaluated = total.arcs;
  result.stats.infeasible.no_speed = total.no_speed;
  result.stats.infeasible.no_data = total.no_data;
  result.stats.infeasible.land = total.land;
  result.reachable = best_i >= 0;
  result.voyage_hours = result.reachable ? best_finish - departure_hours : kInf;
  if (result.reachable && describe) {
    DescribeRoute(grid, maker, buf, trapezoid ? &trap : nullptr, departure_hours, best_i,
                  best_finish, &result);
    if (held) {
      result.held_hours = HeldHours(departure_hours, best_finish, result.held_from_hours);
    }
  }
  result.stats.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace wxroute
