// Loading a 10-day 0.25 deg GFS subset over 40 x 30 deg (81 steps, wind) through the server's
// dataset cache (issue 13: <= 2 s and <= 500 MB resident; ecCodes start-up paid once per server
// process, not per request).
//
// The input is built at bench time in a temporary directory by bench/gfs_subset.h from the real
// GFS message data/weather/gfs_1p00_2023060112_f000.grib2 (161 x 121 points, 0..240 h every
// 3 h, 162 messages packed grid_complex_spatial_differencing as GFS is), with a manifest in
// <tmp>/weather/ as the server's data directory holds them. Each measurement runs in a fresh
// process (fork) so that ecCodes' one-time start-up shows where it is paid:
//   1. ecCodes start-up: a first and a second read of a small real GRIB file in one process;
//   2. a server without warm-up: its first dataset request, then a second request of the same
//      size (a new DataCache, so the file is really read again);
//   3. a server that warms ecCodes at start, before serving, as wxroute-server does
//      (WarmGribLibrary on GribFilesToWarm(data_dir)): the warm-up, then its first request;
//   4. steady state: 5 loads in one warmed process, median wall and CPU, peak RSS.
// Wall times depend on the machine's load (printed); CPU time and peak RSS much less.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "bench/bench_fixture.h"
#include "bench/gfs_subset.h"
#include "core/weather/grib_reader.h"
#include "server/data_cache.h"

namespace {

using wxroute::bench::Clock;

// As wxroute-server does at start-up (server/main.cc).
bool Warm(const std::string& data_dir) {
  const wxroute::Status s = wxroute::WarmGribLibrary(wxroute::GribFilesToWarm(data_dir));
  if (!s.ok()) std::fprintf(stderr, "warm-up failed: %s\n", std::string(s.message()).c_str());
  return s.ok();
}
using wxroute::bench::Median;
using wxroute::bench::Ms;

constexpr const char* kId = "gfs-0p25-10day-bench";

double CpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

// A /proc/self/status field in MiB (VmHWM: peak resident, VmRSS: resident now).
double StatusMiB(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::string key = std::string(field) + ":";
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::atof(line.c_str() + key.size()) / 1024.0;
  }
  return -1;
}

double MaxRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.2f %.2f %.2f", a, b, c);
  return buf;
}

// Runs fn in a fresh child process and waits for it; false when it failed.
bool InChild(const std::function<int()>& fn) {
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = fork();
  if (pid < 0) {
    std::perror("fork");
    return false;
  }
  if (pid == 0) {
    const int rc = fn();
    std::fflush(stdout);
    std::fflush(stderr);
    _exit(rc);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

struct Timing {
  double wall_ms = 0, cpu_ms = 0;
};

// One dataset request to a fresh server cache, as the first request after start pays it.
bool Request(const std::string& data_dir, Timing* t, std::string* summary = nullptr) {
  const Clock::time_point a = Clock::now();
  const double c = CpuMs();
  wxroute::server::DataCache cache(data_dir, "", size_t(2) << 30);
  auto ds = cache.GetDataset(kId);
  t->cpu_ms = CpuMs() - c;
  t->wall_ms = Ms(a, Clock::now());
  if (!ds.ok()) {
    std::fprintf(stderr, "load failed: %s\n", std::string(ds.status().message()).c_str());
    return false;
  }
  if (summary) {
    const auto s = (*ds)->Summaries().at(0);
    *summary = absl::StrFormat("%s %d x %d, %d steps every %g h, %.1f MiB of fields", s.kind,
                               s.grid.nlat, s.grid.nlon, s.steps, s.step_hours,
                               double((*ds)->MemoryBytes()) / (1 << 20));
  }
  return true;
}

void Print(const char* what, const Timing& t) {
  std::printf("  %-44s wall %8.1f ms  CPU %8.1f ms\n", what, t.wall_ms, t.cpu_ms);
}

}  // namespace

int main(int argc, char** argv) {
  // --keep: leave the temporary directory; --profile N [--no-warm-up | --warm-with-file]: only
  // N loads in this process after the file is built, warmed as the server does, not at all, or
  // by reading the 1 deg source file (for perf record / perf stat --no-inherit, valgrind).
  const std::string flag = argc > 1 ? argv[1] : "";
  const bool keep = flag == "--keep";
  const int profile_loads = flag == "--profile" && argc > 2 ? std::atoi(argv[2]) : 0;
  const std::string source =
      std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2023060112_f000.grib2";
  const char* tmp_env = std::getenv("TMPDIR");
  std::string tmpl = std::string(tmp_env && *tmp_env ? tmp_env : "/tmp") + "/gfsload-XXXXXX";
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::perror("mkdtemp");
    return 1;
  }
  const std::string dir = tmpl;
  std::filesystem::create_directories(dir + "/weather");
  const std::string grib = dir + "/weather/gfs_0p25_2023060112_f000-f240.grib2";

  std::printf("forecast load (issue 13): 10-day 0.25 deg GFS subset over 40 x 30 deg, wind\n");
  std::printf("  load average at start: %s (2 cores)\n", LoadAverage().c_str());
  // The file, in its own process (the generator uses ecCodes too).
  if (!InChild([&] {
        wxroute::bench::GfsSubsetSpec spec;
        spec.source_path = source;
        auto info = wxroute::bench::WriteGfsSubset(spec, grib);
        if (!info.ok()) {
          std::fprintf(stderr, "%s\n", std::string(info.status().message()).c_str());
          return 1;
        }
        std::printf("  input: %d messages, %d x %d points, %s, %.1f MB (from %s)\n", info->messages,
                    info->nlat, info->nlon, info->packing_type.c_str(), double(info->bytes) / 1e6,
                    source.c_str());
        return 0;
      })) {
    return 1;
  }
  {
    std::ofstream m(dir + "/weather/" + kId + ".json");
    m << "{\"id\": \"" << kId
      << "\", \"description\": \"GFS-like 0.25 deg 10 m wind, 0-240 h every 3 h, built from "
         "a real GFS message\", \"licence\": \"NOAA/NCEP GFS, public domain\", \"files\": "
         "[{\"path\": \"gfs_0p25_2023060112_f000-f240.grib2\"}]}\n";
  }

  bool ok = true;
  if (profile_loads >= 0 && flag == "--profile") {
    const std::string how = argc > 3 ? argv[3] : "";
    if (how == "--warm-with-file") {
      ok &= wxroute::ReadGribFile(source).ok();
    } else if (how != "--no-warm-up") {
      ok &= Warm(dir);
    }
    for (int i = 0; ok && i < profile_loads; ++i) {
      Timing t;
      ok &= Request(dir, &t);
    }
    std::filesystem::remove_all(dir);
    return ok ? 0 : 1;
  }
  // 1. ecCodes start-up: first vs second read of a small real file in a fresh process.
  ok &= InChild([&] {
    Timing first, second;
    for (Timing* t : {&first, &second}) {
      const Clock::time_point a = Clock::now();
      const double c = CpuMs();
      auto r = wxroute::ReadGribFile(source);
      t->cpu_ms = CpuMs() - c;
      t->wall_ms = Ms(a, Clock::now());
      if (!r.ok()) return 1;
    }
    std::printf("ecCodes start-up (fresh process, real 1 deg GFS file of 2 messages):\n");
    Print("first read", first);
    Print("second read", second);
    Print("start-up (first - second)",
          Timing{first.wall_ms - second.wall_ms, first.cpu_ms - second.cpu_ms});
    return 0;
  });
  // 2. A server that does not warm ecCodes: its first and second requests.
  ok &= InChild([&] {
    Timing first, second;
    std::string summary;
    if (!Request(dir, &first, &summary) || !Request(dir, &second)) return 1;
    std::printf("server without warm-up (fresh process): %s\n", summary.c_str());
    Print("first request (pays ecCodes start-up)", first);
    Print("second request (same load, new cache)", second);
    Print("paid by the first request only",
          Timing{first.wall_ms - second.wall_ms, first.cpu_ms - second.cpu_ms});
    return 0;
  });
  // 3. A server that warms ecCodes at start, as wxroute-server does.
  ok &= InChild([&] {
    Timing warm, first;
    const Clock::time_point a = Clock::now();
    const double c = CpuMs();
    if (!Warm(dir)) return 1;
    warm = {Ms(a, Clock::now()), CpuMs() - c};
    if (!Request(dir, &first)) return 1;
    std::printf("server with warm-up at start (fresh process, as wxroute-server):\n");
    Print("warm-up at start, before serving", warm);
    Print("first request", first);
    std::printf("  peak RSS of the process: VmHWM %.1f MiB, ru_maxrss %.1f MiB\n",
                StatusMiB("VmHWM"), MaxRssMiB());
    return 0;
  });
  // 4. Steady state.
  ok &= InChild([&] {
    if (!Warm(dir)) return 1;
    const double rss0 = StatusMiB("VmRSS");
    std::vector<double> walls, cpus;
    for (int i = 0; i < 5; ++i) {
      Timing t;
      if (!Request(dir, &t)) return 1;
      walls.push_back(t.wall_ms);
      cpus.push_back(t.cpu_ms);
    }
    const double peak = StatusMiB("VmHWM");
    std::printf("steady state (warmed process, 5 loads, each through a new DataCache):\n");
    std::printf("  load: median wall %.1f ms (min %.1f), median CPU %.1f ms\n", Median(walls),
                *std::min_element(walls.begin(), walls.end()), Median(cpus));
    std::printf("  peak RSS: VmHWM %.1f MiB, ru_maxrss %.1f MiB (%.1f MiB before the loads)\n",
                peak, MaxRssMiB(), rss0);
    std::printf("  target <= 2 s and <= 500 MB: %s\n",
                Median(walls) <= 2000 && peak * 1.048576 <= 500 ? "met" : "NOT met");
    return 0;
  });
  std::printf("  load average at end: %s\n", LoadAverage().c_str());
  if (!keep) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  } else {
    std::printf("  kept %s\n", dir.c_str());
  }
  return ok ? 0 : 1;
}
