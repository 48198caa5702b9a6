#include "core/weather/grib_reader.h"

#include <eccodes.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/weather/cf_time.h"
#include "core/weather/eccodes_handle.h"
#include "core/weather/weather_units.h"

namespace wxroute {

std::mutex& GribLibraryMutex() {
  static std::mutex mutex;
  return mutex;
}

namespace grib_internal {

void RegridReducedRow(const double* lons, const float* vals, int n, bool global, double lon0,
                      double dlon, int nout, float* out) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  if (n <= 0) {
    std::fill(out, out + nout, kNaN);
    return;
  }
  if (n == 1) {
    std::fill(out, out + nout, vals[0]);
    return;
  }
  // Offsets of the row's points east of its first point; for a global row the first point
  // comes round again at 360.
  std::vector<double> off(size_t(n) + 1);
  off[0] = 0;
  for (int k = 1; k < n; ++k) off[size_t(k)] = Wrap360(lons[k] - lons[0]);
  off[size_t(n)] = 360.0;
  const auto end = off.begin() + (global ? n + 1 : n);
  constexpr double kEps = 1e-7;  // degrees
  for (int c = 0; c < nout; ++c) {
    double p = Wrap360(lon0 + c * dlon - lons[0]);
    if (p > 360.0 - kEps) p = 0;  // a hair west of the first point: rounding
    const int hi = static_cast<int>(std::upper_bound(off.begin(), end, p) - off.begin());
    if (!global && hi >= n) {  // at or east of the last point of a regional row
      out[c] = p <= off[size_t(n) - 1] + kEps ? vals[n - 1] : kNaN;
      continue;
    }
    const int lo = hi - 1;
    const double w = (p - off[size_t(lo)]) / (off[size_t(hi)] - off[size_t(lo)]);
    const float a = vals[lo], bv = vals[hi % n];
    if (w <= 1e-9) {
      out[c] = a;
    } else if (w >= 1 - 1e-9) {
      out[c] = bv;
    } else if (std::isnan(a) || std::isnan(bv)) {
      out[c] = kNaN;
    } else {
      out[c] = static_cast<float>((1 - w) * static_cast<double>(a) + w * static_cast<double>(bv));
    }
  }
}

}  // namespace grib_internal

namespace {

using Quantity = WeatherQuantity;

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

using Handle = EccodesHandle;
using File = CFile;

// Multi-field support (several fields in one GRIB2 message, e.g. 10u and 10v sharing sections
// 1-3) for the default context while one file is read; process-global, hence the mutex the
// callers hold. Reset for the file before it is closed and switched off again after.
class MultiFieldScope {
 public:
  explicit MultiFieldScope(std::FILE* f) : f_(f) { codes_grib_multi_support_on(nullptr); }
  ~MultiFieldScope() {
    codes_grib_multi_support_reset_file(nullptr, f_);
    codes_grib_multi_support_off(nullptr);
  }
  MultiFieldScope(const MultiFieldScope&) = delete;
  MultiFieldScope& operator=(const MultiFieldScope&) = delete;

 private:
  std::FILE* f_;
};

bool Defined(codes_handle* h, const char* key) { return codes_is_defined(h, key) != 0; }

// Key access by name costs a hash lookup (and for concepts such as shortName, paramId, units an
// evaluation) each time, many per message: each getter asks ecCodes once, relying on it to
// answer CODES_NOT_FOUND for an undefined key and CODES_MISSING_LONG / CODES_MISSING_DOUBLE for
// a key that can be missing and is (all bits set).
std::optional<long> GetLong(codes_handle* h, const char* key) {
  long v = 0;
  if (codes_get_long(h, key, &v) != CODES_SUCCESS || v == CODES_MISSING_LONG) return std::nullopt;
  return v;
}

std::optional<double> GetDouble(codes_handle* h, const char* key) {
  double v = 0;
  if (codes_get_double(h, key, &v) != CODES_SUCCESS || v == CODES_MISSING_DOUBLE) {
    return std::nullopt;
  }
  return v;
}

std::string GetString(codes_handle* h, const char* key) {
  char buf[256];
  size_t len = sizeof(buf);
  int err = codes_get_string(h, key, buf, &len);
  if (err == CODES_SUCCESS) return std::string(buf, strnlen(buf, sizeof(buf)));
  if (err != CODES_BUFFER_TOO_SMALL || codes_get_length(h, key, &len) != CODES_SUCCESS) return "";
  std::string s(len + 1, '\0');
  if (codes_get_string(h, key, s.data(), &len) != CODES_SUCCESS) return "";
  s.resize(std::strlen(s.c_str()));
  return s;
}

std::vector<long> GetLongArray(codes_handle* h, const char* key) {
  size_t n = 0;
  if (!Defined(h, key) || codes_get_size(h, key, &n) != CODES_SUCCESS || n == 0) return {};
  std::vector<long> v(n);
  if (codes_get_long_array(h, key, v.data(), &n) != CODES_SUCCESS) return {};
  v.resize(n);
  return v;
}

// Validity time (analysis date/time plus forecast step, end of a statistical range) in epoch
// hours, from ecCodes' validityDate (YYYYMMDD) and validityTime (hhmm), both UTC.
std::optional<double> ValidityHours(codes_handle* h) {
  const auto date = GetLong(h, "validityDate");
  const auto time = GetLong(h, "validityTime");
  if (!date || !time) return std::nullopt;
  const int64_t y = *date / 10000, m = (*date / 100) % 100, d = *date % 100;
  const int64_t hh = *time / 100, mm = *time % 100;
  if (m < 1 || m > 12 || d < 1 || d > 31 || hh < 0 || hh > 24 || mm < 0 || mm > 59) {
    return std::nullopt;
  }
  return static_cast<double>(DaysFromCivil(y, m, d) * 24 + hh) + static_cast<double>(mm) / 60.0;
}

std::string Num(double v) { return absl::StrFormat("%g", v); }

// The level a variable is on, as the options and listings name it.
std::string LevelName(long param_id, const std::string& type, double level) {
  // ECMWF encodes 10u/10v (and 100u/100v) on the "surface" level type in GRIB1: the parameter
  // itself says the height.
  if (param_id == 165 || param_id == 166) return "10m";
  if (param_id == 228246 || param_id == 228247) return "100m";
  if (type == "heightAboveGround") return Num(level) + "m";
  if (type == "isobaricInhPa") return Num(level) + "hPa";
  if (type == "isobaricInPa") return Num(level / 100.0) + "hPa";
  if (type.empty() || type == "unknown") return "level " + Num(level);
  if (level == 0) return type;
  return type + " " + Num(level);
}

// What the reader uses a field for.
enum class Role {
  kNone,
  kWindU,  // at the requested level
  kWindV,
  kOtherWindU,  // at another level
  kOtherWindV,
  kHs,
  kMeanDir,      // mean wave direction (mwd)
  kWindWaveDir,  // direction of wind waves (NCEP WVDIR), used when there is no mwd
  kCurrentU,
  kCurrentV,
};

struct FieldInfo {
  int index = 0;  // 1-based, counting each field of a multi-field message
  long edition = 0;
  std::string short_name;
  long param_id = 0;
  long discipline = -1, category = -1, number = -1;  // GRIB2 only
  std::string type_of_level;
  double level_value = 0;
  std::string level;
  std::string grid_type;
  int nlat = 0, nlon = 0;
  double time_hours = 0;
  std::string units;
  std::optional<long> member;  // ensemble member (`number`), when the message has one
  Role role = Role::kNone;

  bool Grib2Is(long d, long c, long n) const {
    return edition == 2 && discipline == d && category == c && number == n;
  }
  std::string Label() const { return absl::StrCat(short_name, " (", level, ")"); }
};

StatusOr<FieldInfo> ReadInfo(codes_handle* h, int index, const std::string& path) {
  FieldInfo m;
  m.index = index;
  m.edition = GetLong(h, "edition").value_or(0);
  m.short_name = GetString(h, "shortName");
  if (m.short_name.empty()) m.short_name = "unknown";
  m.param_id = GetLong(h, "paramId").value_or(0);
  if (m.edition == 2) {
    m.discipline = GetLong(h, "discipline").value_or(-1);
    m.category = GetLong(h, "parameterCategory").value_or(-1);
    m.number = GetLong(h, "parameterNumber").value_or(-1);
  }
  m.type_of_level = GetString(h, "typeOfLevel");
  m.level_value = GetDouble(h, "level").value_or(0);
  m.level = LevelName(m.param_id, m.type_of_level, m.level_value);
  m.grid_type = GetString(h, "gridType");
  const auto ni = GetLong(h, "Ni"), nj = GetLong(h, "Nj");
  if (ni && nj) {
    m.nlat = static_cast<int>(*nj);
    m.nlon = static_cast<int>(*ni);
  } else if (nj && m.grid_type.rfind("reduced", 0) == 0) {
    const std::vector<long> pl = GetLongArray(h, "pl");
    m.nlat = static_cast<int>(*nj);
    m.nlon = pl.empty() ? 0 : static_cast<int>(*std::max_element(pl.begin(), pl.end()));
  } else if (const auto nx = GetLong(h, "Nx"), ny = GetLong(h, "Ny"); nx && ny) {
    m.nlat = static_cast<int>(*ny);
    m.nlon = static_cast<int>(*nx);
  }
  const auto t = ValidityHours(h);
  if (!t) {
    return InvalidArgument("GRIB file '%s': field %d (%s) has no valid validity date and time",
                           path, index, m.Label());
  }
  m.time_hours = *t;
  m.units = GetString(h, "units");
  m.member = GetLong(h, "number");
  return m;
}

// Opens `path` and calls fn(handle, index) for every GRIB field in file order, the fields of a
// multi-field message one by one. The caller holds GribLibraryMutex().
Status ForEachField(const std::string& path, const std::function<Status(codes_handle*, int)>& fn) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) {
      return absl::NotFoundError(absl::StrFormat("GRIB file '%s' does not exist", path));
    }
    return InvalidArgument("cannot read GRIB file '%s': %s", path, std::strerror(e));
  }
  if (S_ISDIR(st.st_mode)) return InvalidArgument("'%s' is a directory, not a GRIB file", path);
  if (st.st_size == 0) return InvalidArgument("GRIB file '%s' is empty (0 bytes)", path);
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) {
    return InvalidArgument("cannot open GRIB file '%s': %s", path, std::strerror(errno));
  }
  const MultiFieldScope multi(f.get());  // destroyed before the file is closed
  int index = 0;
  for (;;) {
    const long offset = std::ftell(f.get());
    int err = CODES_SUCCESS;
    Handle h(codes_handle_new_from_file(nullptr, f.get(), PRODUCT_GRIB, &err));
    if (!h) {
      if (err == CODES_SUCCESS || err == CODES_END_OF_FILE) break;
      return InvalidArgument(
          "GRIB file '%s' is truncated or corrupt: the message after byte %d (after %d good "
          "fields) cannot be read: %s",
          path, offset, index, codes_get_error_message(err));
    }
    ++index;
    const Status s = fn(h.get(), index);
    if (!s.ok()) return s;
  }
  if (index == 0) {
    return InvalidArgument("'%s' (%d bytes) holds no GRIB message: it is not a GRIB file", path,
                           static_cast<int64_t>(st.st_size));
  }
  return absl::OkStatus();
}

StatusOr<std::vector<FieldInfo>> ReadInfos(const std::string& path) {
  std::vector<FieldInfo> infos;
  const Status s = ForEachField(path, [&](codes_handle* h, int index) -> Status {
    auto info = ReadInfo(h, index, path);
    if (!info.ok()) return info.status();
    infos.push_back(*std::move(info));
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return infos;
}

bool IsU(const FieldInfo& m) {
  return m.param_id == 165 || m.param_id == 131 || m.param_id == 228246 || m.Grib2Is(0, 2, 2);
}
bool IsV(const FieldInfo& m) {
  return m.param_id == 166 || m.param_id == 132 || m.param_id == 228247 || m.Grib2Is(0, 2, 3);
}

Role Classify(const FieldInfo& m, const std::string& wind_level) {
  if (IsU(m)) return m.level == wind_level ? Role::kWindU : Role::kOtherWindU;
  if (IsV(m)) return m.level == wind_level ? Role::kWindV : Role::kOtherWindV;
  if (m.param_id == 140229 || m.param_id == 3100 || m.Grib2Is(10, 0, 3)) return Role::kHs;
  if (m.param_id == 140230 || m.Grib2Is(10, 0, 14)) return Role::kMeanDir;
  if (m.param_id == 260232 || m.param_id == 3101 || m.Grib2Is(10, 0, 4)) {
    return Role::kWindWaveDir;
  }
  if (m.param_id == 151131 || m.param_id == 3049 || m.Grib2Is(10, 1, 2)) return Role::kCurrentU;
  if (m.param_id == 151132 || m.param_id == 3050 || m.Grib2Is(10, 1, 3)) return Role::kCurrentV;
  return Role::kNone;
}

Quantity QuantityOf(Role r) {
  switch (r) {
    case Role::kHs:
      return Quantity::kLength;
    case Role::kMeanDir:
    case Role::kWindWaveDir:
      return Quantity::kDirection;
    default:
      return Quantity::kSpeed;
  }
}

// "10m" (the default), "<N>m" or "<N>hPa", written the way LevelName() writes levels
// ("1000.0hPa" becomes "1000hPa").
StatusOr<std::string> NormalizeWindLevel(const std::string& level) {
  size_t i = 0;
  while (i < level.size() &&
         (std::isdigit(static_cast<unsigned char>(level[i])) || level[i] == '.')) {
    ++i;
  }
  const std::string unit = level.substr(i);
  char* end = nullptr;
  const std::string number = level.substr(0, i);
  const double value = std::strtod(number.c_str(), &end);
  if (i == 0 || end != number.c_str() + number.size() || (unit != "m" && unit != "hPa")) {
    return InvalidArgument(
        "wind level '%s' is not understood: use \"10m\" (10 m wind, the default), \"<N>hPa\" "
        "(e.g. \"1000hPa\") or \"<N>m\" (e.g. \"100m\")",
        level);
  }
  return Num(value) + unit;
}

// One decoded field on a regular grid, rows as in the file, columns west to east.
struct Decoded {
  LatLonGrid grid;
  std::vector<float> values;  // [row][column]
  std::string note;           // how it was regridded, or empty
};

// The field's values with missing points as NaN and the unit conversion applied.
StatusOr<std::vector<float>> DecodeValues(codes_handle* h, const FieldInfo& m,
                                          const std::string& path, double factor, bool direction) {
  // A sentinel no real field holds, so that a genuine 9999 (the default) is not masked.
  codes_set_double(h, "missingValue", -1.0e30);
  const double missing = GetDouble(h, "missingValue").value_or(9999.0);
  const bool may_miss =
      GetLong(h, "bitmapPresent").value_or(0) != 0 || GetLong(h, "numberOfMissing").value_or(0) > 0;
  size_t n = 0;
  int err = codes_get_size(h, "values", &n);
  // ecCodes 2.28 decodes to double only; one buffer per thread, kept between fields, so that a
  // file of many fields does not map and unmap a fresh buffer (and fault its pages in) for each.
  thread_local std::vector<double> raw;
  if (raw.size() < n) raw.resize(n);
  if (raw.capacity() > (size_t(1) << 24) && n < (size_t(1) << 20)) {  // do not keep 128 MB
    raw.resize(n);
    raw.shrink_to_fit();
  }
  if (err == CODES_SUCCESS) err = codes_get_double_array(h, "values", raw.data(), &n);
  if (err != CODES_SUCCESS) {
    return InvalidArgument("GRIB file '%s': the values of field %d (%s) cannot be decoded: %s",
                           path, m.index, m.Label(), codes_get_error_message(err));
  }
  std::vector<float> out(n);  // the field's own storage (moved on when rows need no reordering)
  for (size_t i = 0; i < n; ++i) {
    const double v = raw[i];
    if ((may_miss && v == missing) || !std::isfinite(v)) {
      out[i] = kNaNf;
    } else {
      out[i] = static_cast<float>(direction ? Wrap360(v * factor) : v * factor);
    }
  }
  return out;
}

Status Refuse(const FieldInfo& m, const std::string& path, const std::string& why) {
  return InvalidArgument("GRIB file '%s': field %d (%s) is on a '%s' grid: %s", path, m.index,
                         m.Label(), m.grid_type, why);
}

StatusOr<Decoded> DecodeRegular(codes_handle* h, const FieldInfo& m, const std::string& path,
                                std::vector<float> vals) {
  const auto ni = GetLong(h, "Ni"), nj = GetLong(h, "Nj");
  const auto lat1 = GetDouble(h, "latitudeOfFirstGridPointInDegrees");
  const auto lat2 = GetDouble(h, "latitudeOfLastGridPointInDegrees");
  const auto lon1 = GetDouble(h, "longitudeOfFirstGridPointInDegrees");
  const auto lon2 = GetDouble(h, "longitudeOfLastGridPointInDegrees");
  if (!ni || !nj || !lat1 || !lat2 || !lon1 || !lon2 || *ni < 2 || *nj < 2) {
    return Refuse(m, path,
                  "its size or corner coordinates are missing, or it has fewer than 2 x 2 points");
  }
  const bool i_neg = GetLong(h, "iScansNegatively").value_or(0) != 0;
  const bool j_pos = GetLong(h, "jScansPositively").value_or(0) != 0;
  const bool j_consecutive = GetLong(h, "jPointsAreConsecutive").value_or(0) != 0;
  if (GetLong(h, "alternativeRowScanning").value_or(0) != 0) {
    return Refuse(m, path, "alternative (boustrophedon) row scanning is not supported");
  }
  const int nlon = static_cast<int>(*ni), nlat = static_cast<int>(*nj);
  if (vals.size() != size_t(nlon) * size_t(nlat)) {
    return InvalidArgument("GRIB file '%s': field %d (%s) has %d values for a %d x %d grid", path,
                           m.index, m.Label(), vals.size(), nlat, nlon);
  }
  // Column step from the extreme longitudes (more precise than the rounded increment).
  double span = i_neg ? *lon1 - *lon2 : *lon2 - *lon1;
  span = Wrap360(span);
  if (!(span > 0)) return Refuse(m, path, "its first and last longitudes coincide");
  double dlon = span / (nlon - 1);
  if (std::fabs(nlon * dlon - 360.0) < 0.01 * dlon) dlon = 360.0 / nlon;  // global: wrap exactly
  double lon0 = i_neg ? *lon1 - (nlon - 1) * dlon : *lon1;
  if (lon0 >= 360.0) lon0 -= 360.0;
  if (lon0 < -180.0) lon0 += 360.0;
  const double dlat = (*lat2 - *lat1) / (nlat - 1);
  if (dlat == 0 || (dlat > 0) != j_pos) {
    return Refuse(m, path,
                  absl::StrFormat("its latitudes %g to %g contradict its scanning mode "
                                  "(jScansPositively=%d)",
                                  *lat1, *lat2, j_pos ? 1 : 0));
  }
  Decoded d;
  d.grid = LatLonGrid{*lat1, dlat, nlat, lon0, dlon, nlon};
  if (!j_consecutive && !i_neg) {  // rows west to east already, as most files are
    d.values = std::move(vals);
    return d;
  }
  d.values.resize(vals.size());
  for (int j = 0; j < nlat; ++j) {
    for (int i = 0; i < nlon; ++i) {
      const size_t k = j_consecutive ? size_t(i) * size_t(nlat) + size_t(j)
                                     : size_t(j) * size_t(nlon) + size_t(i);
      const int col = i_neg ? nlon - 1 - i : i;
      d.values[size_t(j) * size_t(nlon) + size_t(col)] = vals[k];
    }
  }
  return d;
}

StatusOr<Decoded> DecodeReducedLatLon(codes_handle* h, const FieldInfo& m, const std::string& path,
                                      std::vector<float> vals) {
  const std::vector<long> pl = GetLongArray(h, "pl");
  const auto lat1 = GetDouble(h, "latitudeOfFirstGridPointInDegrees");
  const auto lat2 = GetDouble(h, "latitudeOfLastGridPointInDegrees");
  const auto lon1 = GetDouble(h, "longitudeOfFirstGridPointInDegrees");
  const auto lon2 = GetDouble(h, "longitudeOfLastGridPointInDegrees");
  if (pl.size() < 2 || !lat1 || !lat2 || !lon1 || !lon2) {
    return Refuse(m, path, "its rows (pl) or corner coordinates are missing");
  }
  if (GetLong(h, "iScansNegatively").value_or(0) != 0 ||
      GetLong(h, "jPointsAreConsecutive").value_or(0) != 0) {
    return Refuse(m, path, "only reduced grids scanned west to east, row by row, are supported");
  }
  int64_t total = 0;
  long max_pl = 0;
  for (long p : pl) {
    if (p < 0) return Refuse(m, path, "a row has a negative number of points");
    total += p;
    max_pl = std::max(max_pl, p);
  }
  if (max_pl < 2 || size_t(total) != vals.size()) {
    return InvalidArgument("GRIB file '%s': field %d (%s): %d values for rows totalling %d points",
                           path, m.index, m.Label(), vals.size(), total);
  }
  // The longitude of every point as ecCodes' own geometry iterator places it.
  std::vector<double> lats(vals.size()), lons(vals.size()), dummy(vals.size());
  const int err = codes_grib_get_data(h, lats.data(), lons.data(), dummy.data());
  if (err != CODES_SUCCESS) {
    return InvalidArgument("GRIB file '%s': field %d (%s): the grid points cannot be computed: %s",
                           path, m.index, m.Label(), codes_get_error_message(err));
  }
  const int nlat = static_cast<int>(pl.size()), nlon = static_cast<int>(max_pl);
  const double dlat = (*lat2 - *lat1) / (nlat - 1);
  const double span = Wrap360(*lon2 - *lon1);
  const bool global = std::fabs(span + 360.0 / nlon - 360.0) < 0.5 * 360.0 / nlon;
  const double dlon = global ? 360.0 / nlon : span / (nlon - 1);
  if (dlat == 0 || !(dlon > 0)) return Refuse(m, path, "its corner coordinates are degenerate");
  Decoded d;
  d.grid = LatLonGrid{*lat1, dlat, nlat, *lon1, dlon, nlon};
  d.values.assign(size_t(nlat) * size_t(nlon), kNaNf);
  size_t offset = 0;
  for (int j = 0; j < nlat; ++j) {
    const int n = static_cast<int>(pl[size_t(j)]);
    for (int k = 1; k < n; ++k) {
      if (!(Wrap360(lons[offset + size_t(k)] - lons[offset]) >
            Wrap360(lons[offset + size_t(k) - 1] - lons[offset]))) {
        return Refuse(m, path, absl::StrFormat("row %d's longitudes do not increase", j));
      }
    }
    grib_internal::RegridReducedRow(lons.data() + offset, vals.data() + offset, n, global, *lon1,
                                    dlon, nlon, d.values.data() + size_t(j) * size_t(nlon));
    offset += size_t(n);
  }
  d.note = absl::StrFormat(
      "%s: reduced lat/lon grid of %d rows (up to %d points a row) regridded to a regular %g x "
      "%g deg grid of %d x %d: each row interpolated linearly in longitude, missing where a "
      "neighbouring point is missing",
      m.short_name, nlat, nlon, std::fabs(dlat), dlon, nlat, nlon);
  return d;
}

StatusOr<Decoded> DecodeField(codes_handle* h, const FieldInfo& m, const std::string& path) {
  if (m.grid_type != "regular_ll" && m.grid_type != "reduced_ll") {
    return Refuse(m, path,
                  "only regular_ll and reduced_ll grids are read (Gaussian and projected grids "
                  "need a real interpolation: regrid the file to a regular lat/lon grid first, "
                  "e.g. with the CDS/MARS 'grid' option or cdo remapbil)");
  }
  auto factor = WeatherUnitFactorOrError(QuantityOf(m.role), m.units);
  if (!factor.ok()) {
    return InvalidArgument(
        "GRIB file '%s': variable %s has units '%s', which the reader cannot "
        "convert: %s",
        path, m.Label(), m.units, factor.status().message());
  }
  const bool direction = QuantityOf(m.role) == Quantity::kDirection;
  auto vals = DecodeValues(h, m, path, *factor, direction);
  if (!vals.ok()) return vals.status();
  if (m.grid_type == "regular_ll") return DecodeRegular(h, m, path, *std::move(vals));
  return DecodeReducedLatLon(h, m, path, *std::move(vals));
}

std::string GridText(const LatLonGrid& g) {
  return absl::StrFormat("%d x %d from (%g, %g) by (%g, %g)", g.nlat, g.nlon, g.lat0_deg,
                         g.lon0_deg, g.dlat_deg, g.dlon_deg);
}

// One variable's decoded steps, by validity time.
struct Series {
  std::string label;
  std::map<double, Decoded> steps;
};

std::string TimesText(const std::map<double, Decoded>& steps) {
  std::vector<std::string> t;
  for (const auto& step : steps) t.push_back(FormatUtcHours(step.first));
  return absl::StrJoin(t, ", ");
}

// Joins the components (each a Series over the same times and grid) into one field.
StatusOr<GriddedField> Combine(const std::string& name, const std::vector<const Series*>& comps,
                               const std::string& path, std::vector<std::string>* notes) {
  const Series& first = *comps[0];
  const LatLonGrid grid = first.steps.begin()->second.grid;
  for (const Series* s : comps) {
    if (s->steps.size() != first.steps.size() ||
        !std::equal(s->steps.begin(), s->steps.end(), first.steps.begin(),
                    [](const auto& a, const auto& b) { return a.first == b.first; })) {
      return InvalidArgument("GRIB file '%s': %s and %s have different time axes (%s: %s; %s: %s)",
                             path, first.label, s->label, first.label, TimesText(first.steps),
                             s->label, TimesText(s->steps));
    }
    for (const auto& [t, d] : s->steps) {
      if (!SameGrid(d.grid, grid)) {
        return InvalidArgument("GRIB file '%s': %s and %s are on different grids (%s and %s)", path,
                               first.label, s->label, GridText(grid), GridText(d.grid));
      }
      if (!d.note.empty() && std::find(notes->begin(), notes->end(), d.note) == notes->end()) {
        notes->push_back(d.note);
      }
    }
  }
  std::vector<double> times;
  std::vector<float> values;
  values.reserve(first.steps.size() * comps.size() * size_t(grid.nlat) * size_t(grid.nlon));
  for (const auto& [t, d] : first.steps) {
    times.push_back(t);
    for (const Series* s : comps) {
      const auto& v = s->steps.at(t).values;
      values.insert(values.end(), v.begin(), v.end());
    }
  }
  return GriddedField::Create(name, grid, std::move(times), static_cast<int>(comps.size()),
                              std::move(values));
}

// The level of the fields of `role` to use: the one nearest the surface (smallest |level|),
// the first met on a tie; empty when there are none.
std::string PickLevel(const std::vector<FieldInfo>& infos, Role role) {
  const FieldInfo* best = nullptr;
  for (const FieldInfo& m : infos) {
    if (m.role == role && (!best || std::fabs(m.level_value) < std::fabs(best->level_value))) {
      best = &m;
    }
  }
  return best ? best->level : std::string();
}

// "u (500hPa, 1000hPa), v (500hPa, 1000hPa)": each variable with its levels, in file order.
std::string Inventory(const std::vector<FieldInfo>& infos,
                      const std::function<bool(const FieldInfo&)>& keep) {
  std::vector<std::pair<std::string, std::vector<std::string>>> vars;
  for (const FieldInfo& m : infos) {
    if (!keep(m)) continue;
    auto it = std::find_if(vars.begin(), vars.end(),
                           [&](const auto& v) { return v.first == m.short_name; });
    if (it == vars.end()) {
      vars.push_back({m.short_name, {}});
      it = vars.end() - 1;
    }
    if (std::find(it->second.begin(), it->second.end(), m.level) == it->second.end()) {
      it->second.push_back(m.level);
    }
  }
  std::vector<std::string> parts;
  for (const auto& [name, levels] : vars) {
    parts.push_back(absl::StrCat(name, " (", absl::StrJoin(levels, ", "), ")"));
  }
  return absl::StrJoin(parts, ", ");
}

// The member ReadGribFile takes from a file's weather messages (wind, waves, currents): the one
// asked for, which must be there; else the file's only member; nullopt for a file without member
// numbers. Several members and none asked for is an error listing them.
StatusOr<std::optional<long>> MemberFilter(const std::vector<FieldInfo>& infos,
                                           std::optional<int> wanted, const std::string& path,
                                           std::string* note) {
  std::set<long> members;
  bool unnumbered = false;
  for (const FieldInfo& m : infos) {
    if (m.role == Role::kNone || m.role == Role::kOtherWindU || m.role == Role::kOtherWindV) {
      continue;
    }
    if (m.member) {
      members.insert(*m.member);
    } else {
      unnumbered = true;
    }
  }
  auto listed = [&] {
    std::vector<std::string> parts;
    for (long k : members) parts.push_back(absl::StrCat(k));
    return absl::StrJoin(parts, ", ");
  };
  if (wanted) {
    if (members.empty()) {
      return InvalidArgument(
          "GRIB file '%s' holds no ensemble members (no message has a member number), so member "
          "%d cannot be read; leave the member out",
          path, *wanted);
    }
    if (!members.count(*wanted)) {
      return InvalidArgument("GRIB file '%s' has no ensemble member %d; it holds members %s", path,
                             *wanted, listed());
    }
    *note = absl::StrFormat("ensemble member %d of the %d in the file", *wanted, members.size());
    return std::optional<long>(*wanted);
  }
  if (members.size() > 1) {
    return InvalidArgument(
        "GRIB file '%s' holds %d ensemble members (%s); choose one member to read (0 is the "
        "control)",
        path, members.size(), listed());
  }
  if (members.size() == 1 && !unnumbered) {
    *note = absl::StrFormat("ensemble member %d (the file's only one)", *members.begin());
    return std::optional<long>(*members.begin());
  }
  return std::optional<long>();
}

std::string BaseName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

Status WarmGribLibrary(const std::vector<std::string>& paths) {
  const std::lock_guard<std::mutex> lock(GribLibraryMutex());
  Status first_error;
  for (const std::string& path : paths) {
    // The first message only, read and decoded as ReadGribFile would.
    File f(std::fopen(path.c_str(), "rb"));
    if (!f) {
      if (first_error.ok()) {
        first_error = InvalidArgument("cannot open GRIB file '%s': %s", path, std::strerror(errno));
      }
      continue;
    }
    const MultiFieldScope multi(f.get());
    int err = CODES_SUCCESS;
    Handle h(codes_handle_new_from_file(nullptr, f.get(), PRODUCT_GRIB, &err));
    if (!h) {
      if (first_error.ok()) {
        first_error = InvalidArgument("GRIB file '%s': its first message cannot be read: %s", path,
                                      codes_get_error_message(err));
      }
      continue;
    }
    auto info = ReadInfo(h.get(), 1, path);
    if (!info.ok()) {
      if (first_error.ok()) first_error = info.status();
      continue;
    }
    info->role = Classify(*info, "10m");
    if (info->role != Role::kNone) (void)DecodeField(h.get(), *info, path);
  }
  return first_error;
}

StatusOr<std::vector<GribVariable>> ListGribVariables(const std::string& path) {
  const std::lock_guard<std::mutex> lock(GribLibraryMutex());
  auto infos = ReadInfos(path);
  if (!infos.ok()) return infos.status();
  std::vector<GribVariable> out;
  for (const FieldInfo& m : *infos) {
    auto it = std::find_if(out.begin(), out.end(), [&](const GribVariable& v) {
      return v.short_name == m.short_name && v.level == m.level;
    });
    if (it == out.end()) {
      GribVariable v;
      v.short_name = m.short_name;
      v.level = m.level;
      v.edition = static_cast<int>(m.edition);
      v.grid_type = m.grid_type;
      v.nlat = m.nlat;
      v.nlon = m.nlon;
      v.units = m.units;
      out.push_back(std::move(v));
      it = out.end() - 1;
    }
    it->times_hours.push_back(m.time_hours);
    if (m.member) it->members.push_back(int(*m.member));
  }
  for (GribVariable& v : out) {
    std::sort(v.times_hours.begin(), v.times_hours.end());
    v.times_hours.erase(std::unique(v.times_hours.begin(), v.times_hours.end()),
                        v.times_hours.end());
    std::sort(v.members.begin(), v.members.end());
    v.members.erase(std::unique(v.members.begin(), v.members.end()), v.members.end());
  }
  return out;
}

namespace {

// One pass over a GRIB file: every field's header, and the fields that may be used decoded.
struct FilePass {
  std::vector<FieldInfo> infos;
  std::vector<std::optional<StatusOr<Decoded>>> decoded;  // by field, for the candidates
};

// One pass over the file: every field's header is read and classified, and the fields that may
// be used (wind at the level asked for, waves, currents, of `member` when given) are decoded at
// once, so that no message is parsed twice. Which of them are used (the member, the levels) is
// decided once all headers are known (Assemble); a field decoded but not used is dropped, and its
// decoding error, if any, is reported only if it is used. The caller holds GribLibraryMutex().
Status ReadPass(const std::string& path, const std::string& wind_level, std::optional<int> member,
                FilePass* pass) {
  return ForEachField(path, [&](codes_handle* h, int index) -> Status {
    auto info = ReadInfo(h, index, path);
    if (!info.ok()) return info.status();
    info->role = Classify(*info, wind_level);
    const bool candidate = info->role != Role::kNone && info->role != Role::kOtherWindU &&
                           info->role != Role::kOtherWindV && (!member || info->member == member);
    pass->decoded.emplace_back();
    if (candidate) pass->decoded.back() = DecodeField(h, *info, path);
    pass->infos.push_back(*std::move(info));
    return absl::OkStatus();
  });
}

// Which fields of a pass Assemble uses: those of the member, the wind at the level asked for,
// the waves and currents at the level nearest the surface, and as wave direction the mean wave
// direction, else the direction of wind waves (with wave heights only).
struct Selection {
  std::optional<long> member;
  Role dir_role = Role::kMeanDir;
  std::string hs_level, dir_level, cur_level;

  bool Uses(const FieldInfo& m) const {
    if (member && m.member != member) return false;
    switch (m.role) {
      case Role::kWindU:
      case Role::kWindV:
        return true;
      case Role::kHs:
        return m.level == hs_level;
      case Role::kMeanDir:
      case Role::kWindWaveDir:
        return m.role == dir_role && m.level == dir_level && !hs_level.empty();
      case Role::kCurrentU:
      case Role::kCurrentV:
        return m.level == cur_level;
      default:
        return false;
    }
  }
};

StatusOr<Selection> Select(const std::vector<FieldInfo>& infos, std::optional<int> wanted,
                           const std::string& path, std::string* member_note) {
  Selection sel;
  const bool has_mean_dir = std::any_of(
      infos.begin(), infos.end(), [](const FieldInfo& m) { return m.role == Role::kMeanDir; });
  sel.dir_role = has_mean_dir ? Role::kMeanDir : Role::kWindWaveDir;
  auto member_ok = MemberFilter(infos, wanted, path, member_note);
  if (!member_ok.ok()) return member_ok.status();
  sel.member = *member_ok;
  sel.hs_level = PickLevel(infos, Role::kHs);
  sel.dir_level = PickLevel(infos, sel.dir_role);
  sel.cur_level = PickLevel(infos, Role::kCurrentU);
  return sel;
}

// The used fields' decoded steps by role, moved out of pass->decoded. Repeated times are an
// error before any decoding error is reported.
StatusOr<std::map<Role, Series>> CollectSeries(const std::string& path, const Selection& sel,
                                               FilePass* pass) {
  const std::vector<FieldInfo>& infos = pass->infos;
  std::map<std::pair<Role, double>, const FieldInfo*> seen;
  for (const FieldInfo& m : infos) {
    if (!sel.Uses(m)) continue;
    auto [it, inserted] = seen.insert({{m.role, m.time_hours}, &m});
    if (!inserted) {
      return InvalidArgument(
          "GRIB file '%s': %s appears more than once for %s (fields %d and %d); a file must "
          "hold each variable once per time (one ensemble member, one analysis)",
          path, m.Label(), FormatUtcHours(m.time_hours), it->second->index, m.index);
    }
  }
  std::map<Role, Series> series;
  for (size_t i = 0; i < infos.size(); ++i) {
    const FieldInfo& m = infos[i];
    if (!sel.Uses(m)) continue;
    if (!pass->decoded[i]) return absl::InternalError("GRIB reader: a used field was not decoded");
    StatusOr<Decoded>& d = *pass->decoded[i];
    if (!d.ok()) return d.status();
    Series& s = series[m.role];
    s.label = m.Label();
    s.steps.emplace(m.time_hours, *std::move(d));
    pass->decoded[i].reset();
  }
  return series;
}

// The wind, waves and currents fields from the series, each pair complete (u with v), into
// out->fields, with notes on the wave direction used.
Status CombineSeries(const std::string& path, const std::string& wind_level, const Selection& sel,
                     std::map<Role, Series>& series, WeatherFileContents* out) {
  const std::string base = BaseName(path);
  const Role dir_role = sel.dir_role;
  auto has = [&](Role r) { return series.count(r) > 0; };
  auto pair_error = [&](Role have, const std::string& lack_name) {
    return InvalidArgument("GRIB file '%s' has %s but no %s to go with it", path,
                           series[have].label, lack_name);
  };
  if (has(Role::kWindU) != has(Role::kWindV)) {
    return has(Role::kWindU) ? pair_error(Role::kWindU, "v wind at that level")
                             : pair_error(Role::kWindV, "u wind at that level");
  }
  if (has(Role::kWindU)) {
    auto f = Combine(absl::StrCat(base, " wind ", wind_level),
                     {&series[Role::kWindU], &series[Role::kWindV]}, path, &out->notes);
    if (!f.ok()) return f.status();
    out->fields.wind = *std::move(f);
  }
  if (has(Role::kHs)) {
    std::vector<const Series*> comps = {&series[Role::kHs]};
    if (has(dir_role)) {
      comps.push_back(&series[dir_role]);
      if (dir_role == Role::kWindWaveDir) {
        out->notes.push_back(absl::StrFormat(
            "wave direction from %s (direction of wind waves): the file has no mean wave "
            "direction",
            series[dir_role].label));
      }
    } else {
      out->notes.push_back(absl::StrFormat(
          "waves: %s has no wave direction in the file; the wave field holds Hs only",
          series[Role::kHs].label));
    }
    auto f = Combine(absl::StrCat(base, " waves"), comps, path, &out->notes);
    if (!f.ok()) return f.status();
    out->fields.waves = *std::move(f);
  }
  if (has(Role::kCurrentU) != has(Role::kCurrentV)) {
    return has(Role::kCurrentU)
               ? pair_error(Role::kCurrentU, absl::StrCat("v current at level ", sel.cur_level))
               : pair_error(Role::kCurrentV, "u current");
  }
  if (has(Role::kCurrentU)) {
    auto f = Combine(absl::StrCat(base, " currents"),
                     {&series[Role::kCurrentU], &series[Role::kCurrentV]}, path, &out->notes);
    if (!f.ok()) return f.status();
    out->fields.currents = *std::move(f);
  }
  return absl::OkStatus();
}

// Refuses a file with nothing usable, listing what it holds (and the wind levels it has, when
// the wind asked for is not there); else notes what was not used.
Status ExplainUnused(const std::string& path, const std::string& wind_level,
                     const std::vector<FieldInfo>& infos, const Selection& sel,
                     WeatherFileContents* out) {
  std::vector<std::string> levels_elsewhere;  // in file order
  for (const FieldInfo& m : infos) {
    if (m.role == Role::kOtherWindU && std::find(levels_elsewhere.begin(), levels_elsewhere.end(),
                                                 m.level) == levels_elsewhere.end()) {
      levels_elsewhere.push_back(m.level);
    }
  }
  const std::string wind_hint =
      levels_elsewhere.empty()
          ? std::string()
          : absl::StrFormat(
                "; u/v wind is in the file on %s: choose one as the wind level "
                "(e.g. \"%s\")",
                absl::StrJoin(levels_elsewhere, ", "), levels_elsewhere.front());
  if (!out->fields.wind && !out->fields.waves && !out->fields.currents) {
    return InvalidArgument(
        "GRIB file '%s' holds nothing usable: no %s wind (%s), no waves (swh/HTSGW), no "
        "currents (ocu/ocv, UOGRD/VOGRD); it holds %s%s",
        path, wind_level == "10m" ? "10 m" : wind_level,
        wind_level == "10m" ? "10u/10v" : "u/v at " + wind_level,
        Inventory(infos, [](const FieldInfo&) { return true; }), wind_hint);
  }
  if (!out->fields.wind) {
    out->notes.push_back(absl::StrFormat("no wind at %s in the file%s", wind_level, wind_hint));
  }
  const std::string ignored = Inventory(infos, [&](const FieldInfo& m) { return !sel.Uses(m); });
  if (!ignored.empty()) out->notes.push_back("ignored: " + ignored);
  return absl::OkStatus();
}

// The contents of member `wanted` (unset: the file must hold at most one) from a pass; the
// fields it uses are moved out of pass->decoded.
StatusOr<WeatherFileContents> Assemble(const std::string& path, const std::string& wind_level,
                                       std::optional<int> wanted, FilePass* pass) {
  std::string member_note;
  StatusOr<Selection> sel = Select(pass->infos, wanted, path, &member_note);
  if (!sel.ok()) return sel.status();
  StatusOr<std::map<Role, Series>> series = CollectSeries(path, *sel, pass);
  if (!series.ok()) return series.status();
  std::set<long> editions;
  for (const FieldInfo& m : pass->infos) editions.insert(m.edition);
  WeatherFileContents out;
  out.path = path;
  out.format = editions.size() > 1 ? "grib1+grib2" : absl::StrCat("grib", *editions.begin());
  if (!member_note.empty()) out.notes.push_back(member_note);
  if (Status s = CombineSeries(path, wind_level, *sel, *series, &out); !s.ok()) return s;
  if (Status s = ExplainUnused(path, wind_level, pass->infos, *sel, &out); !s.ok()) return s;
  return out;
}

// ReadGribFile (all false: options.member, or the file's only member) and ReadGribMembers (all
// true: every member) in one pass over the file.
StatusOr<std::vector<GribMember>> ReadParts(const std::string& path, const GribReadOptions& options,
                                            bool all) {
  const auto wind_level_or = NormalizeWindLevel(options.wind_level);
  if (!wind_level_or.ok()) return wind_level_or.status();
  const std::string& wind_level = *wind_level_or;
  const std::lock_guard<std::mutex> lock(GribLibraryMutex());
  FilePass pass;
  const std::optional<int> member = all ? std::nullopt : options.member;
  if (Status s = ReadPass(path, wind_level, member, &pass); !s.ok()) return s;
  std::set<int> numbers;
  for (const FieldInfo& m : pass.infos) {
    // As MemberFilter counts them: the fields that may be used.
    const bool counts =
        m.role != Role::kNone && m.role != Role::kOtherWindU && m.role != Role::kOtherWindV;
    if (counts && m.member) numbers.insert(int(*m.member));
  }
  std::vector<GribMember> out;
  if (!all || numbers.size() <= 1) {
    auto contents = Assemble(path, wind_level, member, &pass);
    if (!contents.ok()) return contents.status();
    std::optional<int> number = member;
    if (!number && numbers.size() == 1) number = *numbers.begin();
    out.push_back({number, *std::move(contents)});
    return out;
  }
  for (int n : numbers) {
    auto contents = Assemble(path, wind_level, n, &pass);
    if (!contents.ok()) return contents.status();
    out.push_back({n, *std::move(contents)});
  }
  return out;
}

}  // namespace

StatusOr<WeatherFileContents> ReadGribFile(const std::string& path,
                                           const GribReadOptions& options) {
  auto parts = ReadParts(path, options, /*all=*/false);
  if (!parts.ok()) return parts.status();
  return std::move(parts->front().contents);
}

StatusOr<std::vector<GribMember>> ReadGribMembers(const std::string& path,
                                                  const GribReadOptions& options) {
  return ReadParts(path, options, /*all=*/true);
}

}  // namespace wxroute
