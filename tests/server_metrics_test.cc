// The Prometheus text-format registry: exact rendering, histogram buckets, concurrency,
// escaping and misuse.
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/metrics.h"

namespace wxroute::server {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

TEST(Metrics, RendersTheExactExpositionText) {
  MetricsRegistry r;
  Family<Counter>& requests =
      r.AddCounter("wxroute_requests_total", "Requests answered.", {"method", "code", "transport"});
  Family<Gauge>& depth = r.AddGauge("wxroute_queue_depth", "Queued requests.");
  Family<Histogram>& seconds =
      r.AddHistogram("wxroute_solve_seconds", "Solve time, seconds.", {0.005, 0.5, 1});
  r.AddCounter("wxroute_cache_hits_total", "Cache hits.", {"kind"});  // no child yet
  r.AddCounter("wxroute_idle_total", "Never incremented.");

  requests.Labels({"SolveRoute", "OK", "grpc"}).Increment();
  requests.Labels({"SolveRoute", "OK", "grpc"}).Increment(2);
  requests.Labels({"ListPolars", "NOT_FOUND", "http"}).Increment();
  depth.Get().Set(3);
  seconds.Get().Observe(0.00390625);  // exact binary fractions keep the sum exact
  seconds.Get().Observe(0.75);
  seconds.Get().Observe(2);

  EXPECT_EQ(
      r.Render(),
      "# HELP wxroute_requests_total Requests answered.\n"
      "# TYPE wxroute_requests_total counter\n"
      "wxroute_requests_total{method=\"ListPolars\",code=\"NOT_FOUND\",transport=\"http\"} 1\n"
      "wxroute_requests_total{method=\"SolveRoute\",code=\"OK\",transport=\"grpc\"} 3\n"
      "# HELP wxroute_queue_depth Queued requests.\n"
      "# TYPE wxroute_queue_depth gauge\n"
      "wxroute_queue_depth 3\n"
      "# HELP wxroute_solve_seconds Solve time, seconds.\n"
      "# TYPE wxroute_solve_seconds histogram\n"
      "wxroute_solve_seconds_bucket{le=\"0.005\"} 1\n"
      "wxroute_solve_seconds_bucket{le=\"0.5\"} 1\n"
      "wxroute_solve_seconds_bucket{le=\"1\"} 2\n"
      "wxroute_solve_seconds_bucket{le=\"+Inf\"} 3\n"
      "wxroute_solve_seconds_sum 2.75390625\n"
      "wxroute_solve_seconds_count 3\n"
      "# HELP wxroute_cache_hits_total Cache hits.\n"
      "# TYPE wxroute_cache_hits_total counter\n"
      "# HELP wxroute_idle_total Never incremented.\n"
      "# TYPE wxroute_idle_total counter\n"
      "wxroute_idle_total 0\n");
}

TEST(Metrics, HistogramBucketsAreCumulativeAndUpperBoundsInclusive) {
  Histogram h({1, 2, 3});
  for (double v : {0.5, 1.0, -1.0, 1.5, 2.5, 2.5, 10.0}) h.Observe(v);
  h.Observe(std::numeric_limits<double>::quiet_NaN());  // ignored
  const Histogram::Snapshot s = h.Snap();
  EXPECT_THAT(s.upper_bounds, ElementsAre(1, 2, 3));
  EXPECT_THAT(s.cumulative, ElementsAre(3u, 4u, 6u, 7u));
  EXPECT_EQ(s.count, 7u);
  EXPECT_DOUBLE_EQ(s.sum, 17.0);

  Histogram with_inf({1, std::numeric_limits<double>::infinity()});  // +Inf is implicit
  EXPECT_THAT(with_inf.Snap().upper_bounds, ElementsAre(1));
}

TEST(Metrics, HistogramWithLabelsPutsLeLast) {
  MetricsRegistry r;
  Family<Histogram>& f = r.AddHistogram("t_seconds", "T.", {0.25}, {"method"});
  f.Labels({"SolveRoute"}).Observe(0.25);
  f.Labels({"SolveRoute"}).Observe(0.5);
  EXPECT_EQ(r.Render(),
            "# HELP t_seconds T.\n"
            "# TYPE t_seconds histogram\n"
            "t_seconds_bucket{method=\"SolveRoute\",le=\"0.25\"} 1\n"
            "t_seconds_bucket{method=\"SolveRoute\",le=\"+Inf\"} 2\n"
            "t_seconds_sum{method=\"SolveRoute\"} 0.75\n"
            "t_seconds_count{method=\"SolveRoute\"} 2\n");
}

TEST(Metrics, SolveSecondsBucketsRenderInOrder) {
  MetricsRegistry r;
  ServerMetrics m(r);
  m.solve_seconds.Get().Observe(0.42);
  const std::string text = r.Render();
  EXPECT_THAT(text, HasSubstr("wxroute_solve_seconds_bucket{le=\"0.005\"} 0\n"
                              "wxroute_solve_seconds_bucket{le=\"0.01\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("wxroute_solve_seconds_bucket{le=\"0.25\"} 0\n"
                              "wxroute_solve_seconds_bucket{le=\"0.5\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("wxroute_solve_seconds_bucket{le=\"600\"} 1\n"
                              "wxroute_solve_seconds_bucket{le=\"+Inf\"} 1\n"
                              "wxroute_solve_seconds_sum 0.42\n"
                              "wxroute_solve_seconds_count 1\n"));
  const std::vector<double> b = SolveSecondsBuckets();
  for (size_t i = 1; i < b.size(); ++i) EXPECT_LT(b[i - 1], b[i]);
}

TEST(Metrics, ConcurrentUpdatesFromEightThreadsSumCorrectly) {
  constexpr int kThreads = 8;
  constexpr int kPerThread = 50000;
  MetricsRegistry r;
  Family<Counter>& c = r.AddCounter("c_total", "C.", {"who"});
  Family<Gauge>& g = r.AddGauge("g", "G.");
  Family<Histogram>& h = r.AddHistogram("h_seconds", "H.", {0.5});
  std::atomic<bool> stop{false};
  std::thread renderer([&] {
    while (!stop) {
      const std::string text = r.Render();
      EXPECT_THAT(text, StartsWith("# HELP c_total C.\n"));
    }
  });
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      Counter& shared = c.Labels({"all"});
      for (int i = 0; i < kPerThread; ++i) {
        shared.Increment();
        c.Labels({t % 2 ? "odd" : "even"}).Increment(0.5);
        g.Get().Add(1);
        h.Get().Observe(i % 2 ? 0.25 : 1.0);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  stop = true;
  renderer.join();
  EXPECT_EQ(c.Labels({"all"}).Value(), kThreads * kPerThread);
  EXPECT_EQ(c.Labels({"odd"}).Value(), kThreads / 2 * kPerThread * 0.5);
  EXPECT_EQ(c.Labels({"even"}).Value(), kThreads / 2 * kPerThread * 0.5);
  EXPECT_EQ(g.Get().Value(), kThreads * kPerThread);
  const Histogram::Snapshot s = h.Get().Snap();
  EXPECT_EQ(s.count, static_cast<uint64_t>(kThreads * kPerThread));
  EXPECT_EQ(s.cumulative[0], static_cast<uint64_t>(kThreads * kPerThread / 2));
  EXPECT_EQ(s.sum, kThreads * (kPerThread / 2) * 1.25);
  EXPECT_THAT(r.Render(), HasSubstr("c_total{who=\"all\"} 400000\n"));
}

TEST(Metrics, EscapesLabelValuesAndHelp) {
  EXPECT_EQ(EscapeLabelValue("plain"), "plain");
  EXPECT_EQ(EscapeLabelValue("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
  EXPECT_EQ(EscapeHelp("a \"quoted\" back\\slash\nnext"), "a \"quoted\" back\\\\slash\\nnext");

  MetricsRegistry r;
  r.AddCounter("e_total", "Line one\nline \\two", {"path"})
      .Labels({"C:\\dir\\\"x\"\n"})
      .Increment();
  EXPECT_EQ(r.Render(),
            "# HELP e_total Line one\\nline \\\\two\n"
            "# TYPE e_total counter\n"
            "e_total{path=\"C:\\\\dir\\\\\\\"x\\\"\\n\"} 1\n");
}

TEST(Metrics, FormatsValuesAsPrometheusDoes) {
  EXPECT_EQ(FormatMetricValue(0), "0");
  EXPECT_EQ(FormatMetricValue(1), "1");
  EXPECT_EQ(FormatMetricValue(-2.5), "-2.5");
  EXPECT_EQ(FormatMetricValue(0.005), "0.005");
  EXPECT_EQ(FormatMetricValue(123456789), "123456789");
  EXPECT_EQ(FormatMetricValue(400000), "400000");
  EXPECT_EQ(FormatMetricValue(-3), "-3");
  EXPECT_EQ(FormatMetricValue(-0.0), "0");
  EXPECT_EQ(FormatMetricValue(1e21), "1e+21");
  EXPECT_EQ(FormatMetricValue(0.0001), "0.0001");
  EXPECT_EQ(FormatMetricValue(0.00001), "1e-05");
  EXPECT_EQ(FormatMetricValue(0.1 + 0.2), "0.30000000000000004");  // reads back exactly
  EXPECT_EQ(FormatMetricValue(1234.5), "1234.5");
  EXPECT_EQ(FormatMetricValue(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(FormatMetricValue(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(FormatMetricValue(std::nan("")), "NaN");
}

TEST(Metrics, CountersOnlyGoUpAndGaugesGoBothWays) {
  Counter c;
  c.Increment(2);
  c.Increment(-1);
  c.Increment(std::nan(""));
  EXPECT_EQ(c.Value(), 2);
  Gauge g;
  g.Set(5);
  g.Add(-7.5);
  EXPECT_EQ(g.Value(), -2.5);
}

TEST(Metrics, BoundChildrenReadTheirSourceAtRenderTime) {
  MetricsRegistry r;
  ServerMetrics m(r);
  int depth = 2;
  m.queue_depth.Bind({}, [&depth] { return static_cast<double>(depth); });
  m.cache_hits.Bind({"dataset"}, [] { return 41.0; });
  EXPECT_THAT(r.Render(), HasSubstr("\nwxroute_queue_depth 2\n"));
  depth = 5;
  const std::string text = r.Render();
  EXPECT_THAT(text, HasSubstr("\nwxroute_queue_depth 5\n"));
  EXPECT_THAT(text, HasSubstr("\nwxroute_cache_hits_total{kind=\"dataset\"} 41\n"));
  m.requests.Labels({"SolveRoute", "OK", "http"}).Increment();
  EXPECT_THAT(r.Render(), HasSubstr("\nwxroute_requests_total{method=\"SolveRoute\",code=\"OK\","
                                    "transport=\"http\"} 1\n"));
  // Every server family is there, in registration order.
  const std::vector<std::string> order = {
      "wxroute_requests_total",        "wxroute_queue_depth",      "wxroute_busy_workers",
      "wxroute_solve_seconds",         "wxroute_cache_hits_total", "wxroute_cache_misses_total",
      "wxroute_cache_evictions_total", "wxroute_cache_bytes"};
  size_t at = 0;
  for (const std::string& name : order) {
    const size_t pos = text.find("# TYPE " + name + " ");
    ASSERT_NE(pos, std::string::npos) << name;
    EXPECT_GE(pos, at) << name;
    at = pos;
  }
}

TEST(Metrics, MisuseThrows) {
  MetricsRegistry r;
  EXPECT_THROW(r.AddCounter("1abc", "x"), std::invalid_argument);
  EXPECT_THROW(r.AddCounter("a-b", "x"), std::invalid_argument);
  EXPECT_THROW(r.AddCounter("", "x"), std::invalid_argument);
  EXPECT_NO_THROW(r.AddCounter("ns:ok_total", "x"));
  EXPECT_THROW(r.AddGauge("ns:ok_total", "again"), std::invalid_argument);
  EXPECT_THROW(r.AddCounter("l1_total", "x", {"__reserved"}), std::invalid_argument);
  EXPECT_THROW(r.AddCounter("l2_total", "x", {"a:b"}), std::invalid_argument);
  EXPECT_THROW(r.AddCounter("l3_total", "x", {"a", "a"}), std::invalid_argument);
  EXPECT_NO_THROW(r.AddCounter("l4_total", "x", {"le"}));  // only histograms reserve "le"
  EXPECT_THROW(r.AddHistogram("h1", "x", {1}, {"le"}), std::invalid_argument);
  EXPECT_THROW(r.AddHistogram("h2", "x", {2, 1}), std::invalid_argument);
  EXPECT_THROW(r.AddHistogram("h3", "x", {1, 1}), std::invalid_argument);
  EXPECT_THROW(r.AddHistogram("h4", "x", {std::nan("")}), std::invalid_argument);
  Family<Counter>& f = r.AddCounter("f_total", "x", {"a", "b"});
  EXPECT_THROW(f.Labels({"only-one"}), std::invalid_argument);
  EXPECT_THROW(f.Get(), std::invalid_argument);
  // Failed registrations left nothing behind.
  EXPECT_THAT(r.Render(), Not(HasSubstr("h2")));
  EXPECT_NO_THROW(r.AddHistogram("h2", "x", {1, 2}));
}

}  // namespace
}  // namespace wxroute::server
