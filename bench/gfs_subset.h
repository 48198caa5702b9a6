// Builds a GFS-like 10 m wind forecast file from a real GFS GRIB2 message, for the load benchmark
// (bench/forecast_load_bench.cc) and its correctness test (tests/gfs_subset_test.cc).
//
// The source is a real NCEP GFS GRIB2 file holding 10u and 10v (data/weather/
// gfs_1p00_2023060112_f000.grib2: global 1 deg, grid_complex_spatial_differencing, as GFS
// pgrb2 files are packed). Each output message is a clone of the source's own 10u or 10v
// message, so every key the real file has is kept (discipline 0, category 2, number 2/3,
// typeOfFirstFixedSurface 103 at 10 m, centre kwbc, the run's date and time, the packing type,
// decimal scale factor and spatial differencing order), with only these changed:
//   - the grid: regular lat/lon from north to south and west to east (as GFS and NOMADS' GRIB
//     filter write it), `step_deg` apart over [south, north] x [west, east];
//   - the forecast step (forecastTime, hours): 0, step_hours, ..., (steps - 1) * step_hours;
//   - the values: the real field interpolated bilinearly (in lat/lon, periodic in longitude)
//     at the point displaced by Displacement(t): the real wind pattern drifting smoothly east
//     and swinging north and south, so that every step differs and is known exactly.
// Messages are written in GFS file order: per step, 10u then 10v.
#pragma once

#include <string>

#include "core/common/status.h"

namespace wxroute::bench {

struct GfsSubsetSpec {
  std::string source_path;  // a real GFS GRIB2 file with global 10u/10v on a regular grid
  double south_deg = 15, north_deg = 45;  // 30 deg of latitude
  double west_deg = 280, east_deg = 320;  // 40 deg of longitude (0..360 convention)
  double step_deg = 0.25;
  int steps = 81;      // forecast steps 0, step_hours, ...
  int step_hours = 3;  // 81 steps of 3 h: 0..240 h (10 days)
};

// The displacement of the real field sampled at step `t_hours`: the value written at (lat, lon)
// is the real field at (lat - dlat, lon - dlon). dlon = 0.05 deg/h (12 deg over 10 days), dlat
// = 1.5 deg * sin(2 pi t / 96 h).
void Displacement(double t_hours, double* dlat_deg, double* dlon_deg);

// What was written.
struct GfsSubsetInfo {
  int nlat = 0, nlon = 0;
  int messages = 0;
  size_t bytes = 0;
  std::string packing_type;  // of the messages written (that of the source)
};

// Writes the file to `out_path`. Errors: the source cannot be read or lacks 10u/10v on a global
// regular grid, the spec is out of bounds, ecCodes refuses a key, the output cannot be written.
// Uses ecCodes: the caller must not use it concurrently (GribLibraryMutex()).
StatusOr<GfsSubsetInfo> WriteGfsSubset(const GfsSubsetSpec& spec, const std::string& out_path);

}  // namespace wxroute::bench
