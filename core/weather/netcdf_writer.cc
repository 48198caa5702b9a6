#include "core/weather/netcdf_writer.h"

#include <netcdf.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/weather/netcdf_reader.h"

namespace wxroute {
namespace {

// One dimension with its coordinate variable.
struct Axis {
  char kind;  // 'y', 'x' or 't'
  std::vector<double> values;
  int dimid = -1;
  int varid = -1;
};

struct VarSpec {
  int component;
  const char* name;
  const char* standard_name;
  const char* long_name;
  const char* units;
};

struct DataVar {
  const GriddedField* field = nullptr;
  VarSpec spec;
  int dims[3] = {-1, -1, -1};  // time, latitude, longitude
  int varid = -1;
};

// Closes (or, after an error, aborts) the file and removes what was written unless committed.
class OutFile {
 public:
  explicit OutFile(std::string path) : path_(std::move(path)) {}
  OutFile(const OutFile&) = delete;
  OutFile& operator=(const OutFile&) = delete;
  ~OutFile() {
    if (id_ >= 0) nc_close(id_);
    if (created_ && !committed_) std::remove(path_.c_str());
  }
  int Create() {
    const int s = nc_create(path_.c_str(), NC_CLOBBER | NC_NETCDF4, &id_);
    created_ = s == NC_NOERR;
    if (!created_) id_ = -1;
    return s;
  }
  int id() const { return id_; }
  // Closes the file; keeps it when netCDF-C flushed it without error. Returns the netCDF status.
  int Close() {
    const int s = nc_close(id_);
    id_ = -1;
    if (s == NC_NOERR) committed_ = true;
    return s;
  }

 private:
  std::string path_;
  int id_ = -1;
  bool created_ = false;
  bool committed_ = false;
};

Status NcFail(const std::string& path, const std::string& what, int status) {
  return InvalidArgument("writing NetCDF file '%s': %s failed: %s", path, what,
                         nc_strerror(status));
}

int PutText(int ncid, int varid, const char* name, const std::string& text) {
  return nc_put_att_text(ncid, varid, name, text.size(), text.data());
}

std::vector<double> AxisValues(double first, double step, int n) {
  std::vector<double> v(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) v[size_t(i)] = first + i * step;
  return v;
}

Status CheckComponents(const std::string& path, const WeatherFields& fields) {
  if (!fields.wind && !fields.waves && !fields.currents) {
    return InvalidArgument("writing NetCDF file '%s': there are no fields to write", path);
  }
  if (fields.wind && fields.wind->components() != 2) {
    return InvalidArgument("writing NetCDF file '%s': the wind has %d components, not 2 (u, v)",
                           path, fields.wind->components());
  }
  if (fields.waves && fields.waves->components() != 1 && fields.waves->components() != 2) {
    return InvalidArgument(
        "writing NetCDF file '%s': the waves have %d components, not 1 (Hs) or 2 (Hs, direction)",
        path, fields.waves->components());
  }
  if (fields.currents && fields.currents->components() != 2) {
    return InvalidArgument(
        "writing NetCDF file '%s': the currents have %d components, not 2 (u, v)", path,
        fields.currents->components());
  }
  return absl::OkStatus();
}

// title, source, history (when and by which version) and Conventions CF-1.8.
Status WriteGlobalAttributes(int ncid, const std::string& path, const std::string& title,
                             const std::string& source) {
  const std::string history =
      absl::StrCat(absl::FormatTime("%Y-%m-%dT%H:%M:%SZ", absl::Now(), absl::UTCTimeZone()),
                   " written by wxroute ", WXROUTE_VERSION);
  for (const auto& [name, text] : {std::pair<const char*, const std::string&>{"title", title},
                                   {"source", source},
                                   {"history", history}}) {
    if (int s = PutText(ncid, NC_GLOBAL, name, text); s != NC_NOERR) {
      return NcFail(path, absl::StrCat("attribute ", name), s);
    }
  }
  if (int s = PutText(ncid, NC_GLOBAL, "Conventions", "CF-1.8"); s != NC_NOERR) {
    return NcFail(path, "attribute Conventions", s);
  }
  return absl::OkStatus();
}

constexpr float kFill = NC_FILL_FLOAT;

// The file's dimensions, coordinates and data variables while they are defined (define mode),
// then their values. Fields whose axes are equal share dimensions.
class Layout {
 public:
  Layout(int ncid, const std::string& path) : ncid_(ncid), path_(path) {}

  // The time, latitude and longitude dimensions of `f` (new or shared) and one float variable
  // per spec.
  Status AddField(const GriddedField& f, const char* tag, const std::vector<VarSpec>& specs) {
    const LatLonGrid& g = f.grid();
    int dims[3];
    if (Status s = AxisDim('t', f.times_hours(), tag, &dims[0]); !s.ok()) return s;
    if (Status s = AxisDim('y', AxisValues(g.lat0_deg, g.dlat_deg, g.nlat), tag, &dims[1]);
        !s.ok()) {
      return s;
    }
    if (Status s = AxisDim('x', AxisValues(g.lon0_deg, g.dlon_deg, g.nlon), tag, &dims[2]);
        !s.ok()) {
      return s;
    }
    for (const VarSpec& spec : specs) {
      DataVar d;
      d.field = &f;
      d.spec = spec;
      std::copy(dims, dims + 3, d.dims);
      if (Status s = Define(&d); !s.ok()) return s;
      vars_.push_back(d);
    }
    return absl::OkStatus();
  }

  // After nc_enddef: the coordinates, then every variable a time step at a time (NaN as the
  // fill value).
  Status WriteValues() const {
    for (const Axis& a : axes_) {
      if (int s = nc_put_var_double(ncid_, a.varid, a.values.data()); s != NC_NOERR) {
        return NcFail(path_, "coordinate values", s);
      }
    }
    for (const DataVar& d : vars_) {
      const GriddedField& f = *d.field;
      const int nlat = f.grid().nlat, nlon = f.grid().nlon;
      std::vector<float> plane(size_t(nlat) * size_t(nlon));
      for (size_t t = 0; t < f.times_hours().size(); ++t) {
        for (int r = 0; r < nlat; ++r) {
          for (int c = 0; c < nlon; ++c) {
            const float x = f.value(t, d.spec.component, r, c);
            plane[size_t(r) * size_t(nlon) + size_t(c)] = std::isnan(x) ? kFill : x;
          }
        }
        const size_t start[3] = {t, 0, 0}, count[3] = {1, size_t(nlat), size_t(nlon)};
        if (int s = nc_put_vara_float(ncid_, d.varid, start, count, plane.data()); s != NC_NOERR) {
          return NcFail(path_, absl::StrCat("values of ", d.spec.name), s);
        }
      }
    }
    return absl::OkStatus();
  }

 private:
  // The dimension of an axis of `kind` ('t', 'y', 'x') with these values: an existing one that
  // is equal, else a new one with its coordinate variable ("latitude", or "latitude_<field>"
  // when the name is taken).
  Status AxisDim(char kind, std::vector<double> values, const char* field, int* dimid) {
    for (const Axis& a : axes_) {
      if (a.kind == kind && a.values == values) {
        *dimid = a.dimid;
        return absl::OkStatus();
      }
    }
    const char* base = kind == 'y' ? "latitude" : kind == 'x' ? "longitude" : "time";
    bool taken = false;
    for (const Axis& a : axes_) taken = taken || a.kind == kind;
    const std::string name = taken ? absl::StrCat(base, "_", field) : std::string(base);
    Axis a;
    a.kind = kind;
    a.values = std::move(values);
    if (int s = nc_def_dim(ncid_, name.c_str(), a.values.size(), &a.dimid); s != NC_NOERR) {
      return NcFail(path_, "dimension " + name, s);
    }
    if (int s = nc_def_var(ncid_, name.c_str(), NC_DOUBLE, 1, &a.dimid, &a.varid); s != NC_NOERR) {
      return NcFail(path_, "variable " + name, s);
    }
    const char* units = kind == 'y'   ? "degrees_north"
                        : kind == 'x' ? "degrees_east"
                                      : "hours since 1970-01-01 00:00:00";
    const char* axis_name = kind == 'y' ? "Y" : kind == 'x' ? "X" : "T";
    int s = PutText(ncid_, a.varid, "standard_name", base);
    if (s == NC_NOERR) s = PutText(ncid_, a.varid, "long_name", base);
    if (s == NC_NOERR) s = PutText(ncid_, a.varid, "units", units);
    if (s == NC_NOERR) s = PutText(ncid_, a.varid, "axis", axis_name);
    if (s == NC_NOERR && kind == 't') s = PutText(ncid_, a.varid, "calendar", "standard");
    if (s != NC_NOERR) return NcFail(path_, "attributes of " + name, s);
    *dimid = a.dimid;
    axes_.push_back(std::move(a));
    return absl::OkStatus();
  }

  // A deflated float variable chunked by time step, with its fill value and CF attributes.
  Status Define(DataVar* d) const {
    if (int s = nc_def_var(ncid_, d->spec.name, NC_FLOAT, 3, d->dims, &d->varid); s != NC_NOERR) {
      return NcFail(path_, absl::StrCat("variable ", d->spec.name), s);
    }
    const LatLonGrid& g = d->field->grid();
    const size_t chunk[3] = {1, size_t(g.nlat), size_t(g.nlon)};
    int s = nc_def_var_chunking(ncid_, d->varid, NC_CHUNKED, chunk);
    if (s == NC_NOERR) s = nc_def_var_deflate(ncid_, d->varid, 1, 1, 4);
    if (s == NC_NOERR) s = nc_def_var_fill(ncid_, d->varid, NC_FILL, &kFill);
    if (s == NC_NOERR) s = PutText(ncid_, d->varid, "standard_name", d->spec.standard_name);
    if (s == NC_NOERR) s = PutText(ncid_, d->varid, "long_name", d->spec.long_name);
    if (s == NC_NOERR) s = PutText(ncid_, d->varid, "units", d->spec.units);
    if (s != NC_NOERR) return NcFail(path_, absl::StrCat("definition of ", d->spec.name), s);
    return absl::OkStatus();
  }

  int ncid_;
  const std::string& path_;
  std::vector<Axis> axes_;
  std::vector<DataVar> vars_;
};

// The wind (u10, v10), waves (swh, and mwd with a direction) and currents (uo, vo) variables.
Status AddFields(const WeatherFields& fields, Layout* layout) {
  if (fields.wind) {
    Status s = layout->AddField(*fields.wind, "wind",
                                {{0, "u10", "eastward_wind", "10 metre eastward wind", "m s-1"},
                                 {1, "v10", "northward_wind", "10 metre northward wind", "m s-1"}});
    if (!s.ok()) return s;
  }
  if (fields.waves) {
    std::vector<VarSpec> specs = {
        {0, "swh", "sea_surface_wave_significant_height", "significant wave height", "m"}};
    if (fields.waves->components() == 2) {
      specs.push_back({1, "mwd", "sea_surface_wave_from_direction",
                       "mean wave direction (coming from, clockwise from north)", "degree"});
    }
    if (Status s = layout->AddField(*fields.waves, "waves", specs); !s.ok()) return s;
  }
  if (fields.currents) {
    Status s = layout->AddField(
        *fields.currents, "currents",
        {{0, "uo", "eastward_sea_water_velocity", "eastward surface current", "m s-1"},
         {1, "vo", "northward_sea_water_velocity", "northward surface current", "m s-1"}});
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace

Status WriteNetcdfWeather(const std::string& path, const WeatherFields& fields,
                          const std::string& title, const std::string& source) {
  if (Status s = CheckComponents(path, fields); !s.ok()) return s;
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  OutFile file(path);
  if (int s = file.Create(); s != NC_NOERR) {
    return InvalidArgument("cannot create NetCDF file '%s': %s", path, nc_strerror(s));
  }
  const int ncid = file.id();
  if (Status s = WriteGlobalAttributes(ncid, path, title, source); !s.ok()) return s;
  Layout layout(ncid, path);
  if (Status s = AddFields(fields, &layout); !s.ok()) return s;
  if (int s = nc_enddef(ncid); s != NC_NOERR) return NcFail(path, "nc_enddef", s);
  if (Status s = layout.WriteValues(); !s.ok()) return s;
  if (int s = file.Close(); s != NC_NOERR) return NcFail(path, "closing", s);
  return absl::OkStatus();
}

}  // namespace wxroute
