// Writes the GFS-like forecast file of bench/gfs_subset.h (the load benchmark's input).
// Usage: make_gfs_subset SOURCE.grib2 OUT.grib2 [STEP_DEG STEPS]
//   defaults: 0.25 deg over 15-45 N x 280-320 E, 81 steps of 3 h (0..240 h).
#include <cstdio>
#include <cstdlib>

#include "bench/gfs_subset.h"

int main(int argc, char** argv) {
  if (argc != 3 && argc != 5) {
    std::fprintf(stderr, "usage: %s SOURCE.grib2 OUT.grib2 [STEP_DEG STEPS]\n", argv[0]);
    return 2;
  }
  wxroute::bench::GfsSubsetSpec spec;
  spec.source_path = argv[1];
  if (argc == 5) {
    spec.step_deg = std::atof(argv[3]);
    spec.steps = std::atoi(argv[4]);
  }
  auto info = wxroute::bench::WriteGfsSubset(spec, argv[2]);
  if (!info.ok()) {
    std::fprintf(stderr, "%s\n", std::string(info.status().message()).c_str());
    return 1;
  }
  std::printf("%s: %d messages, %d x %d points, %s, %zu bytes\n", argv[2], info->messages,
              info->nlat, info->nlon, info->packing_type.c_str(), info->bytes);
  return 0;
}
