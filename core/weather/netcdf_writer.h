// Writing weather fields as a CF-1.8 NetCDF-4 file (for `wxroute weather synth -o FILE.nc` and
// for handing fields to other tools: ncdump, xarray, Panoply).
#pragma once

#include <string>

#include "core/common/status.h"
#include "core/weather/weather_fields.h"

namespace wxroute {

// Writes `fields` to `path` (replacing any file there) as NetCDF-4 that ReadNetcdfFile reads back
// with the same float values, times and grids:
//  * wind as u10/v10 (standard_name eastward_wind/northward_wind, "m s-1"), waves as swh
//    (sea_surface_wave_significant_height, "m") and, with 2 components, mwd
//    (sea_surface_wave_from_direction, "degree"), currents as uo/vo
//    (eastward/northward_sea_water_velocity, "m s-1");
//  * float values on dimensions (time, latitude, longitude), NaN written as the _FillValue
//    (the netCDF default float fill, 9.96921e36), deflated, one chunk per time step;
//  * double coordinates: latitude (degrees_north, in the field's row order), longitude
//    (degrees_east, the field's convention), time ("hours since 1970-01-01 00:00:00", standard
//    calendar); a field whose axis differs from an earlier field's gets its own dimension and
//    coordinate, suffixed with the field ("latitude_waves", "time_currents");
//  * global attributes title, source, history (UTC time of writing and wxroute's version) and
//    Conventions = "CF-1.8".
// Preconditions: at least one field; wind and currents with 2 components, waves with 1 or 2.
// InvalidArgument for fields that break them or a path that cannot be created (the message names
// the path); on any failure the partial file is removed. Takes NetcdfMutex() for the whole write.
Status WriteNetcdfWeather(const std::string& path, const WeatherFields& fields,
                          const std::string& title, const std::string& source);

}  // namespace wxroute
