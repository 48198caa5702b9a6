// 31 members (a GEFS-sized ensemble) routed at d_n 10 with error bars, Upolu -> Moorea
// (1284.5 nm), land on (GSHHG i), Boeck canoe, geometry cached: the issue's target is <= 2 s on
// 2 cores. The members are the synthetic field with 31 seeds (the same region and time axis,
// 0.5 deg, 6 h, waves; no currents), standing in for perturbed forecasts: each member's solve
// costs what a real member's would. Prints the wall time with 1 and 2 threads, the per-member
// mean, the peak memory, and the budget of the last run.
//
// `ensemble_bench load` measures loading instead: a 31-member manifest of per-member files (31
// copies of the 128 KB GFS forecast in data/weather, in a fresh temporary folder), loaded 5 times
// through Dataset::FromManifest, and the 3-member GRIB file of tests/data (members keyed by
// number in one file) 5 times through Dataset::FromFiles; prints the median wall and CPU time of
// a load.
//
// `ensemble_bench memory` measures the issue's memory bound: a 31-member 0.5 deg 10-day ensemble
// over 40 x 30 deg (35 S - 5 S, 175 W - 135 W; 3-hourly wind and waves, as GEFS 0.5 deg to
// 240 h), written as 31 CF NetCDF files (`wxroute weather synth`'s writer, seeds 1985..2015) with
// a per-member manifest in a fresh temporary folder, loaded as one ensemble dataset
// (Dataset::FromManifest) and all 31 members solved in this process (SolveEnsemble, 2 threads,
// Upolu -> Moorea, d_n 10 with error bars). Prints the peak resident set after the load and after
// the solves (getrusage ru_maxrss).
#include <stdlib.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench/bench_fixture.h"
#include "core/ensemble/ensemble.h"
#include "core/weather/dataset.h"
#include "core/weather/netcdf_writer.h"
#include "core/weather/synthetic_weather.h"

namespace wxroute::bench {
namespace {

std::vector<EnsembleMember> Members(Router& router, int count) {
  RouteRequest r;
  r.start = kUpolu;
  r.finish = kMoorea;
  r.dn_nm = 10;
  r.lattice = Lattice::kPaper;
  std::vector<EnsembleMember> members;
  for (int k = 0; k < count; ++k) {
    SyntheticWeatherSpec s;
    s.seed = uint64_t(1985 + k);
    s.region = PadBox(*router.Region(r), 2.0);
    s.begin_hours = kDeparture1985 - 6;
    s.end_hours = kDeparture1985 + 45 * 24;
    s.currents = false;
    members.push_back(
        {k, k == 0 ? "control" : "member " + std::to_string(k), *MakeSyntheticWeather(s)});
  }
  return members;
}

double Run(Router& router, const RouteRequest& request, const Polar& polar,
           const std::vector<EnsembleMember>& members, int threads, EnsembleResult* out) {
  EnsembleOptions options;
  options.threads = threads;
  const auto t0 = Clock::now();
  auto result = SolveEnsemble(router, request, polar, members, options);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (!result.ok()) {
    std::fprintf(stderr, "ensemble failed: %s\n", std::string(result.status().message()).c_str());
    std::exit(1);
  }
  *out = *result;
  return ms;
}

double CpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) / 1e6;
}

int Load() {
  namespace fs = std::filesystem;
  std::string tmpl = (fs::temp_directory_path() / "ensemble_bench_XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::fprintf(stderr, "cannot make a temporary folder\n");
    return 1;
  }
  const fs::path dir(tmpl);
  const std::string gfs =
      std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2017090618_f000-f144_caribbean.grib2";
  std::string members;
  for (int k = 0; k < 31; ++k) {
    const std::string name = "gep" + std::to_string(k) + ".grib2";
    fs::copy_file(gfs, dir / name);
    members += (k ? ", " : "") + std::string("{\"number\": ") + std::to_string(k) +
               ", \"files\": [{\"path\": \"" + name + "\"}]}";
  }
  std::ofstream(dir / "ens.json") << R"({"id": "ens31", "description": "31 copies", )"
                                  << R"("licence": "l", "members": [)" << members << "]}";
  std::vector<double> wall, cpu;
  for (int i = 0; i < 5; ++i) {
    const double c0 = CpuMs();
    const auto t0 = Clock::now();
    auto d = Dataset::FromManifest((dir / "ens.json").string());
    wall.push_back(Ms(t0, Clock::now()));
    cpu.push_back(CpuMs() - c0);
    if (!d.ok() || (*d)->members().size() != 31) {
      std::fprintf(stderr, "load failed: %s\n", std::string(d.status().message()).c_str());
      return 1;
    }
  }
  std::printf("31 per-member files (128 KB GFS GRIB2 each), Dataset::FromManifest, 5 loads\n");
  std::printf("  first load: %8.1f ms wall, %8.1f ms CPU (ecCodes start-up included)\n", wall[0],
              cpu[0]);
  std::printf("  median    : %8.1f ms wall, %8.1f ms CPU\n", Median(wall), Median(cpu));
  // One GRIB file whose messages carry 3 member numbers (tests/data/weather/ensemble).
  const std::string ens3 =
      std::string(WXROUTE_DATA_DIR) + "/../tests/data/weather/ensemble/gfs_ens3_caribbean.grib2";
  wall.clear();
  cpu.clear();
  for (int i = 0; i < 5; ++i) {
    const double c0 = CpuMs();
    const auto t0 = Clock::now();
    auto d = Dataset::FromFiles({ens3});
    wall.push_back(Ms(t0, Clock::now()));
    cpu.push_back(CpuMs() - c0);
    if (!d.ok() || (*d)->members().size() != 3) {
      std::fprintf(stderr, "load failed: %s\n", std::string(d.status().message()).c_str());
      return 1;
    }
  }
  std::printf("1 GRIB2 file of 3 members (gfs_ens3_caribbean), Dataset::FromFiles, 5 loads\n");
  std::printf("  median    : %8.1f ms wall, %8.1f ms CPU\n", Median(wall), Median(cpu));
  fs::remove_all(dir);
  return 0;
}

double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;
}

int Memory() {
  namespace fs = std::filesystem;
  std::string tmpl = (fs::temp_directory_path() / "ensemble_memory_XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::fprintf(stderr, "cannot make a temporary folder\n");
    return 1;
  }
  const fs::path dir(tmpl);
  constexpr int kMembers = 31;
  SyntheticWeatherSpec spec;
  spec.region = {-35, -5, -175, -135};  // 30 deg of latitude x 40 deg of longitude
  spec.begin_hours = kDeparture1985 - 6;
  spec.end_hours = spec.begin_hours + 240;  // 10 days
  spec.step_hours = 3;
  spec.resolution_deg = 0.5;
  spec.waves = true;
  spec.currents = false;
  std::string members;
  int64_t bytes = 0;
  const auto w0 = Clock::now();
  for (int k = 0; k < kMembers; ++k) {
    spec.seed = uint64_t(1985 + k);
    auto fields = MakeSyntheticFields(spec);
    if (!fields.ok()) {
      std::fprintf(stderr, "synth failed: %s\n", std::string(fields.status().message()).c_str());
      return 1;
    }
    const std::string name = "gep" + std::to_string(k) + ".nc";
    if (Status st = WriteNetcdfWeather((dir / name).string(), *fields, DescribeSyntheticSpec(spec),
                                       "ensemble_bench memory");
        !st.ok()) {
      std::fprintf(stderr, "write failed: %s\n", std::string(st.message()).c_str());
      return 1;
    }
    bytes += int64_t(fs::file_size(dir / name));
    members += (k ? ", " : "") + std::string("{\"number\": ") + std::to_string(k) +
               ", \"files\": [{\"path\": \"" + name + "\"}]}";
  }
  std::ofstream(dir / "ens.json") << R"({"id": "ens31", "description": "31 synthetic members", )"
                                  << R"("licence": "l", "members": [)" << members << "]}";
  const double written_rss = PeakRssMb();
  std::printf(
      "31 members, 0.5 deg, 40 x 30 deg (81 x 61 points), 10 days 3-hourly (81 steps), "
      "wind and waves: %.1f MB of NetCDF written in %.1f s (peak RSS while writing one "
      "member at a time %.1f MB)\n",
      double(bytes) / 1e6, Ms(w0, Clock::now()) / 1e3, written_rss);
  const auto l0 = Clock::now();
  auto dataset = Dataset::FromManifest((dir / "ens.json").string());
  if (!dataset.ok() || (*dataset)->members().size() != size_t(kMembers)) {
    std::fprintf(stderr, "load failed: %s\n", std::string(dataset.status().message()).c_str());
    return 1;
  }
  std::printf("  loaded as one ensemble dataset in %.1f s; held by the fields: %.1f MB\n",
              Ms(l0, Clock::now()) / 1e3, double((*dataset)->MemoryBytes()) / 1e6);
  std::printf("  peak RSS after the load  : %8.1f MB\n", PeakRssMb());
  auto chosen = ChooseMembers("ens31", (*dataset)->members(), {});
  if (!chosen.ok()) {
    std::fprintf(stderr, "members: %s\n", std::string(chosen.status().message()).c_str());
    return 1;
  }
  const Polar polar = LoadBoeck();
  Router router;
  RouteRequest request;
  // Upolu to open sea NNW of Aitutaki (about 720 nm): the canoe arrives inside the 10 days
  // (Upolu -> Moorea takes it longer than the forecast lasts).
  request.start = kUpolu;
  request.finish = {-16.2, -159.5};
  request.departure_hours = kDeparture1985;
  request.dn_nm = 10;
  EnsembleResult result;
  const double ms = Run(router, request, polar, *chosen, 2, &result);
  std::printf(
      "  31 members solved (Upolu to 16.2 S 159.5 W, %.0f nm; d_n 10, error bars, land i, "
      "P +-5 %%, 2 threads) in %.1f s\n",
      HaversineNm(request.start, request.finish), ms / 1e3);
  for (const MemberRoute& m : result.members) {
    if (!m.reachable) {
      std::printf("  member %d did not arrive: %s\n", m.number,
                  m.error.empty() ? "no route" : m.error.c_str());
      break;
    }
  }
  std::printf("  arrived %d of %d; P50 %.2f h; budget: %s\n", result.arrival.arrived,
              result.arrival.members, result.arrival.p50_hours.value_or(-1),
              result.budget.verdict.c_str());
  std::printf("  peak RSS after the solves: %8.1f MB (the issue's bound: 2048 MB)\n", PeakRssMb());
  fs::remove_all(dir);
  return PeakRssMb() <= 2048 ? 0 : 2;
}

int Main() {
  const Polar polar = LoadBoeck();
  Router router;
  const std::vector<EnsembleMember> members = Members(router, 31);
  RouteRequest request;
  request.start = kUpolu;
  request.finish = kMoorea;
  request.departure_hours = kDeparture1985;
  request.dn_nm = 10;
  EnsembleResult result;
  const double first = Run(router, request, polar, members, 2, &result);
  std::printf("31 members, d_n 10 with error bars (10/12.5/15/17.5/20 nm), land i, P +-5 %%\n");
  std::printf("  first run, geometry built too, 2 threads : %8.1f ms\n", first);
  for (int threads : {1, 2}) {
    std::vector<double> times;
    for (int i = 0; i < 3; ++i)
      times.push_back(Run(router, request, polar, members, threads, &result));
    std::sort(times.begin(), times.end());
    std::printf(
        "  geometry cached, %d thread%s (median of 3) : %8.1f ms (%.1f ms a solve: 31 "
        "members and the 2 performance solves)\n",
        threads, threads == 1 ? " " : "s", times[1], times[1] / 33.0);
  }
  std::printf("  arrived %d of %d; mean %.2f h, sd %.2f h, P10/P50/P90 %.2f/%.2f/%.2f h\n",
              result.arrival.arrived, result.arrival.members, result.arrival.mean_hours,
              result.arrival.sd_hours, result.arrival.p10_hours.value_or(-1),
              result.arrival.p50_hours.value_or(-1), result.arrival.p90_hours.value_or(-1));
  std::printf("  budget: %s\n", result.budget.verdict.c_str());
  std::printf("  corridor ring: %zu points\n", result.corridor.size());
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("  peak memory: %.1f MB resident (31 members' weather included)\n",
              double(usage.ru_maxrss) / 1024.0);
  return 0;
}

}  // namespace
}  // namespace wxroute::bench

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "load") return wxroute::bench::Load();
  if (argc > 1 && std::string(argv[1]) == "memory") return wxroute::bench::Memory();
  return wxroute::bench::Main();
}
