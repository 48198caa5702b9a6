// Reading wind, waves and surface currents from GRIB edition 1 and 2 files with ECMWF's ecCodes
// C API.
//
// What is recognised (by ecCodes paramId, and for GRIB2 also by discipline/category/number):
//   wind      10u/10v (paramId 165/166, GRIB2 0/2/2 and 0/2/3 at 10 m), or u/v (131/132) on the
//             level GribReadOptions::wind_level names ("1000hPa", "100m", ...)
//   waves     significant height swh / NCEP HTSGW (140229, 3100, GRIB2 10/0/3) and the direction
//             the waves come from: mean direction mwd (140230, GRIB2 10/0/14), or when the file
//             has none, NCEP's WVDIR (260232, 3101, GRIB2 10/0/4, direction of wind waves);
//             both are taken as "from", degrees clockwise from north, as WMO and NCEP define them
//   currents  ocu/ocv, NCEP UOGRD/VOGRD (151131/151132, 3049/3050, GRIB2 10/1/2 and 10/1/3);
//             when they are on several levels, the shallowest is taken
// Everything else is listed in WeatherFileContents::notes as ignored.
//
// Grids: regular lat/lon in any of the four scanning directions (rows kept in file order, so the
// LatLonGrid's dlat is negative for north-to-south files; columns always west to east; a grid
// whose columns wrap the globe gets dlon = 360 / Ni exactly so that IsGlobal() holds). Reduced
// lat/lon (`reduced_ll`, ECMWF wave model) is regridded on load to a regular grid with the
// spacing of its longest row: each row is interpolated linearly in longitude between its two
// neighbouring points (periodically for global rows), a target point is missing when a
// neighbour with non-zero weight is missing, rows without points are all missing; a note says
// so. Every other grid type (reduced_gg, regular_gg, rotated_ll, lambert, ...) is refused with
// InvalidArgument naming the grid type and the file: Gaussian latitudes are not evenly spaced,
// so such a field cannot be put on a LatLonGrid without a real interpolation; regrid it first
// (e.g. MARS/CDS "grid" keyword, or cdo remapbil).
//
// Missing values (bitmap, or missing-value management in complex packing) become NaN and are
// never interpolated as numbers. Times are validity times (validityDate/validityTime, UTC) in
// epoch hours, sorted; one variable twice at the same time is an error. Units come from the
// message ("units" key) and are converted to the core's (m/s, m, degrees) by the table the
// NetCDF reader uses too (core/weather/weather_units.h); a unit the reader
// does not know is InvalidArgument naming variable, unit and file.
//
// Cost: ReadGribFile parses each message once (headers and values in one pass over the file,
// decoding only the fields it may use) and keeps values as float; ecCodes' one-time start-up is
// paid by the first read in a process, or earlier by WarmGribLibrary().
//
// Thread safety: both functions may be called from any thread. ecCodes' multi-field switch is
// process-global, so every call holds one process-wide mutex while it reads; code elsewhere in
// the process must not use ecCodes' default context concurrently without that lock
// (GribLibraryMutex()).
#pragma once

#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/weather/weather_fields.h"

namespace wxroute {

struct GribReadOptions {
  // Which wind to take as the wind field: "10m" (10u/10v at 10 m above ground, paramId
  // 165/166, the default) or "<N>hPa" (u/v on an isobaric level, e.g. "1000hPa"); "<N>m"
  // (u/v at N m above ground, e.g. "100m") is accepted too.
  std::string wind_level = "10m";
  // The ensemble member to read: only messages whose `number` (perturbationNumber) is this,
  // 0 being the control. Unset: the file must hold at most one member (or none: a deterministic
  // forecast or analysis); several members are refused with the list to choose from.
  std::optional<int> member;
};

// One entry per (variable, level) found, for `wxroute datasets` and tests.
struct GribVariable {
  std::string short_name;  // ecCodes shortName, e.g. "10u", "swh", "u"
  std::string level;       // "10m", "1000hPa", "surface", "meanSea", "oceanSurface", ...
  int edition = 0;         // of the first message holding it
  std::string grid_type;   // "regular_ll", "reduced_ll", "reduced_gg", ...
  // Rows and columns: Nj x Ni; for reduced grids Nj rows and the longest row's point count;
  // 0 x 0 for grids that have neither (unstructured).
  int nlat = 0, nlon = 0;
  std::vector<double> times_hours;  // validity times, epoch hours, sorted, without repeats
  std::string units;                // as the message says, e.g. "m s**-1", "Degree true"
  // Ensemble member numbers (`number`, 0 the control) of its messages, sorted, without
  // repeats; empty when no message carries one (a deterministic forecast or analysis).
  std::vector<int> members;
};

// Lists every (shortName, level) in the GRIB file at `path`, in the order first met. Reads the
// message headers only (no values are decoded). Any grid type is listed. Errors: NotFound for
// a missing file; InvalidArgument for an empty, truncated or non-GRIB file. Thread-safe
// (serialised, see above).
StatusOr<std::vector<GribVariable>> ListGribVariables(const std::string& path);

// Reads the wind (options.wind_level), waves and currents in the GRIB1/GRIB2 file at `path`
// into the core's units: wind and currents u, v in m/s towards east and north; waves Hs in m
// and direction-from in degrees [0, 360) (or Hs alone when the file has no direction). Each
// field present has one time step per validity time found. Errors (each naming the file):
// NotFound for a missing file; InvalidArgument for an empty, truncated or non-GRIB file, a file
// with nothing usable (the message lists what it holds, and names the levels wind was found
// on), a refused grid type, an unknown unit, repeated times, u and v (or Hs and direction) on
// different grids or time axes, several ensemble members and none chosen (the message lists
// them), a member asked for that the file lacks. Thread-safe (serialised, see above).
StatusOr<WeatherFileContents> ReadGribFile(const std::string& path,
                                           const GribReadOptions& options = {});

// One member's part of a GRIB file.
struct GribMember {
  std::optional<int> number;  // unset for a file without member numbers
  WeatherFileContents contents;
};

// Reads every member of the GRIB file at `path` in one pass over it (ReadGribFile would take a
// pass per member): one entry per member number the wind, wave and current messages carry, by
// number, each as ReadGribFile with options.member would read it; one entry (the file's only
// member, or no number) for a file of at most one member; options.member is not used. Errors as
// ReadGribFile's.
StatusOr<std::vector<GribMember>> ReadGribMembers(const std::string& path,
                                                  const GribReadOptions& options = {});

// Pays ecCodes' one-time start-up now instead of in the first read (~0.1 s CPU for GRIB2 from
// NCEP, as much again for each further edition or centre: ecCodes parses its definition files
// and each centre's parameter tables on first use, and keeps them for the life of the process):
// reads and decodes the first message of each file in `paths` as ReadGribFile would. A server
// calls it once at start-up, before serving, with a file of each GRIB dataset it serves
// (GribFilesToWarm in core/weather/dataset.h). Returns the first error met (a file missing or
// not GRIB) after trying every file. Thread-safe (serialised, see above).
Status WarmGribLibrary(const std::vector<std::string>& paths);

// The lock ReadGribFile and ListGribVariables hold around all ecCodes use; take it before
// using ecCodes elsewhere in the process.
std::mutex& GribLibraryMutex();

// Building blocks of the reader, exposed for tests.
namespace grib_internal {

// Interpolates one row of a reduced grid, `n` points at longitudes `lons` (degrees, increasing
// from lons[0] within 360 degrees) with values `vals` (NaN = missing), linearly in longitude
// onto `nout` points lon0 + k * dlon. A global row is periodic (the last point joins the
// first); outside a regional row's extremes the result is NaN. A target point is NaN when a
// neighbour with non-zero weight is NaN. n == 0 gives all NaN; n == 1 (a pole) that value
// everywhere. Pure.
void RegridReducedRow(const double* lons, const float* vals, int n, bool global, double lon0,
                      double dlon, int nout, float* out);

}  // namespace grib_internal

}  // namespace wxroute
