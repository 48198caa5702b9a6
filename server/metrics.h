// A small registry of Prometheus metrics rendered in the text exposition format (version
// 0.0.4): counters, gauges and histograms, each a family of children told apart by label
// values.
//
// Why not a library: Debian does package prometheus-cpp (prometheus-cpp-dev 1.0), but its
// development package drags in civetweb (a second embedded HTTP server beside cpp-httplib) and
// libcurl for the push gateway, to render what is a few hundred lines of text formatting here;
// the server already has its HTTP endpoint.
//
// Use: register every family once at start-up, then update children from any thread:
//
//   MetricsRegistry registry;
//   ServerMetrics m(registry);
//   m.requests.Labels({"SolveRoute", "OK", "grpc"}).Increment();
//   m.solve_seconds.Get().Observe(0.42);
//   m.queue_depth.Bind({}, [&pool] { return double(pool.queue_depth()); });
//   std::string body = registry.Render();   // served with kPrometheusContentType
//
// Families render in registration order, children in the order of their label values.
// Thread safety: everything may be called from any thread. Updates are lock-free atomics;
// Labels() takes the family's lock (cache the reference on hot paths); Render() takes the
// registry's and each family's lock in turn and calls bound sources under the family's lock, so
// a source must not touch the metrics registry.
//
// Misuse that is a programming error (an invalid or repeated metric name, an invalid label
// name, the wrong number of label values, unsorted histogram bounds) throws
// std::invalid_argument.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <vector>

namespace wxroute::server {

// The Content-Type of Render()'s output.
inline constexpr char kPrometheusContentType[] = "text/plain; version=0.0.4; charset=utf-8";

// A monotonically increasing value.
class Counter {
 public:
  // Adds `by` (>= 0; a negative or NaN `by` is ignored: counters only go up). Lock-free.
  void Increment(double by = 1.0);
  // The current value: the bound source's if the child is bound (see Family::Bind).
  double Value() const;

 private:
  template <typename>
  friend class Family;
  std::atomic<double> value_{0.0};
  std::function<double()> source_;
};

// A value that goes up and down.
class Gauge {
 public:
  // Sets / adds to the value. Lock-free.
  void Set(double value);
  void Add(double by);
  // The current value: the bound source's if the child is bound (see Family::Bind).
  double Value() const;

 private:
  template <typename>
  friend class Family;
  std::atomic<double> value_{0.0};
  std::function<double()> source_;
};

// Observations counted into fixed buckets (upper bounds inclusive, "le"), with their sum.
class Histogram {
 public:
  // `upper_bounds` strictly increasing and finite; the +Inf bucket is implicit (a trailing +Inf
  // given here is dropped).
  explicit Histogram(std::vector<double> upper_bounds);

  // Counts `value` into the first bucket whose bound is >= value, and adds it to the sum. NaN
  // is ignored. Lock-free.
  void Observe(double value);

  struct Snapshot {
    std::vector<double> upper_bounds;  // without the +Inf
    std::vector<uint64_t> cumulative;  // one per bound, then the +Inf bucket (== count)
    uint64_t count = 0;
    double sum = 0;
  };
  // A consistent-enough copy: counts are read once each, so cumulative counts never decrease
  // and the +Inf bucket equals `count`.
  Snapshot Snap() const;

 private:
  std::vector<double> bounds_;
  std::unique_ptr<std::atomic<uint64_t>[]> counts_;  // bounds_.size() + 1 (the last: +Inf)
  std::atomic<double> sum_{0.0};
};

namespace metrics_internal {
// What the registry needs of a family of any type.
class FamilyBase {
 public:
  virtual ~FamilyBase() = default;
  virtual void Render(std::string* out) const = 0;
};
}  // namespace metrics_internal

// A metric name with its help text, label names and children.
template <typename T>
class Family : public metrics_internal::FamilyBase {
 public:
  // The child with these label values (one per label name, in the same order), created at
  // zero on first use. The reference stays valid as long as the registry. Throws
  // std::invalid_argument for the wrong number of values.
  T& Labels(const std::vector<std::string>& values);
  // The child of a family without labels.
  T& Get() { return Labels({}); }

  // Makes the child with these label values read its value from `source` at render time (for
  // values kept elsewhere: queue depth, cache counters). Counters and gauges only. The child's
  // own updates are then ignored. Bind at start-up: Render is synchronised with Bind, a
  // concurrent child.Value() is not.
  void Bind(const std::vector<std::string>& values,
            std::function<double()> source) requires(!std::is_same_v<T, Histogram>);

  const std::string& name() const { return name_; }

  // Use MetricsRegistry::Add*.
  Family(std::string name, std::string help, std::vector<std::string> label_names,
         std::function<std::unique_ptr<T>()> make);
  void Render(std::string* out) const override;

 private:
  const std::string name_;
  const std::string help_;
  const std::vector<std::string> label_names_;
  const std::function<std::unique_ptr<T>()> make_;
  mutable std::mutex mu_;
  std::map<std::vector<std::string>, std::unique_ptr<T>> children_;
};

class MetricsRegistry {
 public:
  MetricsRegistry() = default;
  MetricsRegistry(const MetricsRegistry&) = delete;
  MetricsRegistry& operator=(const MetricsRegistry&) = delete;

  // Register a family. `name` matches [a-zA-Z_:][a-zA-Z0-9_:]* and is not registered yet;
  // label names match [a-zA-Z_][a-zA-Z0-9_]*, do not start with "__" and do not repeat
  // (histograms: and are not "le"). A family without labels has its one child from the start.
  // The reference stays valid as long as the registry.
  Family<Counter>& AddCounter(const std::string& name, const std::string& help,
                              std::vector<std::string> label_names = {});
  Family<Gauge>& AddGauge(const std::string& name, const std::string& help,
                          std::vector<std::string> label_names = {});
  Family<Histogram>& AddHistogram(const std::string& name, const std::string& help,
                                  std::vector<double> upper_bounds,
                                  std::vector<std::string> label_names = {});

  // Every family in the text exposition format: "# HELP", "# TYPE", then one line per sample;
  // help text and label values escaped ('\\', '"' in label values, newlines).
  std::string Render() const;

 private:
  void Reserve(const std::string& name, const std::vector<std::string>& label_names,
               bool histogram);

  mutable std::mutex mu_;
  std::vector<std::unique_ptr<metrics_internal::FamilyBase>> families_;
  std::vector<std::string> names_;
};

// Bucket upper bounds of wxroute_solve_seconds, seconds: 5 ms to 10 minutes.
std::vector<double> SolveSecondsBuckets();

// The server's metrics, registered on `registry` in this order.
struct ServerMetrics {
  explicit ServerMetrics(MetricsRegistry& registry);

  Family<Counter>& requests;          // wxroute_requests_total{method,code,transport}
  Family<Gauge>& queue_depth;         // wxroute_queue_depth
  Family<Gauge>& busy_workers;        // wxroute_busy_workers
  Family<Histogram>& solve_seconds;   // wxroute_solve_seconds (SolveSecondsBuckets)
  Family<Counter>& cache_hits;        // wxroute_cache_hits_total{kind="dataset"|"polar"}
  Family<Counter>& cache_misses;      // wxroute_cache_misses_total{kind}
  Family<Counter>& cache_evictions;   // wxroute_cache_evictions_total{kind}
  Family<Gauge>& cache_bytes;         // wxroute_cache_bytes{kind}
  Family<Counter>& study_departures;  // wxroute_study_departures_total{source="solved"|"stored"}
  Family<Counter>& study_solves;      // wxroute_study_solves_total
};

// Helpers of the format, exposed for the tests: a number as Prometheus reads it (whole numbers
// below 2^53 in full: "400000"; others with the fewest digits that read back exactly, in "%g"
// style: "0.25", "0.0001", "1e-05", "1e+21"; "+Inf", "-Inf", "NaN"); a label value escaped; a
// help text escaped.
std::string FormatMetricValue(double value);
std::string EscapeLabelValue(const std::string& value);
std::string EscapeHelp(const std::string& help);

}  // namespace wxroute::server
