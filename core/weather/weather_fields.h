// The fields a weather source is made of, in the core's units, before they are put behind the
// WeatherSource interface. File readers (GRIB, NetCDF) and the synthetic generator produce this;
// GriddedWeather and the NetCDF writer take it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/weather/gridded_field.h"

namespace wxroute {

struct WeatherFields {
  // 2 components: u, v in m/s towards east and north (10 m wind).
  std::optional<GriddedField> wind;
  // 2 components: significant height Hs (m) and mean direction the waves come FROM (degrees,
  // 0-360, clockwise from north); or 1 component, Hs only.
  std::optional<GriddedField> waves;
  // 2 components: u, v in m/s towards east and north (surface current).
  std::optional<GriddedField> currents;
};

// Which variable of a file was used for which component of a field, and why (the CF
// standard_name, a known model name, a GRIB parameter), for listings and logs.
struct VariableChoice {
  std::string role;      // "wind_u", "wind_v", "wave_height", "wave_from_direction",
                         // "current_u", "current_v"
  std::string variable;  // its name in the file
  // Why it was chosen and how it was read, e.g. "CF standard_name eastward_sea_water_velocity;
  // towards east; units 'm s-1'".
  std::string reason;
};

// What one weather file held.
struct WeatherFileContents {
  std::string path;
  std::string format;  // "grib1", "grib2", "grib1+grib2", "netcdf3", "netcdf4"
  WeatherFields fields;
  // Things a user should know about how the file was read, e.g. "reduced lat/lon grid of 501
  // rows regridded to a regular 0.36 x 0.36 deg grid" or "variable t2m ignored".
  std::vector<std::string> notes;
  // The variables used, one per component of each field read (NetCDF files; empty for GRIB,
  // whose parameters are identified by their codes).
  std::vector<VariableChoice> choices;
};

}  // namespace wxroute
