#include "core/weather/netcdf_catalog.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/weather/netcdf_classic_header.h"

namespace wxroute::netcdf_internal {

std::string TextAtt(int ncid, int varid, const char* name) {
  nc_type type = NC_NAT;
  size_t len = 0;
  if (nc_inq_att(ncid, varid, name, &type, &len) != NC_NOERR) return "";
  if (type == NC_CHAR) {
    std::string s(len, '\0');
    if (len > 0 && nc_get_att_text(ncid, varid, name, s.data()) != NC_NOERR) return "";
    while (!s.empty() && s.back() == '\0') s.pop_back();
    return s;
  }
  if (type == NC_STRING && len > 0) {
    std::vector<char*> strings(len, nullptr);
    if (nc_get_att_string(ncid, varid, name, strings.data()) != NC_NOERR) return "";
    std::string s = strings[0] != nullptr ? strings[0] : "";
    nc_free_string(len, strings.data());
    return s;
  }
  return "";
}

// A numeric attribute as doubles; nullopt when absent or not numeric.
std::optional<std::vector<double>> NumAtt(int ncid, int varid, const char* name,
                                          nc_type* type_out) {
  nc_type type = NC_NAT;
  size_t len = 0;
  if (nc_inq_att(ncid, varid, name, &type, &len) != NC_NOERR) return std::nullopt;
  if (!IsNumericType(type) || len == 0) return std::nullopt;
  std::vector<double> v(len);
  if (nc_get_att_double(ncid, varid, name, v.data()) != NC_NOERR) return std::nullopt;
  if (type_out != nullptr) *type_out = type;
  return v;
}

std::string Describe(const VarInfo& v) {
  return absl::StrCat(v.name, "(", absl::StrJoin(v.dim_names, ", "), ")");
}

const VarInfo* FindCoordinate(const FileInfo& info, const std::string& dim_name) {
  for (const VarInfo& v : info.vars) {
    if (v.coordinate && v.name == dim_name) return &v;
  }
  return nullptr;
}

namespace {

struct RoleSpec {
  const char* role;
  const char* standard_name;
  const char* names[8];  // known model names, by preference; nullptr-padded
};
// The known model names, for variables without a standard_name (or with this one):
//   u10/v10, 10u/10v   ECMWF (ERA5, IFS) and GFS through grib_to_netcdf / cfgrib
//   UGRD_10maboveground/VGRD_...   GFS through wgrib2 -netcdf
//   u-component_of_wind_height_above_ground/v-...   GFS through a THREDDS (NCSS) server, as
//                      in the 52North WeatherRoutingTool's files
//   uwnd/vwnd          NCEP/NCAR reanalysis
//   swh/mwd            ECMWF waves; VHM0/VMDR  Copernicus Marine waves; HTSGW/DIRPW  NCEP WW3
//   uo/vo              Copernicus Marine currents; utotal/vtotal  Copernicus Marine (total
//                      surface velocity) and GlobCurrent; u/v  OSCAR; ucur/vcur  WW3 output
constexpr int kMaxNames = 8;
constexpr RoleSpec kRoles[] = {
    {"wind_u",
     "eastward_wind",
     {"u10", "10u", "UGRD_10maboveground", "u-component_of_wind_height_above_ground", "uwnd",
      nullptr, nullptr, nullptr}},
    {"wind_v",
     "northward_wind",
     {"v10", "10v", "VGRD_10maboveground", "v-component_of_wind_height_above_ground", "vwnd",
      nullptr, nullptr, nullptr}},
    {"wave_height",
     "sea_surface_wave_significant_height",
     {"swh", "VHM0", "HTSGW_surface", "HTSGW", nullptr, nullptr, nullptr, nullptr}},
    {"wave_from_direction",
     "sea_surface_wave_from_direction",
     {"mwd", "VMDR", "DIRPW_surface", "DIRPW", nullptr, nullptr, nullptr, nullptr}},
    {"current_u",
     "eastward_sea_water_velocity",
     {"uo", "utotal", "u", "ucur", nullptr, nullptr, nullptr, nullptr}},
    {"current_v",
     "northward_sea_water_velocity",
     {"vo", "vtotal", "v", "vcur", nullptr, nullptr, nullptr, nullptr}},
};

int NameRank(const RoleSpec& r, const std::string& name) {
  for (int i = 0; i < kMaxNames; ++i) {
    if (r.names[i] != nullptr && name == r.names[i]) return i;
  }
  return -1;
}

// Gives each data variable its role: CF standard_name first (among several with it, the one
// with the most preferred known name, then file order), then, among variables without a
// standard_name, the most preferred known model name, so u/v pairs stay pairs. Why each was
// chosen is kept in its `why`.
void AssignRoles(FileInfo* info) {
  for (const RoleSpec& r : kRoles) {
    VarInfo* best = nullptr;
    int best_rank = 0;
    std::vector<VarInfo*> others;
    for (VarInfo& v : info->vars) {
      if (v.coordinate || v.dims.size() < 2) continue;
      const int rank = NameRank(r, v.name);
      int score = -1;
      if (!v.standard_name.empty()) {
        if (v.standard_name == r.standard_name) score = rank >= 0 ? rank : kMaxNames;
      } else if (rank >= 0) {
        score = kMaxNames + 1 + rank;
      }
      if (score < 0) continue;
      if (best == nullptr || score < best_rank) {
        if (best != nullptr) others.push_back(best);
        best = &v;
        best_rank = score;
      } else {
        others.push_back(&v);
      }
    }
    if (best == nullptr) continue;
    best->role = r.role;
    best->why = best_rank <= kMaxNames
                    ? absl::StrCat("CF standard_name ", r.standard_name)
                    : absl::StrCat("no standard_name; known model name ", best->name);
    for (const VarInfo* o : others) {
      info->notes.push_back(absl::StrFormat("variable %s would also serve as %s; %s is used",
                                            o->name, r.role, best->name));
    }
  }
  // A wave direction given towards serves as the "from" direction when the file has none: it is
  // turned round when read (ReadField). ecCodes' GRIB parameters have no "towards" wave
  // direction: GRIB wave directions are read as "from".
  bool has_from = false;
  for (const VarInfo& v : info->vars) has_from |= v.role == "wave_from_direction";
  for (VarInfo& v : info->vars) {
    if (v.coordinate || v.dims.size() < 2 || v.standard_name != "sea_surface_wave_to_direction") {
      continue;
    }
    if (has_from) {
      info->notes.push_back(absl::StrFormat(
          "variable %s (wave direction towards) not used: the file has a wave direction from",
          v.name));
      continue;
    }
    v.role = "wave_from_direction";
    v.towards = true;
    v.why = "CF standard_name sea_surface_wave_to_direction, turned to from (+180, mod 360)";
    has_from = true;
  }
  // A wave direction alone is of no use.
  VarInfo* height = nullptr;
  VarInfo* direction = nullptr;
  for (VarInfo& v : info->vars) {
    if (v.role == "wave_height") height = &v;
    if (v.role == "wave_from_direction") direction = &v;
  }
  if (direction != nullptr && height == nullptr) {
    direction->role.clear();
    info->notes.push_back(absl::StrFormat(
        "variable %s (wave direction) not used: the file has no wave height", direction->name));
  }
  // Named like one of ours but declared to be something else.
  for (const VarInfo& v : info->vars) {
    if (!v.role.empty() || v.coordinate || v.standard_name.empty()) continue;
    for (const RoleSpec& r : kRoles) {
      if (NameRank(r, v.name) >= 0) {
        info->notes.push_back(
            absl::StrFormat("variable %s not used: its standard_name '%s' is not %s", v.name,
                            v.standard_name, r.standard_name));
        break;
      }
    }
  }
}

// Whether the dimension `name` holds ensemble members: named number (ERA5, ECMWF), realization
// or ensemble, or with a coordinate variable of CF standard_name realization.
bool IsMemberDimension(const FileInfo& info, const std::string& name) {
  if (name == "number" || name == "realization" || name == "ensemble") return true;
  for (const VarInfo& c : info.vars) {
    if (c.coordinate && c.name == name && c.standard_name == "realization") return true;
  }
  return false;
}

// Marks each data variable's member dimension (any but the last two, latitude and longitude).
void FindMemberDimensions(FileInfo* info) {
  for (VarInfo& v : info->vars) {
    if (v.coordinate || v.dims.size() < 3) continue;
    for (size_t i = 0; i + 2 < v.dims.size(); ++i) {
      if (IsMemberDimension(*info, v.dim_names[i])) {
        v.member_dim = int(i);
        break;
      }
    }
  }
}

// nc_open, with its failures explained by what the file looked like.
Status NcOpen(const std::string& path, NetcdfContainer container, NcFile* file) {
  int id = -1;
  const int st = nc_open(path.c_str(), NC_NOWRITE, &id);
  if (st != NC_NOERR) {
    if (container == NetcdfContainer::kHdf5) {
      return InvalidArgument(
          "NetCDF file '%s' looks like NetCDF-4/HDF5 but cannot be read; is it truncated or "
          "corrupt? (netCDF: %s)",
          path, nc_strerror(st));
    }
    if (st == NC_ENOTNC) {
      return InvalidArgument("'%s' is not a NetCDF file (netCDF: %s)", path, nc_strerror(st));
    }
    return InvalidArgument("cannot open NetCDF file '%s': %s", path, nc_strerror(st));
  }
  file->reset(id);
  return absl::OkStatus();
}

// The variables of the open file, in file order, with their dimensions and text attributes.
Status ListVariables(int id, FileInfo* info) {
  const std::string& path = info->path;
  int nvars = 0;
  if (int s = nc_inq_nvars(id, &nvars); s != NC_NOERR) {
    return InvalidArgument("cannot list the variables of NetCDF file '%s': %s", path,
                           nc_strerror(s));
  }
  for (int varid = 0; varid < nvars; ++varid) {
    VarInfo v;
    v.id = varid;
    char name[NC_MAX_NAME + 1] = {};
    int ndims = 0;
    if (int s = nc_inq_var(id, varid, name, &v.type, &ndims, nullptr, nullptr); s != NC_NOERR) {
      return InvalidArgument("cannot read variable %d of NetCDF file '%s': %s", varid, path,
                             nc_strerror(s));
    }
    v.name = name;
    v.dims.resize(size_t(ndims));
    if (ndims > 0) nc_inq_vardimid(id, varid, v.dims.data());
    for (int d : v.dims) {
      char dname[NC_MAX_NAME + 1] = {};
      size_t len = 0;
      if (int s = nc_inq_dim(id, d, dname, &len); s != NC_NOERR) {
        return InvalidArgument("cannot read a dimension of variable %s in NetCDF file '%s': %s",
                               v.name, path, nc_strerror(s));
      }
      v.dim_names.push_back(dname);
      v.shape.push_back(len);
    }
    v.standard_name = TextAtt(id, varid, "standard_name");
    v.units = TextAtt(id, varid, "units");
    v.long_name = TextAtt(id, varid, "long_name");
    v.coordinate = ndims == 1 && v.dim_names[0] == v.name;
    info->vars.push_back(std::move(v));
  }
  return absl::OkStatus();
}

}  // namespace

Status OpenCatalog(const std::string& path, NcFile* file, FileInfo* info) {
  StatusOr<NetcdfContainer> container = CheckNetcdfFileBeforeOpen(path);
  if (!container.ok()) return container.status();
  if (Status s = NcOpen(path, *container, file); !s.ok()) return s;
  const int id = file->id();
  info->path = path;
  int format = 0;
  if (nc_inq_format(id, &format) != NC_NOERR) format = 0;
  info->format =
      (format == NC_FORMAT_NETCDF4 || format == NC_FORMAT_NETCDF4_CLASSIC) ? "netcdf4" : "netcdf3";
  if (Status s = ListVariables(id, info); !s.ok()) return s;
  FindMemberDimensions(info);
  AssignRoles(info);
  return absl::OkStatus();
}

}  // namespace wxroute::netcdf_internal
