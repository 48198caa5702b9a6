#include "bench/gfs_subset.h"

#include <eccodes.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/weather/eccodes_handle.h"

namespace wxroute::bench {
namespace {

using Handle = EccodesHandle;
using File = CFile;

// One real source field on its global regular grid.
struct Source {
  Handle handle;
  int nlat = 0, nlon = 0;
  double lat0 = 0, dlat = 0, lon0 = 0, dlon = 0;
  std::vector<double> values;  // [row][column], rows as in the file

  // Bilinear at (lat, lon), periodic in longitude, rows clamped at the poles.
  double At(double lat, double lon) const {
    double r = (lat - lat0) / dlat;
    r = std::fmin(std::fmax(r, 0.0), nlat - 1.000001);
    double c = std::fmod((lon - lon0) / dlon, nlon);
    if (c < 0) c += nlon;
    const int r0 = static_cast<int>(r), c0 = static_cast<int>(c) % nlon;
    const int c1 = (c0 + 1) % nlon;
    const double fr = r - r0, fc = c - std::floor(c);
    auto v = [&](int row, int col) { return values[size_t(row) * size_t(nlon) + size_t(col)]; };
    return (1 - fr) * ((1 - fc) * v(r0, c0) + fc * v(r0, c1)) +
           fr * ((1 - fc) * v(r0 + 1, c0) + fc * v(r0 + 1, c1));
  }
};

long Long(codes_handle* h, const char* key) {
  long v = -1;
  if (codes_get_long(h, key, &v) != CODES_SUCCESS) return -1;
  return v;
}

double Double(codes_handle* h, const char* key) {
  double v = NAN;
  if (codes_get_double(h, key, &v) != CODES_SUCCESS) return NAN;
  return v;
}

Status Check(int err, const char* what) {
  if (err == CODES_SUCCESS) return absl::OkStatus();
  return InvalidArgument("ecCodes refused %s: %s", what, codes_get_error_message(err));
}

StatusOr<Source> ReadSource(File& f, const std::string& path, long number) {
  std::rewind(f.get());
  for (;;) {
    int err = CODES_SUCCESS;
    Handle h(codes_handle_new_from_file(nullptr, f.get(), PRODUCT_GRIB, &err));
    if (!h) break;
    if (Long(h.get(), "edition") != 2 || Long(h.get(), "discipline") != 0 ||
        Long(h.get(), "parameterCategory") != 2 || Long(h.get(), "parameterNumber") != number ||
        Long(h.get(), "typeOfFirstFixedSurface") != 103) {
      continue;
    }
    Source s;
    s.nlon = static_cast<int>(Long(h.get(), "Ni"));
    s.nlat = static_cast<int>(Long(h.get(), "Nj"));
    s.lat0 = Double(h.get(), "latitudeOfFirstGridPointInDegrees");
    const double lat1 = Double(h.get(), "latitudeOfLastGridPointInDegrees");
    s.lon0 = Double(h.get(), "longitudeOfFirstGridPointInDegrees");
    if (s.nlon < 2 || s.nlat < 2 || Long(h.get(), "iScansNegatively") != 0 ||
        Long(h.get(), "jPointsAreConsecutive") != 0) {
      return InvalidArgument("source '%s': 10u/10v is not on a regular grid scanned row by row",
                             path);
    }
    s.dlat = (lat1 - s.lat0) / (s.nlat - 1);
    s.dlon = 360.0 / s.nlon;
    size_t n = size_t(s.nlat) * size_t(s.nlon);
    s.values.resize(n);
    if (Status st = Check(codes_get_double_array(h.get(), "values", s.values.data(), &n),
                          "reading the source values");
        !st.ok()) {
      return st;
    }
    if (n != s.values.size()) return InvalidArgument("source '%s': wrong number of values", path);
    s.handle = std::move(h);
    return s;
  }
  return InvalidArgument("source '%s' has no GRIB2 %s at 10 m (0/2/%d, level type 103)", path,
                         number == 2 ? "10u" : "10v", number);
}

}  // namespace

void Displacement(double t_hours, double* dlat_deg, double* dlon_deg) {
  *dlon_deg = 0.05 * t_hours;
  *dlat_deg = 1.5 * std::sin(2 * M_PI * t_hours / 96.0);
}

StatusOr<GfsSubsetInfo> WriteGfsSubset(const GfsSubsetSpec& spec, const std::string& out_path) {
  if (!(spec.step_deg >= 0.01 && spec.step_deg <= 10) || !(spec.north_deg > spec.south_deg) ||
      !(spec.east_deg > spec.west_deg) || spec.north_deg > 90 || spec.south_deg < -90 ||
      spec.east_deg - spec.west_deg >= 360 || spec.steps < 1 || spec.steps > 1000 ||
      spec.step_hours < 1 || spec.step_hours > 24) {
    return InvalidArgument("GFS subset spec out of bounds");
  }
  const int nlat =
      static_cast<int>(std::lround((spec.north_deg - spec.south_deg) / spec.step_deg)) + 1;
  const int nlon =
      static_cast<int>(std::lround((spec.east_deg - spec.west_deg) / spec.step_deg)) + 1;
  if (size_t(nlat) * size_t(nlon) > 4'000'000) return InvalidArgument("GFS subset too large");
  File in(std::fopen(spec.source_path.c_str(), "rb"));
  if (!in) return absl::NotFoundError("cannot open GFS source " + spec.source_path);
  auto u = ReadSource(in, spec.source_path, 2);
  if (!u.ok()) return u.status();
  auto v = ReadSource(in, spec.source_path, 3);
  if (!v.ok()) return v.status();

  File out(std::fopen(out_path.c_str(), "wb"));
  if (!out) return InvalidArgument("cannot create '%s'", out_path);
  GfsSubsetInfo info;
  info.nlat = nlat;
  info.nlon = nlon;
  std::vector<double> values(size_t(nlat) * size_t(nlon));
  for (int k = 0; k < spec.steps; ++k) {
    const long step = long(k) * spec.step_hours;
    double dlat = 0, dlon = 0;
    Displacement(double(step), &dlat, &dlon);
    for (const Source* src : {&*u, &*v}) {
      Handle h(codes_handle_clone(src->handle.get()));
      if (!h) return InvalidArgument("ecCodes cannot clone the source message");
      codes_handle* g = h.get();
      for (auto [key, value] : {std::pair<const char*, long>{"Ni", nlon},
                                {"Nj", nlat},
                                {"numberOfDataPoints", long(nlat) * nlon},
                                {"forecastTime", step}}) {
        if (Status s = Check(codes_set_long(g, key, value), key); !s.ok()) return s;
      }
      for (auto [key, value] :
           {std::pair<const char*, double>{"latitudeOfFirstGridPointInDegrees", spec.north_deg},
            {"longitudeOfFirstGridPointInDegrees", spec.west_deg},
            {"latitudeOfLastGridPointInDegrees", spec.south_deg},
            {"longitudeOfLastGridPointInDegrees", spec.east_deg},
            {"iDirectionIncrementInDegrees", spec.step_deg},
            {"jDirectionIncrementInDegrees", spec.step_deg}}) {
        if (Status s = Check(codes_set_double(g, key, value), key); !s.ok()) return s;
      }
      for (int r = 0; r < nlat; ++r) {
        const double lat = spec.north_deg - r * spec.step_deg;
        for (int c = 0; c < nlon; ++c) {
          const double lon = spec.west_deg + c * spec.step_deg;
          values[size_t(r) * size_t(nlon) + size_t(c)] = src->At(lat - dlat, lon - dlon);
        }
      }
      if (Status s = Check(codes_set_double_array(g, "values", values.data(), values.size()),
                           "the values");
          !s.ok()) {
        return s;
      }
      const void* msg = nullptr;
      size_t size = 0;
      if (Status s = Check(codes_get_message(g, &msg, &size), "writing the message"); !s.ok()) {
        return s;
      }
      if (std::fwrite(msg, 1, size, out.get()) != size) {
        return InvalidArgument("cannot write '%s'", out_path);
      }
      if (info.packing_type.empty()) {
        char buf[128] = {};
        size_t len = sizeof(buf);
        codes_get_string(g, "packingType", buf, &len);
        info.packing_type = buf;
      }
      ++info.messages;
      info.bytes += size;
    }
  }
  if (std::fflush(out.get()) != 0 || std::ferror(out.get())) {
    return InvalidArgument("cannot write '%s'", out_path);
  }
  return info;
}

}  // namespace wxroute::bench
