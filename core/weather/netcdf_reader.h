// Reading wind, waves and surface currents from CF-convention NetCDF files (NetCDF-3 classic,
// 64-bit offset and CDF5, and NetCDF-4/HDF5) with the netCDF-C library.
//
// Variables are chosen by their CF standard_name first (eastward_wind, northward_wind,
// sea_surface_wave_significant_height, sea_surface_wave_from_direction,
// eastward_sea_water_velocity, northward_sea_water_velocity), then, for variables without a
// standard_name, by a table of known model names: u10/v10 and 10u/10v (ERA5, IFS, GFS via
// grib_to_netcdf), UGRD_10maboveground (wgrib2), u-component_of_wind_height_above_ground
// (GFS from THREDDS), uwnd/vwnd (NCEP reanalysis), swh/mwd (ECMWF waves), VHM0/VMDR (Copernicus
// Marine waves), HTSGW/DIRPW (WAVEWATCH III), uo/vo (Copernicus Marine currents), utotal/vtotal
// (Copernicus Marine total velocity, GlobCurrent), u/v (OSCAR), ucur/vcur. A variable whose
// standard_name is something else (sea_water_x_velocity on a rotated model grid, say) is not
// used under its name either. Each choice is logged (WeatherFileContents::choices: the role,
// the variable, why, its direction convention and units).
//
// What is accepted, and what is refused with a message naming the file and the variable:
//  * dimensions (time, [level], latitude, longitude), or (level, time, latitude, longitude) as
//    Copernicus Marine writes some currents; a level dimension of size 1 is used as it is; wind
//    on a height axis in m (not positive down) holding 10 m is read at 10 m; any other level
//    dimension of size > 1 is refused (which level is the surface is not guessed);
//  * regular grids only: latitude ascending or descending, longitude increasing in any
//    convention (0..360, -180..180, OSCAR's 20..420); columns that repeat the first ones 360
//    degrees further east are dropped and such a grid is global; spacing that varies by more
//    than 1e-4 of the step is refused;
//  * packed integers (scale_factor, add_offset, _Unsigned) and floats; _FillValue,
//    missing_value, valid_min/valid_max/valid_range and the netCDF default fill mark missing
//    points, which become NaN (never interpolated over);
//  * time units "<seconds|minutes|hours|days> since <date>[ <time>][ <zone>]" in the standard,
//    gregorian or proleptic_gregorian calendars (others are refused);
//  * units from the variables' own attributes, the same the GRIB reader accepts
//    (core/weather/weather_units.h): velocities in m s-1 (m/s, m s**-1, ...), knots, km/h or
//    cm s-1; heights in m, cm or ft; directions in degree(s) / degree_true or radians; anything
//    else is refused;
//  * the two wind (and the two current) components must share grid and time axis; wave height
//    and direction likewise. Different groups may have different grids;
//  * ensemble members (docs/ensembles.md): a dimension named number, realization or ensemble, or
//    whose coordinate has CF standard_name realization, anywhere before latitude and longitude
//    (number, time, lat, lon as ERA5 writes it; time, number, lat, lon; with a level too). Its
//    coordinate's values are the member numbers (whole, unique, 0..999; 0..n-1 without a
//    coordinate); 1 to kMaxDatasetMembers members. Every variable used must have the same
//    member dimension, or none has: a file where only some do is refused.
//
// Thread safety: netCDF-C is not thread-safe. Every netCDF-C call in this project is made while
// holding NetcdfMutex(); the functions here take it themselves (do not hold it when calling them).
#pragma once

#include <cstddef>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/weather/weather_fields.h"

namespace wxroute {

// The process-wide mutex that guards every netCDF-C call (reader, writer, land module). Lock it
// around any direct use of the netCDF-C API; it is not recursive.
std::mutex& NetcdfMutex();

struct NetcdfVariable {
  std::string name;
  std::string standard_name;  // "" when the variable has none
  std::string units;          // the units attribute as written in the file, "" when absent
  // What ReadNetcdfFile uses the variable for: "wind_u", "wind_v", "wave_height",
  // "wave_from_direction", "current_u", "current_v", or "" if it is not used.
  std::string role;
  std::vector<size_t> shape;  // dimension lengths, slowest first; empty for a scalar
};

// Every variable of the file's root group (coordinates included) in file order, with the role
// ReadNetcdfFile would give it. NotFound when the file does not exist; InvalidArgument when it
// is empty, truncated or not NetCDF. Takes NetcdfMutex().
StatusOr<std::vector<NetcdfVariable>> ListNetcdfVariables(const std::string& path);

// The ensemble member numbers of the file's member dimension (see above), sorted; empty when
// the variables used have none. Errors as ReadNetcdfFile's for the file and the member
// dimension. Takes NetcdfMutex().
StatusOr<std::vector<int>> ListNetcdfMembers(const std::string& path);

struct NetcdfReadOptions {
  // The member to read (its number, as ListNetcdfMembers gives it). Unset: the file must have at
  // most one member; several are refused with the list to choose from.
  std::optional<int> member;
};

// Reads the wind, waves and currents of a NetCDF file into the core's units (u/v in m/s towards
// east/north, Hs in m, wave direction "from" in degrees 0..360, times in epoch hours). Fields
// keep the file's row order (dlat < 0 for north-to-south files) and longitude convention.
// format is "netcdf3" or "netcdf4"; notes say what was ignored or converted. NotFound when the
// file does not exist; InvalidArgument for anything the file holds that cannot be used (see
// above), and when it has none of the variables (the message lists those it has).
// Takes NetcdfMutex() for the whole read.
StatusOr<WeatherFileContents> ReadNetcdfFile(const std::string& path,
                                             const NetcdfReadOptions& options = {});

}  // namespace wxroute
