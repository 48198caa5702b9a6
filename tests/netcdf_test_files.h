// NetCDF files written by tests with the netCDF-C API, so that what a file holds is stated in
// the test that reads it: coordinates, (time, latitude, longitude) variables with text and
// numeric attributes. Used by the NetCDF reader and weather format tests.
#pragma once

#include <gtest/gtest.h>
#include <netcdf.h>

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "core/weather/netcdf_reader.h"

namespace wxroute::testing_support {

// A netCDF-C call that must succeed (a fatal test failure naming `what` otherwise).
inline void NcCheck(int status, const std::string& what) {
  ASSERT_EQ(status, NC_NOERR) << what << ": " << nc_strerror(status);
}

struct NumAtt {
  std::string name;
  nc_type type;
  std::vector<double> values;
};

struct Coord {
  std::string name;
  std::vector<double> values;
  std::vector<std::pair<std::string, std::string>> text;
};

struct Var {
  std::string name;
  std::vector<std::string> dims;
  nc_type type = NC_FLOAT;
  std::vector<double> values;  // row-major, stored as `type`
  std::vector<std::pair<std::string, std::string>> text;
  std::vector<NumAtt> num;
};

inline Coord Lat(std::vector<double> v, std::string name = "latitude") {
  return {std::move(name), std::move(v), {{"units", "degrees_north"}}};
}
inline Coord Lon(std::vector<double> v, std::string name = "longitude") {
  return {std::move(name), std::move(v), {{"units", "degrees_east"}}};
}
inline Coord Time(std::vector<double> v, std::string units, std::string name = "time") {
  return {std::move(name), std::move(v), {{"units", std::move(units)}, {"calendar", "standard"}}};
}

// A (time, latitude, longitude) float variable with the given units and values.
inline Var Field(std::string name, std::string units, std::vector<double> values,
                 std::vector<std::string> dims = {"time", "latitude", "longitude"}) {
  Var v;
  v.name = std::move(name);
  v.dims = std::move(dims);
  v.values = std::move(values);
  v.text = {{"units", std::move(units)}};
  return v;
}

inline void WriteFile(const std::string& path, const std::vector<Coord>& coords,
                      const std::vector<Var>& vars, int mode = NC_CLOBBER | NC_NETCDF4) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  int ncid = -1;
  NcCheck(nc_create(path.c_str(), mode, &ncid), "create " + path);
  std::map<std::string, int> dimids;
  std::vector<int> coord_ids;
  for (const Coord& c : coords) {
    int dimid = -1, varid = -1;
    NcCheck(nc_def_dim(ncid, c.name.c_str(), c.values.size(), &dimid), c.name);
    dimids[c.name] = dimid;
    NcCheck(nc_def_var(ncid, c.name.c_str(), NC_DOUBLE, 1, &dimid, &varid), c.name);
    for (const auto& [k, t] : c.text) {
      NcCheck(nc_put_att_text(ncid, varid, k.c_str(), t.size(), t.data()), k);
    }
    coord_ids.push_back(varid);
  }
  std::vector<int> var_ids;
  for (const Var& v : vars) {
    std::vector<int> d;
    for (const std::string& n : v.dims) d.push_back(dimids.at(n));
    int varid = -1;
    NcCheck(nc_def_var(ncid, v.name.c_str(), v.type, int(d.size()), d.data(), &varid), v.name);
    for (const auto& [k, t] : v.text) {
      NcCheck(nc_put_att_text(ncid, varid, k.c_str(), t.size(), t.data()), k);
    }
    for (const NumAtt& a : v.num) {
      NcCheck(
          nc_put_att_double(ncid, varid, a.name.c_str(), a.type, a.values.size(), a.values.data()),
          a.name);
    }
    var_ids.push_back(varid);
  }
  NcCheck(nc_enddef(ncid), "enddef");
  for (size_t i = 0; i < coords.size(); ++i) {
    NcCheck(nc_put_var_double(ncid, coord_ids[i], coords[i].values.data()), coords[i].name);
  }
  for (size_t i = 0; i < vars.size(); ++i) {
    NcCheck(nc_put_var_double(ncid, var_ids[i], vars[i].values.data()), vars[i].name);
  }
  NcCheck(nc_close(ncid), "close");
}

// 2 times x 3 latitudes x 4 longitudes of the same value.
inline std::vector<double> Constant(double x, size_t n = 24) { return std::vector<double>(n, x); }

// The (time, latitude, longitude) coordinates most error cases use.
inline std::vector<Coord> SmallCoords() {
  return {Time({0, 6}, "hours since 2020-01-01 00:00:00"), Lat({-10, 0, 10}), Lon({0, 10, 20, 30})};
}

}  // namespace wxroute::testing_support
