#include "core/weather/netcdf_reader.h"

#include <H5Epublic.h>
#include <netcdf.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <optional>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/weather/cf_time.h"
#include "core/weather/dataset.h"
#include "core/weather/netcdf_catalog.h"
#include "core/weather/weather_units.h"

namespace wxroute {

std::mutex& NetcdfMutex() {
  // HDF5 prints its error stack for every attribute netCDF-C merely probes (the quantize
  // attributes of NetCDF-4 files) unless printing is turned off, and that setting is per thread
  // in a thread-safe HDF5: turn it off for every thread that is about to make netCDF calls.
  thread_local const bool quiet = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)quiet;
  static std::mutex mutex;
  return mutex;
}

namespace {

using netcdf_internal::Describe;
using netcdf_internal::FileInfo;
using netcdf_internal::FindCoordinate;
using netcdf_internal::IsNumericType;
using netcdf_internal::NcFile;
using netcdf_internal::NumAtt;
using netcdf_internal::OpenCatalog;
using netcdf_internal::TextAtt;
using netcdf_internal::VarInfo;
using Quantity = WeatherQuantity;

constexpr uint64_t kMaxValues = 2'000'000'000;  // per field, as for the synthetic fields

std::string BaseName(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

// ---------------------------------------------------------------------------------------------
// Axes and values of one data variable.

bool LooksLikeLatitude(const VarInfo& v, const std::string& axis) {
  const std::string u = NormalizedUnit(v.units);
  return v.standard_name == "latitude" || axis == "Y" ||
         OneOf(u,
               {"degrees_north", "degree_north", "degrees_n", "degree_n", "degreesn", "degreen"}) ||
         OneOf(v.name, {"lat", "latitude", "nav_lat", "LAT", "Latitude"});
}

bool LooksLikeLongitude(const VarInfo& v, const std::string& axis) {
  const std::string u = NormalizedUnit(v.units);
  return v.standard_name == "longitude" || axis == "X" ||
         OneOf(u,
               {"degrees_east", "degree_east", "degrees_e", "degree_e", "degreese", "degreee"}) ||
         OneOf(v.name, {"lon", "longitude", "nav_lon", "LON", "Longitude"});
}

StatusOr<std::vector<double>> ReadCoordinateValues(int ncid, const VarInfo& c,
                                                   const std::string& path) {
  std::vector<double> values(c.shape[0]);
  if (!values.empty()) {
    if (int s = nc_get_var_double(ncid, c.id, values.data()); s != NC_NOERR) {
      return InvalidArgument("cannot read coordinate %s of NetCDF file '%s': %s", c.name, path,
                             nc_strerror(s));
    }
  }
  const auto scale = NumAtt(ncid, c.id, "scale_factor");
  const auto offset = NumAtt(ncid, c.id, "add_offset");
  if (scale || offset) {
    for (double& x : values) x = x * (scale ? (*scale)[0] : 1.0) + (offset ? (*offset)[0] : 0.0);
  }
  for (double x : values) {
    if (!std::isfinite(x)) {
      return InvalidArgument("coordinate %s of NetCDF file '%s' has a non-finite value", c.name,
                             path);
    }
  }
  return values;
}

// First value and step of a regular axis; refuses fewer than 2 points and irregular spacing.
Status RegularAxis(const std::vector<double>& v, bool single_precision, const char* what,
                   const std::string& var, const std::string& path, double* first, double* step) {
  if (v.size() < 2) {
    return InvalidArgument("variable %s in %s: the %s axis has %d point(s); at least 2 are needed",
                           var, path, what, v.size());
  }
  *first = v.front();
  *step = (v.back() - v.front()) / double(v.size() - 1);
  if (!(*step != 0) || !std::isfinite(*step)) {
    return InvalidArgument("variable %s in %s: the %s axis does not change (%g to %g)", var, path,
                           what, v.front(), v.back());
  }
  const double rounding = single_precision ? 2.0 * double(FLT_EPSILON) : 8.0 * DBL_EPSILON;
  for (size_t i = 0; i < v.size(); ++i) {
    const double expected = *first + double(i) * *step;
    if (std::fabs(v[i] - expected) > 1e-4 * std::fabs(*step) + rounding * std::fabs(v[i])) {
      return InvalidArgument(
          "variable %s in %s: the %s axis is not regular (point %d is %.8g where a step of %.8g "
          "from %.8g puts %.8g); only regular grids are supported",
          var, path, what, i, v[i], *step, *first, expected);
    }
  }
  return absl::OkStatus();
}

struct Component {
  LatLonGrid grid;
  std::vector<double> times;
  std::vector<float> values;  // [time][lat][lon], in the core's units
};

// The level a 4-D variable is read on: its level dimension's position (0 or 1) and index.
struct LevelChoice {
  size_t dim = 1;
  size_t index = 0;
};

// Where a variable's (member-less) dimensions are: time, level (4-D only), latitude, longitude,
// with the coordinate variables of time, latitude and longitude.
struct VariableAxes {
  size_t time_dim = 0;
  LevelChoice level;
  const VarInfo* time = nullptr;
  const VarInfo* lat = nullptr;
  const VarInfo* lon = nullptr;
};

// `full` without its member dimension.
VarInfo WithoutMemberDimension(const VarInfo& full) {
  VarInfo v = full;
  if (full.member_dim >= 0) {
    v.dims.erase(v.dims.begin() + full.member_dim);
    v.shape.erase(v.shape.begin() + full.member_dim);
    v.dim_names.erase(v.dim_names.begin() + full.member_dim);
  }
  return v;
}

// The message for a variable whose dimensions cannot be read as (time, [level], lat, lon).
Status BadDimensions(const VarInfo& v, const std::string& path, const std::string& why) {
  return InvalidArgument(
      "variable %s in %s has dimensions (%s): %s; expected (time, [depth or height of size 1], "
      "latitude, longitude), the level also before the time, and for wind a height axis "
      "holding 10 m",
      v.name, path, absl::StrJoin(v.dim_names, ", "), why);
}

// The index on a 4-D variable's level dimension: its only level, or for wind on several heights
// the 10 m one when the level axis is a height in metres (not positive down). Notes which.
StatusOr<size_t> ChooseLevel(int ncid, const FileInfo& info, const VarInfo& v, size_t level_dim,
                             bool is_wind, std::vector<std::string>* notes) {
  const std::string& path = info.path;
  const std::string& name = v.dim_names[level_dim];
  // The level's coordinate values, when it has a coordinate variable that can be read.
  const VarInfo* lc = FindCoordinate(info, name);
  std::vector<double> lv;
  if (lc != nullptr) {
    if (auto read = ReadCoordinateValues(ncid, *lc, path); read.ok()) lv = std::move(*read);
  }
  if (v.shape[level_dim] == 1) {
    const std::string value =
        lv.empty() ? std::string() : absl::StrFormat(" (%g %s)", lv[0], lc->units);
    notes->push_back(
        absl::StrFormat("%s: the single level of dimension '%s'%s is used", v.name, name, value));
    return size_t{0};
  }
  const std::string lunits = lc != nullptr ? NormalizedUnit(lc->units) : "";
  const bool metres = OneOf(lunits, {"m", "meter", "meters", "metre", "metres"});
  if (is_wind && metres && NormalizedUnit(TextAtt(ncid, lc->id, "positive")) != "down") {
    for (size_t i = 0; i < lv.size(); ++i) {
      if (std::fabs(lv[i] - 10.0) < 1e-6) {
        notes->push_back(absl::StrFormat("%s: level %d of %d of dimension '%s' (10 m) is used",
                                         v.name, i + 1, v.shape[level_dim], name));
        return i;
      }
    }
  }
  return InvalidArgument(
      "variable %s in %s has a '%s' dimension of size %d; only a single level (size 1), "
      "or for wind a height axis in m holding 10 m, is supported, since which level is the "
      "surface is not guessed: extract it first (e.g. ncks -d %s,0)",
      v.name, path, name, v.shape[level_dim], name);
}

// Finds the time, level, latitude and longitude dimensions of `v` (without its member
// dimension): (time, level, lat, lon) or, as Copernicus Marine writes some, (level, time, lat,
// lon), or 3-D (time, lat, lon); each but the level with a coordinate variable that looks the
// part.
StatusOr<VariableAxes> FindAxes(int ncid, const FileInfo& info, const VarInfo& v, bool is_wind,
                                std::vector<std::string>* notes) {
  const std::string& path = info.path;
  const size_t nd = v.dims.size();
  if (nd != 3 && nd != 4) return BadDimensions(v, path, absl::StrCat(nd, " dimensions"));
  auto is_time = [&](size_t i) {
    const VarInfo* c = FindCoordinate(info, v.dim_names[i]);
    return c != nullptr && NormalizedUnit(c->units).find(" since ") != std::string::npos;
  };
  VariableAxes axes;
  axes.time_dim = (nd == 4 && !is_time(0) && is_time(1)) ? 1 : 0;
  axes.level.dim = axes.time_dim == 0 ? 1 : 0;
  for (size_t i : {axes.time_dim, nd - 2, nd - 1}) {
    if (FindCoordinate(info, v.dim_names[i]) == nullptr) {
      return BadDimensions(
          v, path, absl::StrCat("dimension '", v.dim_names[i], "' has no coordinate variable"));
    }
  }
  axes.time = FindCoordinate(info, v.dim_names[axes.time_dim]);
  axes.lat = FindCoordinate(info, v.dim_names[nd - 2]);
  axes.lon = FindCoordinate(info, v.dim_names[nd - 1]);
  if (!LooksLikeLatitude(*axes.lat, TextAtt(ncid, axes.lat->id, "axis"))) {
    return BadDimensions(v, path,
                         absl::StrCat("dimension '", axes.lat->name, "' (units '", axes.lat->units,
                                      "') is not latitude"));
  }
  if (!LooksLikeLongitude(*axes.lon, TextAtt(ncid, axes.lon->id, "axis"))) {
    return BadDimensions(v, path,
                         absl::StrCat("dimension '", axes.lon->name, "' (units '", axes.lon->units,
                                      "') is not longitude"));
  }
  if (!is_time(axes.time_dim)) {
    return BadDimensions(v, path,
                         absl::StrCat("dimension '", axes.time->name, "' (units '",
                                      axes.time->units, "') is not a time"));
  }
  if (nd == 4) {
    StatusOr<size_t> index = ChooseLevel(ncid, info, v, axes.level.dim, is_wind, notes);
    if (!index.ok()) return index.status();
    axes.level.index = *index;
  }
  return axes;
}

// The regular latitude/longitude grid of `v` from its coordinates; *nlon_file receives the
// number of columns in the file, which exceeds grid->nlon when the last columns repeat the
// first ones a turn further east (they are dropped, with a note).
Status ReadGrid(int ncid, const VarInfo& v, const VariableAxes& axes, const std::string& path,
                LatLonGrid* grid, size_t* nlon_file, std::vector<std::string>* notes) {
  StatusOr<std::vector<double>> lat = ReadCoordinateValues(ncid, *axes.lat, path);
  if (!lat.ok()) return lat.status();
  StatusOr<std::vector<double>> lon = ReadCoordinateValues(ncid, *axes.lon, path);
  if (!lon.ok()) return lon.status();
  double lat0 = 0, dlat = 0, lon0 = 0, dlon = 0;
  if (Status s =
          RegularAxis(*lat, axes.lat->type == NC_FLOAT, "latitude", v.name, path, &lat0, &dlat);
      !s.ok()) {
    return s;
  }
  if (Status s =
          RegularAxis(*lon, axes.lon->type == NC_FLOAT, "longitude", v.name, path, &lon0, &dlon);
      !s.ok()) {
    return s;
  }
  if (dlon < 0) {
    return InvalidArgument(
        "variable %s in %s: longitudes decrease (%g to %g); only west-to-east columns are "
        "supported",
        v.name, path, lon->front(), lon->back());
  }
  *nlon_file = lon->size();
  size_t nlon = *nlon_file;
  if (double(*nlon_file - 1) * dlon >= 360.0 - 1e-6 * 360.0) {
    // Columns repeat the first ones 360 degrees further east (0..360 inclusive, OSCAR's
    // 20..420): keep one turn.
    const double turn = 360.0 / dlon;
    const double cols = std::round(turn);
    if (std::fabs(cols - turn) > 1e-4 * turn || cols < 2) {
      return InvalidArgument(
          "variable %s in %s: the longitudes span %g degrees, more than a full turn, in steps "
          "of %g that do not divide 360",
          v.name, path, lon->back() - lon->front(), dlon);
    }
    nlon = size_t(cols);
    notes->push_back(absl::StrFormat(
        "%s: longitudes %g..%g wrap round the globe; the last %d column(s) repeat the first "
        "and were dropped",
        v.name, lon->front(), lon->back(), *nlon_file - nlon));
  }
  *grid = LatLonGrid{lat0, dlat, static_cast<int>(lat->size()), lon0, dlon, static_cast<int>(nlon)};
  return absl::OkStatus();
}

// The time axis of `v` in epoch hours, strictly increasing.
StatusOr<std::vector<double>> ReadTimes(int ncid, const VarInfo& v, const VarInfo& tc,
                                        const std::string& path) {
  StatusOr<std::vector<double>> t = ReadCoordinateValues(ncid, tc, path);
  if (!t.ok()) return t.status();
  const std::string twhere = absl::StrFormat("time coordinate %s of %s", tc.name, path);
  StatusOr<CfTimeUnits> tu = ParseCfTimeUnits(tc.units, TextAtt(ncid, tc.id, "calendar"), twhere);
  if (!tu.ok()) return tu.status();
  if (t->empty()) return InvalidArgument("variable %s in %s has no time steps", v.name, path);
  std::vector<double> times;
  for (size_t i = 0; i < t->size(); ++i) {
    const double hours = (tu->reference_epoch_seconds + (*t)[i] * tu->seconds_per_unit) / 3600.0;
    if (i > 0 && !(hours > times.back())) {
      return InvalidArgument("%s: times are not strictly increasing (step %d: %s after %s)", twhere,
                             i, FormatUtcHours(hours), FormatUtcHours(times.back()));
    }
    times.push_back(hours);
  }
  return times;
}

// The factor from the variable's units to the core's (weather_units.h); notes a conversion.
StatusOr<double> UnitFactorOf(const VarInfo& v, Quantity q, const std::string& path,
                              std::vector<std::string>* notes) {
  const std::optional<double> factor = WeatherUnitFactor(q, v.units);
  if (!factor) {
    if (v.units.empty()) {
      return InvalidArgument("variable %s in %s has no units attribute; accepted: %s", v.name, path,
                             AcceptedWeatherUnits(q));
    }
    return InvalidArgument("variable %s in %s has units '%s', which are not known; accepted: %s",
                           v.name, path, v.units, AcceptedWeatherUnits(q));
  }
  if (*factor != 1.0) {
    notes->push_back(absl::StrFormat("%s: converted from %s to %s", v.name, v.units,
                                     q == Quantity::kSpeed ? "m/s" : "core units"));
  }
  return *factor;
}

// How a variable's stored numbers become values: _Unsigned, scale_factor/add_offset, and the
// stored numbers that mark a point missing (_FillValue or the netCDF default fill,
// missing_value, outside valid_range / valid_min / valid_max).
struct Packing {
  int bits = 0;  // of a byte, short or int variable that may be _Unsigned; 0 otherwise
  bool is_unsigned = false;
  bool packed = false;
  double scale = 1.0, offset = 0.0;
  std::vector<double> missing;  // stored numbers (as unsigned when _Unsigned)
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool range_unpacked = false;  // the valid range is in unpacked units (not the variable's type)
  bool single = false;          // a float variable: missing values compared in float

  double ToUnsigned(double r) const { return is_unsigned && r < 0 ? r + std::ldexp(1.0, bits) : r; }
  // Whether the stored number `raw` (already ToUnsigned) is missing; `x` is it unpacked.
  bool IsMissing(double raw, double x) const {
    bool is_missing = !std::isfinite(raw);
    for (double m : missing) {
      if (single ? static_cast<float>(raw) == static_cast<float>(m) : raw == m) is_missing = true;
    }
    const double checked = range_unpacked ? x : raw;
    return is_missing || checked < lo || checked > hi;
  }
};

// The netCDF default fill value of a variable type without _FillValue; nullopt for bytes (which
// have none) and 64-bit integers (beyond double's precision).
std::optional<double> DefaultFill(nc_type type, bool is_unsigned) {
  switch (type) {
    case NC_SHORT:
      return is_unsigned ? 32769.0 : -32767.0;
    case NC_INT:
      return is_unsigned ? 2147483649.0 : -2147483647.0;
    case NC_FLOAT:
      return double(NC_FILL_FLOAT);
    case NC_DOUBLE:
      return NC_FILL_DOUBLE;
    case NC_USHORT:
      return 65535.0;
    case NC_UINT:
      return 4294967295.0;
    default:
      return std::nullopt;
  }
}

StatusOr<Packing> ReadPacking(int ncid, const VarInfo& v, const std::string& path) {
  if (!IsNumericType(v.type)) {
    return InvalidArgument("variable %s in %s is not numeric", v.name, path);
  }
  Packing p;
  p.bits = v.type == NC_BYTE ? 8 : v.type == NC_SHORT ? 16 : v.type == NC_INT ? 32 : 0;
  p.is_unsigned = p.bits > 0 && NormalizedUnit(TextAtt(ncid, v.id, "_Unsigned")) == "true";
  const auto scale = NumAtt(ncid, v.id, "scale_factor");
  const auto offset = NumAtt(ncid, v.id, "add_offset");
  p.packed = scale.has_value() || offset.has_value();
  p.scale = scale ? (*scale)[0] : 1.0;
  p.offset = offset ? (*offset)[0] : 0.0;
  if (auto fill = NumAtt(ncid, v.id, "_FillValue")) {
    p.missing.push_back(p.ToUnsigned((*fill)[0]));
  } else if (std::optional<double> d = DefaultFill(v.type, p.is_unsigned)) {
    p.missing.push_back(*d);
  }
  if (auto mv = NumAtt(ncid, v.id, "missing_value")) {
    for (double m : *mv) p.missing.push_back(p.ToUnsigned(m));
  }
  // valid_range / valid_min / valid_max: in packed units when of the variable's type (CF).
  nc_type range_type = NC_NAT;
  if (auto vr = NumAtt(ncid, v.id, "valid_range", &range_type); vr && vr->size() == 2) {
    p.lo = p.ToUnsigned((*vr)[0]);
    p.hi = p.ToUnsigned((*vr)[1]);
    p.range_unpacked = p.packed && range_type != v.type;
  } else {
    if (auto vmin = NumAtt(ncid, v.id, "valid_min", &range_type)) {
      p.lo = p.ToUnsigned((*vmin)[0]);
      p.range_unpacked = p.packed && range_type != v.type;
    }
    if (auto vmax = NumAtt(ncid, v.id, "valid_max", &range_type)) {
      p.hi = p.ToUnsigned((*vmax)[0]);
      p.range_unpacked = p.packed && range_type != v.type;
    }
  }
  p.single = v.type == NC_FLOAT;
  return p;
}

// How one time step of a variable is read: `start`/`count` for every dimension of the variable
// in the file (its member dimension included).
struct StepRead {
  size_t start[5] = {}, count[5] = {};
};

StepRead StepSlab(const VarInfo& full, const VariableAxes& axes, size_t nd, size_t ti,
                  size_t member, size_t nlat, size_t nlon_file) {
  size_t start[4] = {0, 0, 0, 0}, count[4] = {1, 1, 1, 1};
  start[axes.time_dim] = ti;
  if (nd == 4) start[axes.level.dim] = axes.level.index;
  count[nd - 2] = nlat;
  count[nd - 1] = nlon_file;
  // With the member dimension put back in its place.
  StepRead r;
  for (size_t i = 0, j = 0; i < full.dims.size(); ++i) {
    if (int(i) == full.member_dim) {
      r.start[i] = member;
      r.count[i] = 1;
    } else {
      r.start[i] = start[j];
      r.count[i] = count[j];
      ++j;
    }
  }
  return r;
}

// Reads every time step of `full` (member `member`, level and axes as found) into out->values,
// unpacked, missing points NaN, converted by `factor`; notes how many values are missing.
Status ReadValues(int ncid, const VarInfo& full, const VarInfo& v, const VariableAxes& axes,
                  const Packing& p, double factor, Quantity q, size_t member, size_t nlon_file,
                  const std::string& path, Component* out, std::vector<std::string>* notes) {
  const size_t nt = out->times.size();
  const size_t nlat = size_t(out->grid.nlat), nlon = size_t(out->grid.nlon);
  if (double(nt) * double(nlat) * double(nlon) > double(kMaxValues)) {
    return InvalidArgument("variable %s in %s: %d x %d x %d values is too large", v.name, path, nt,
                           nlat, nlon);
  }
  out->values.resize(nt * nlat * nlon);
  std::vector<double> buf(nlat * nlon_file);
  size_t masked = 0;
  for (size_t ti = 0; ti < nt; ++ti) {
    const StepRead slab = StepSlab(full, axes, v.dims.size(), ti, member, nlat, nlon_file);
    if (int s = nc_get_vara_double(ncid, v.id, slab.start, slab.count, buf.data()); s != NC_NOERR) {
      return InvalidArgument("cannot read variable %s (time step %d) from NetCDF file '%s': %s",
                             v.name, ti, path, nc_strerror(s));
    }
    float* dst = out->values.data() + ti * nlat * nlon;
    for (size_t r = 0; r < nlat; ++r) {
      for (size_t c = 0; c < nlon; ++c) {
        const double raw = p.ToUnsigned(buf[r * nlon_file + c]);
        double x = p.packed ? raw * p.scale + p.offset : raw;
        if (p.IsMissing(raw, x)) {
          ++masked;
          dst[r * nlon + c] = std::numeric_limits<float>::quiet_NaN();
          continue;
        }
        if (factor != 1.0) x *= factor;
        if (q == Quantity::kDirection && (x < 0 || x > 360)) x = Wrap360(x);
        dst[r * nlon + c] = static_cast<float>(x);
      }
    }
  }
  if (masked > 0) {
    notes->push_back(
        absl::StrFormat("%s: %d of %d values missing (NaN)", v.name, masked, out->values.size()));
  }
  return absl::OkStatus();
}

// One variable's values on its grid and time axis, in the core's units: `full` without its
// member dimension, whose index `member` is read.
StatusOr<Component> ReadComponent(int ncid, const FileInfo& info, const VarInfo& full, Quantity q,
                                  bool is_wind, size_t member, std::vector<std::string>* notes) {
  const VarInfo v = WithoutMemberDimension(full);
  const std::string& path = info.path;
  StatusOr<VariableAxes> axes = FindAxes(ncid, info, v, is_wind, notes);
  if (!axes.ok()) return axes.status();
  Component out;
  size_t nlon_file = 0;
  if (Status s = ReadGrid(ncid, v, *axes, path, &out.grid, &nlon_file, notes); !s.ok()) return s;
  StatusOr<std::vector<double>> times = ReadTimes(ncid, v, *axes->time, path);
  if (!times.ok()) return times.status();
  out.times = *std::move(times);
  StatusOr<double> factor = UnitFactorOf(v, q, path, notes);
  if (!factor.ok()) return factor.status();
  StatusOr<Packing> packing = ReadPacking(ncid, v, path);
  if (!packing.ok()) return packing.status();
  if (Status s = ReadValues(ncid, full, v, *axes, *packing, *factor, q, member, nlon_file, path,
                            &out, notes);
      !s.ok()) {
    return s;
  }
  return out;
}

std::string GridText(const Component& c) {
  return absl::StrFormat("%d x %d points, lat %g step %g, lon %g step %g", c.grid.nlat, c.grid.nlon,
                         c.grid.lat0_deg, c.grid.dlat_deg, c.grid.lon0_deg, c.grid.dlon_deg);
}

std::string TimesText(const Component& c) {
  return absl::StrFormat("%d steps %s..%s", c.times.size(), FormatUtcHours(c.times.front()),
                         FormatUtcHours(c.times.back()));
}

// One field from one or two variables that must share grid and times.
StatusOr<GriddedField> ReadField(int ncid, const FileInfo& info, const char* what, const VarInfo& a,
                                 Quantity qa, const VarInfo* b, Quantity qb, size_t member,
                                 std::vector<std::string>* notes) {
  const bool wind = std::string(what) == "wind";
  StatusOr<Component> ca = ReadComponent(ncid, info, a, qa, wind, member, notes);
  if (!ca.ok()) return ca.status();
  std::string name = absl::StrCat(BaseName(info.path), " ", a.name);
  if (b == nullptr) {
    StatusOr<GriddedField> f =
        GriddedField::Create(name, ca->grid, std::move(ca->times), 1, std::move(ca->values));
    if (!f.ok()) return InvalidArgument("%s: %s", info.path, f.status().message());
    return f;
  }
  StatusOr<Component> cb = ReadComponent(ncid, info, *b, qb, wind, member, notes);
  if (!cb.ok()) return cb.status();
  if (b->towards) {
    // Towards -> from: +180, mod 360 (missing values stay NaN).
    for (float& d : cb->values) {
      const double from = std::fmod(double(d) + 180.0, 360.0);
      d = float(from < 0 ? from + 360.0 : from);
    }
    notes->push_back(absl::StrFormat(
        "%s: wave direction given towards (standard_name sea_surface_wave_to_direction); turned "
        "to the direction the waves come from (+180, mod 360)",
        b->name));
  }
  if (!SameGrid(ca->grid, cb->grid)) {
    return InvalidArgument("%s components %s and %s in %s are on different grids (%s: %s; %s: %s)",
                           what, a.name, b->name, info.path, a.name, GridText(*ca), b->name,
                           GridText(*cb));
  }
  if (ca->times != cb->times) {
    return InvalidArgument(
        "%s components %s and %s in %s have different time axes (%s: %s; %s: %s)", what, a.name,
        b->name, info.path, a.name, TimesText(*ca), b->name, TimesText(*cb));
  }
  const size_t plane = size_t(ca->grid.nlat) * size_t(ca->grid.nlon);
  const size_t nt = ca->times.size();
  std::vector<float> values(nt * 2 * plane);
  for (size_t t = 0; t < nt; ++t) {
    std::copy_n(ca->values.begin() + t * plane, plane, values.begin() + (2 * t) * plane);
    std::copy_n(cb->values.begin() + t * plane, plane, values.begin() + (2 * t + 1) * plane);
  }
  absl::StrAppend(&name, "/", b->name);
  StatusOr<GriddedField> f =
      GriddedField::Create(name, ca->grid, std::move(ca->times), 2, std::move(values));
  if (!f.ok()) return InvalidArgument("%s: %s", info.path, f.status().message());
  return f;
}

const VarInfo* WithRole(const FileInfo& info, const char* role) {
  for (const VarInfo& v : info.vars) {
    if (v.role == role) return &v;
  }
  return nullptr;
}

// The member dimension the used variables share: its name and member numbers (its coordinate's
// values, or 0..n-1 without one). Empty when no used variable has one.
struct MemberAxis {
  std::string dimension;
  std::vector<int> numbers;
};

StatusOr<MemberAxis> MemberAxisOf(int ncid, const FileInfo& info) {
  std::vector<std::string> with, without;
  const VarInfo* first = nullptr;
  for (const VarInfo& v : info.vars) {
    if (v.role.empty()) continue;
    if (v.member_dim < 0) {
      without.push_back(v.name);
      continue;
    }
    with.push_back(absl::StrCat(v.name, " ('", v.dim_names[size_t(v.member_dim)], "')"));
    if (first == nullptr) first = &v;
    if (v.dims[size_t(v.member_dim)] != first->dims[size_t(first->member_dim)]) {
      return InvalidArgument(
          "NetCDF file '%s': variables %s and %s have different member dimensions ('%s' and "
          "'%s'); all must share one",
          info.path, first->name, v.name, first->dim_names[size_t(first->member_dim)],
          v.dim_names[size_t(v.member_dim)]);
    }
  }
  MemberAxis axis;
  if (first == nullptr) return axis;
  if (!without.empty()) {
    return InvalidArgument(
        "NetCDF file '%s': %s %s a member dimension but %s %s not; every wind, wave and current "
        "variable of an ensemble file must have the member dimension (put deterministic fields "
        "in a file of their own)",
        info.path, absl::StrJoin(with, ", "), with.size() == 1 ? "has" : "have",
        absl::StrJoin(without, ", "), without.size() == 1 ? "does" : "do");
  }
  axis.dimension = first->dim_names[size_t(first->member_dim)];
  const size_t n = first->shape[size_t(first->member_dim)];
  if (n == 0 || n > size_t(kMaxDatasetMembers)) {
    return InvalidArgument(
        "NetCDF file '%s': member dimension '%s' has %d members; 1 to %d are allowed", info.path,
        axis.dimension, n, kMaxDatasetMembers);
  }
  const VarInfo* c = FindCoordinate(info, axis.dimension);
  std::vector<double> values;
  if (c != nullptr) {
    auto read = ReadCoordinateValues(ncid, *c, info.path);
    if (!read.ok()) return read.status();
    values = std::move(*read);
  } else {
    for (size_t i = 0; i < n; ++i) values.push_back(double(i));
  }
  for (double x : values) {
    if (x != std::floor(x) || x < 0 || x > 999 ||
        std::find(axis.numbers.begin(), axis.numbers.end(), int(x)) != axis.numbers.end()) {
      return InvalidArgument(
          "NetCDF file '%s': member coordinate '%s' holds %g; member numbers must be whole, "
          "unique and 0 to 999",
          info.path, axis.dimension, x);
    }
    axis.numbers.push_back(int(x));
  }
  return axis;
}

}  // namespace

StatusOr<std::vector<int>> ListNetcdfMembers(const std::string& path) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  NcFile file;
  FileInfo info;
  if (Status s = OpenCatalog(path, &file, &info); !s.ok()) return s;
  auto axis = MemberAxisOf(file.id(), info);
  if (!axis.ok()) return axis.status();
  std::vector<int> numbers = axis->numbers;
  std::sort(numbers.begin(), numbers.end());
  return numbers;
}

StatusOr<std::vector<NetcdfVariable>> ListNetcdfVariables(const std::string& path) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  NcFile file;
  FileInfo info;
  if (Status s = OpenCatalog(path, &file, &info); !s.ok()) return s;
  std::vector<NetcdfVariable> out;
  for (const VarInfo& v : info.vars) {
    out.push_back({v.name, v.standard_name, v.units, v.role, v.shape});
  }
  return out;
}

StatusOr<WeatherFileContents> ReadNetcdfFile(const std::string& path,
                                             const NetcdfReadOptions& options) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  NcFile file;
  FileInfo info;
  if (Status s = OpenCatalog(path, &file, &info); !s.ok()) return s;
  WeatherFileContents out;
  out.path = path;
  out.format = info.format;
  const int ncid = file.id();
  auto axis = MemberAxisOf(ncid, info);
  if (!axis.ok()) return axis.status();
  size_t member = 0;
  if (options.member.has_value()) {
    const auto it = std::find(axis->numbers.begin(), axis->numbers.end(), *options.member);
    if (it == axis->numbers.end()) {
      return InvalidArgument("NetCDF file '%s' has no member %d%s", path, *options.member,
                             axis->numbers.empty()
                                 ? std::string(" (it has no member dimension)")
                                 : absl::StrCat("; its members ('", axis->dimension,
                                                "'): ", absl::StrJoin(axis->numbers, ", ")));
    }
    member = size_t(it - axis->numbers.begin());
  } else if (axis->numbers.size() > 1) {
    return InvalidArgument(
        "NetCDF file '%s' holds %d ensemble members (dimension '%s': %s); choose one, or load it "
        "as an ensemble dataset",
        path, axis->numbers.size(), axis->dimension, absl::StrJoin(axis->numbers, ", "));
  }
  if (!axis->numbers.empty()) {
    out.notes.push_back(absl::StrFormat("member %d (index %d of dimension '%s') is read",
                                        axis->numbers[member], member, axis->dimension));
  }

  const VarInfo* wu = WithRole(info, "wind_u");
  const VarInfo* wv = WithRole(info, "wind_v");
  const VarInfo* hs = WithRole(info, "wave_height");
  const VarInfo* wd = WithRole(info, "wave_from_direction");
  const VarInfo* cu = WithRole(info, "current_u");
  const VarInfo* cv = WithRole(info, "current_v");
  if (!wu && !wv && !hs && !cu && !cv) {
    std::vector<std::string> found;
    for (const VarInfo& v : info.vars) {
      found.push_back(v.standard_name.empty()
                          ? Describe(v)
                          : absl::StrCat(Describe(v), " [", v.standard_name, "]"));
    }
    return InvalidArgument(
        "NetCDF file '%s' has no wind, wave or current variables (looked for standard_name "
        "eastward_wind/northward_wind, sea_surface_wave_significant_height, "
        "eastward/northward_sea_water_velocity, or names u10/v10, swh/mwd, VHM0/VMDR, uo/vo, "
        "utotal/vtotal, u/v); it has: %s",
        path, found.empty() ? std::string("no variables") : absl::StrJoin(found, ", "));
  }
  auto missing_pair = [&](const VarInfo* have, const char* what, const char* wanted) {
    return InvalidArgument("NetCDF file '%s' has %s variable %s but no %s", path, what, have->name,
                           wanted);
  };
  if (wu && !wv) return missing_pair(wu, "eastward wind", "northward wind (v10 / northward_wind)");
  if (wv && !wu) return missing_pair(wv, "northward wind", "eastward wind (u10 / eastward_wind)");
  if (cu && !cv) {
    return missing_pair(cu, "eastward current",
                        "northward current (vo / northward_sea_water_velocity)");
  }
  if (cv && !cu) {
    return missing_pair(cv, "northward current",
                        "eastward current (uo / eastward_sea_water_velocity)");
  }
  for (const std::string& n : info.notes) out.notes.push_back(n);
  if (wu) {
    auto f = ReadField(ncid, info, "wind", *wu, Quantity::kSpeed, wv, Quantity::kSpeed, member,
                       &out.notes);
    if (!f.ok()) return f.status();
    out.fields.wind = std::move(*f);
  }
  if (hs) {
    auto f = ReadField(ncid, info, "wave", *hs, Quantity::kLength, wd, Quantity::kDirection, member,
                       &out.notes);
    if (!f.ok()) return f.status();
    out.fields.waves = std::move(*f);
  }
  if (cu) {
    auto f = ReadField(ncid, info, "current", *cu, Quantity::kSpeed, cv, Quantity::kSpeed, member,
                       &out.notes);
    if (!f.ok()) return f.status();
    out.fields.currents = std::move(*f);
  }
  // The choice of each variable, logged: what it is used for, why, and its convention.
  for (const VarInfo* v : {wu, wv, hs, wd, cu, cv}) {
    if (v == nullptr || v->role.empty()) continue;
    const char* sense = v->role == "wind_u"                ? "towards east"
                        : v->role == "wind_v"              ? "towards north"
                        : v->role == "current_u"           ? "towards east"
                        : v->role == "current_v"           ? "towards north"
                        : v->role == "wave_from_direction" ? "the direction the waves come from"
                                                           : "significant height";
    out.choices.push_back(
        {v->role, v->name, absl::StrFormat("%s; %s; units '%s'", v->why, sense, v->units)});
  }
  for (const VarInfo& v : info.vars) {
    if (v.coordinate || !v.role.empty()) continue;
    out.notes.push_back(v.long_name.empty()
                            ? absl::StrFormat("variable %s ignored", v.name)
                            : absl::StrFormat("variable %s (%s) ignored", v.name, v.long_name));
  }
  return out;
}

}  // namespace wxroute
