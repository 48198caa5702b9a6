#include "core/weather/netcdf_reader.h"

#include <H5Epublic.h>
#include <netcdf.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <system_error>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/weather/dataset.h"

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

constexpr uint64_t kMaxValues = 2'000'000'000;  // per field, as for the synthetic fields
constexpr uint64_t kMaxHeaderBytes = uint64_t{64} << 20;

std::string BaseName(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

// ---------------------------------------------------------------------------------------------
// The file before netCDF-C sees it: existence, size, and for NetCDF-3 the header's own account
// of how long the file must be (netCDF-C reads the missing tail of a truncated classic file as
// zeros without complaint, and older versions abort on some corrupt headers).

StatusOr<uint64_t> CheckFile(const std::string& path) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (st.type() == std::filesystem::file_type::not_found) {
    return absl::NotFoundError(absl::StrFormat("NetCDF file '%s' not found", path));
  }
  if (ec) {
    return InvalidArgument("cannot access NetCDF file '%s': %s", path, ec.message());
  }
  if (std::filesystem::is_directory(st)) {
    return InvalidArgument("'%s' is a directory, not a NetCDF file", path);
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return InvalidArgument("cannot access NetCDF file '%s': %s", path, ec.message());
  if (size == 0) return InvalidArgument("NetCDF file '%s' is empty (0 bytes)", path);
  return uint64_t(size);
}

std::string ReadPrefix(const std::string& path, uint64_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string buf(static_cast<size_t>(n), '\0');
  in.read(buf.data(), static_cast<std::streamsize>(n));
  buf.resize(static_cast<size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  return buf;
}

// Big-endian reads over a buffer, failing (not throwing) past its end.
class ByteCursor {
 public:
  explicit ByteCursor(const std::string& data) : data_(data) {}
  bool ReadU32(uint64_t* v) { return ReadBig(4, v); }
  bool ReadU64(uint64_t* v) { return ReadBig(8, v); }
  bool Skip(uint64_t n) {
    if (n > data_.size() - pos_) return false;
    pos_ += static_cast<size_t>(n);
    return true;
  }
  bool ReadText(uint64_t n, std::string* out) {
    if (n > data_.size() - pos_) return false;
    *out = data_.substr(pos_, static_cast<size_t>(n));
    pos_ += static_cast<size_t>(n);
    return true;
  }
  uint64_t remaining() const { return data_.size() - pos_; }

 private:
  bool ReadBig(int bytes, uint64_t* v) {
    if (data_.size() - pos_ < size_t(bytes)) return false;
    uint64_t r = 0;
    for (int i = 0; i < bytes; ++i) r = (r << 8) | static_cast<unsigned char>(data_[pos_ + i]);
    pos_ += size_t(bytes);
    *v = r;
    return true;
  }
  const std::string& data_;
  size_t pos_ = 0;
};

struct ClassicHeaderCheck {
  bool incomplete = false;  // the buffer ended inside the header: read more and try again
  std::string error;        // the header is malformed
  uint64_t data_end = 0;    // bytes the variables need (0 when the record count is "streaming")
};

uint64_t ClassicTypeSize(uint64_t type, int version) {
  switch (type) {
    case NC_BYTE:
    case NC_CHAR:
      return 1;
    case NC_SHORT:
      return 2;
    case NC_INT:
    case NC_FLOAT:
      return 4;
    case NC_DOUBLE:
      return 8;
    default:
      break;
  }
  if (version == 5) {
    if (type == NC_UBYTE) return 1;
    if (type == NC_USHORT) return 2;
    if (type == NC_UINT) return 4;
    if (type == NC_INT64 || type == NC_UINT64) return 8;
  }
  return 0;
}

// Walks a NetCDF-3 (CDF-1, CDF-2, CDF-5) header as laid out in the format specification and
// computes where the last variable's data ends.
ClassicHeaderCheck CheckClassicHeader(const std::string& buf) {
  ClassicHeaderCheck out;
  ByteCursor c(buf);
  const int version = static_cast<unsigned char>(buf[3]);
  bool name_too_long = false;
  auto incomplete = [&out, &name_too_long]() {
    if (name_too_long) {
      out.error = "a name longer than NC_MAX_NAME";
    } else {
      out.incomplete = true;
    }
    return out;
  };
  auto bad = [&out](std::string what) {
    out.error = std::move(what);
    return out;
  };
  auto read_count = [&](uint64_t* v) { return version == 5 ? c.ReadU64(v) : c.ReadU32(v); };
  auto read_name = [&](std::string* name) {
    uint64_t len = 0;
    if (!read_count(&len)) return false;
    if (len > 4 * NC_MAX_NAME) {
      name_too_long = true;
      return false;
    }
    if (!c.ReadText(len, name)) return false;
    return c.Skip((4 - len % 4) % 4);
  };
  c.Skip(4);
  uint64_t numrecs = 0;
  if (!read_count(&numrecs)) return incomplete();
  const bool streaming = version == 5 ? numrecs == ~uint64_t{0} : numrecs == 0xFFFFFFFFu;

  // dim_list
  uint64_t tag = 0, n = 0;
  if (!c.ReadU32(&tag) || !read_count(&n)) return incomplete();
  if (tag != 0x0A && !(tag == 0 && n == 0)) return bad("bad dimension list tag");
  if (n > c.remaining() / 8)
    return n > (uint64_t{1} << 32) ? bad("bad dimension count") : incomplete();
  std::vector<uint64_t> dim_len(static_cast<size_t>(n));
  for (uint64_t& len : dim_len) {
    std::string name;
    if (!read_name(&name) || !read_count(&len)) return incomplete();
  }
  // attribute lists
  auto skip_atts = [&]() -> int {  // 0 ok, 1 incomplete, 2 bad
    uint64_t atag = 0, natt = 0;
    if (!c.ReadU32(&atag) || !read_count(&natt)) return 1;
    if (atag != 0x0C && !(atag == 0 && natt == 0)) return 2;
    for (uint64_t i = 0; i < natt; ++i) {
      std::string name;
      uint64_t type = 0, nelems = 0;
      if (!read_name(&name) || !c.ReadU32(&type) || !read_count(&nelems)) return 1;
      const uint64_t size = ClassicTypeSize(type, version);
      if (size == 0) return 2;
      if (nelems > (uint64_t{1} << 40)) return 2;
      const uint64_t bytes = nelems * size;
      if (!c.Skip(bytes + (4 - bytes % 4) % 4)) return 1;
    }
    return 0;
  };
  if (int r = skip_atts(); r != 0) return r == 1 ? incomplete() : bad("bad global attribute list");

  // var_list
  if (!c.ReadU32(&tag) || !read_count(&n)) return incomplete();
  if (tag != 0x0B && !(tag == 0 && n == 0)) return bad("bad variable list tag");
  struct Var {
    uint64_t begin, bytes;  // bytes: one record's worth for record variables
    bool record;
  };
  std::vector<Var> vars;
  for (uint64_t i = 0; i < n; ++i) {
    std::string name;
    uint64_t ndims = 0;
    if (!read_name(&name) || !read_count(&ndims)) return incomplete();
    if (ndims > 1024) return bad("variable '" + name + "' has too many dimensions");
    uint64_t count = 1;
    bool record = false;
    for (uint64_t d = 0; d < ndims; ++d) {
      uint64_t id = 0;
      if (!read_count(&id)) return incomplete();
      if (id >= dim_len.size()) return bad("variable '" + name + "' has a bad dimension id");
      if (dim_len[id] == 0) {
        if (d != 0) return bad("variable '" + name + "' has the record dimension not first");
        record = true;
        continue;
      }
      if (count > (uint64_t{1} << 62) / dim_len[id])
        return bad("variable '" + name + "' is too large");
      count *= dim_len[id];
    }
    if (int r = skip_atts(); r != 0) {
      return r == 1 ? incomplete() : bad("bad attribute list of variable '" + name + "'");
    }
    uint64_t type = 0, vsize = 0, begin = 0;
    if (!c.ReadU32(&type) || !read_count(&vsize)) return incomplete();
    if (!(version == 1 ? c.ReadU32(&begin) : c.ReadU64(&begin))) return incomplete();
    const uint64_t size = ClassicTypeSize(type, version);
    if (size == 0) return bad("variable '" + name + "' has an unknown type");
    if (count > (uint64_t{1} << 60) / size) return bad("variable '" + name + "' is too large");
    vars.push_back({begin, count * size, record});
  }
  if (streaming) return out;
  const size_t nrec_vars =
      size_t(std::count_if(vars.begin(), vars.end(), [](const Var& v) { return v.record; }));
  uint64_t recsize = 0;
  for (const Var& v : vars) {
    if (v.record) recsize += nrec_vars == 1 ? v.bytes : v.bytes + (4 - v.bytes % 4) % 4;
  }
  for (const Var& v : vars) {
    uint64_t end = v.begin;
    if (!v.record) {
      end += v.bytes;
    } else if (numrecs > 0) {
      if (recsize > 0 && numrecs - 1 > (uint64_t{1} << 62) / recsize)
        return bad("too many records");
      end += (numrecs - 1) * recsize + v.bytes;
    }
    out.data_end = std::max(out.data_end, end);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// netCDF-C helpers. All are called with NetcdfMutex() held.

class NcFile {
 public:
  NcFile() = default;
  NcFile(const NcFile&) = delete;
  NcFile& operator=(const NcFile&) = delete;
  ~NcFile() {
    if (id_ >= 0) nc_close(id_);
  }
  void reset(int id) { id_ = id; }
  int id() const { return id_; }

 private:
  int id_ = -1;
};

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

bool IsNumericType(nc_type t) { return t >= NC_BYTE && t <= NC_UINT64 && t != NC_CHAR; }

// A numeric attribute as doubles; nullopt when absent or not numeric.
std::optional<std::vector<double>> NumAtt(int ncid, int varid, const char* name,
                                          nc_type* type_out = nullptr) {
  nc_type type = NC_NAT;
  size_t len = 0;
  if (nc_inq_att(ncid, varid, name, &type, &len) != NC_NOERR) return std::nullopt;
  if (!IsNumericType(type) || len == 0) return std::nullopt;
  std::vector<double> v(len);
  if (nc_get_att_double(ncid, varid, name, v.data()) != NC_NOERR) return std::nullopt;
  if (type_out != nullptr) *type_out = type;
  return v;
}

struct VarInfo {
  int id = -1;
  std::string name;
  nc_type type = NC_NAT;
  std::vector<int> dims;
  std::vector<size_t> shape;
  std::vector<std::string> dim_names;
  std::string standard_name, units, long_name;
  bool coordinate = false;  // 1-D and named like its dimension
  std::string role;
  std::string why;  // why it has its role
  // A wave direction given towards (standard_name sea_surface_wave_to_direction), turned to
  // "from" (+180, mod 360) when read.
  bool towards = false;
  // The position in dims of its ensemble member dimension (docs/ensembles.md), or -1.
  int member_dim = -1;
};

struct FileInfo {
  std::string path;
  std::string format;
  std::vector<VarInfo> vars;
  std::vector<std::string> notes;  // about roles
};

std::string Describe(const VarInfo& v) {
  return absl::StrCat(v.name, "(", absl::StrJoin(v.dim_names, ", "), ")");
}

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

Status Open(const std::string& path, NcFile* file, FileInfo* info) {
  StatusOr<uint64_t> size = CheckFile(path);
  if (!size.ok()) return size.status();
  std::string head = ReadPrefix(path, std::min<uint64_t>(*size, uint64_t{1} << 20));
  const bool classic = head.size() >= 4 && head.compare(0, 3, "CDF") == 0 &&
                       (head[3] == 1 || head[3] == 2 || head[3] == 5);
  const bool hdf5 = head.compare(0, 8, "\x89HDF\r\n\x1a\n") == 0;
  if (classic) {
    for (;;) {
      const ClassicHeaderCheck h = CheckClassicHeader(head);
      if (h.incomplete && head.size() < *size && head.size() < kMaxHeaderBytes) {
        head = ReadPrefix(path, std::min<uint64_t>(*size, uint64_t(head.size()) * 8));
        continue;
      }
      if (h.incomplete && head.size() < *size) {
        return InvalidArgument("NetCDF file '%s' has a corrupt header (longer than %d bytes)", path,
                               kMaxHeaderBytes);
      }
      if (h.incomplete) {
        return InvalidArgument(
            "NetCDF file '%s' is truncated: the file (%d bytes) ends inside its header", path,
            *size);
      }
      if (!h.error.empty()) {
        return InvalidArgument("NetCDF file '%s' has a corrupt header (%s)", path, h.error);
      }
      if (h.data_end > *size) {
        return InvalidArgument(
            "NetCDF file '%s' is truncated: its header puts the end of the data at byte %d but "
            "the file has only %d bytes",
            path, h.data_end, *size);
      }
      break;
    }
  }
  int id = -1;
  const int st = nc_open(path.c_str(), NC_NOWRITE, &id);
  if (st != NC_NOERR) {
    if (hdf5) {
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
  info->path = path;
  int format = 0;
  if (nc_inq_format(id, &format) != NC_NOERR) format = 0;
  info->format =
      (format == NC_FORMAT_NETCDF4 || format == NC_FORMAT_NETCDF4_CLASSIC) ? "netcdf4" : "netcdf3";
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
  FindMemberDimensions(info);
  AssignRoles(info);
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// Units and time.

std::string NormalizedUnit(const std::string& units) {
  std::string out;
  for (absl::string_view part :
       absl::StrSplit(absl::AsciiStrToLower(units), absl::ByAnyChar(" \t"), absl::SkipEmpty())) {
    if (!out.empty()) out += ' ';
    out.append(part.data(), part.size());
  }
  return out;
}

bool OneOf(const std::string& s, std::initializer_list<const char*> options) {
  for (const char* o : options) {
    if (s == o) return true;
  }
  return false;
}

enum class Quantity { kVelocity, kHeight, kDirection };

// Factor from the file's unit to the core's (m/s, m, degrees); nullopt for an unknown unit.
std::optional<double> UnitFactor(Quantity q, const std::string& units) {
  const std::string u = NormalizedUnit(units);
  switch (q) {
    case Quantity::kVelocity:
      if (OneOf(u, {"m s-1",
                    "m/s",
                    "m s**-1",
                    "m s^-1",
                    "m.s-1",
                    "m.s**-1",
                    "ms-1",
                    "m sec-1",
                    "m/sec",
                    "meter/sec",
                    "meters/sec",
                    "metre/sec",
                    "metres/sec",
                    "meter second-1",
                    "meters second-1",
                    "metre second-1",
                    "metres second-1",
                    "meter/second",
                    "meters/second",
                    "metre/second",
                    "metres/second",
                    "meters per second",
                    "metres per second"})) {
        return 1.0;
      }
      if (OneOf(u, {"knots", "knot", "kt", "kts", "kn"})) return 1.0 / kKnotsPerMps;
      if (OneOf(u, {"cm s-1", "cm/s", "cm s**-1", "cm s^-1", "cm.s-1", "cm sec-1", "cm/sec",
                    "centimeter/second", "centimeters/second", "centimetre/second",
                    "centimetres/second", "centimeters per second", "centimetres per second"})) {
        return 0.01;
      }
      return std::nullopt;
    case Quantity::kHeight:
      if (OneOf(u, {"m", "meter", "meters", "metre", "metres"})) return 1.0;
      return std::nullopt;
    case Quantity::kDirection:
      if (OneOf(u, {"degree", "degrees", "degree_true", "degrees_true", "degree true",
                    "degrees true", "deg"})) {
        return 1.0;
      }
      return std::nullopt;
  }
  return std::nullopt;
}

const char* AcceptedUnits(Quantity q) {
  switch (q) {
    case Quantity::kVelocity:
      return "m s-1 (m/s, m s**-1, ...), knots, cm s-1 (cm/s)";
    case Quantity::kHeight:
      return "m (meter, metre)";
    case Quantity::kDirection:
      return "degree, degrees, degree_true";
  }
  return "";
}

// Days from 1970-01-01 to the proleptic Gregorian date y-m-d (H. Hinnant's days_from_civil).
int64_t DaysFromCivil(int64_t y, int64_t m, int64_t d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

bool IsLeap(int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

struct TimeAxisUnits {
  double seconds_per_unit = 3600;
  double reference_epoch_seconds = 0;
};

// "<unit> since <date>[ <time>][ <zone>]", e.g. "hours since 1900-01-01 00:00:0.0",
// "days since 1950-01-01", "seconds since 1970-01-01T00:00:00Z".
StatusOr<TimeAxisUnits> ParseTimeUnits(const std::string& units, const std::string& calendar,
                                       const std::string& where) {
  const std::string u = NormalizedUnit(units);
  const size_t since = u.find(" since ");
  if (since == std::string::npos) {
    return InvalidArgument(
        "%s: time units '%s' are not '<seconds|minutes|hours|days> since <date>'", where, units);
  }
  TimeAxisUnits out;
  const std::string unit = u.substr(0, since);
  if (OneOf(unit, {"second", "seconds", "sec", "secs", "s"})) {
    out.seconds_per_unit = 1;
  } else if (OneOf(unit, {"minute", "minutes", "min", "mins"})) {
    out.seconds_per_unit = 60;
  } else if (OneOf(unit, {"hour", "hours", "hr", "hrs", "h"})) {
    out.seconds_per_unit = 3600;
  } else if (OneOf(unit, {"day", "days", "d"})) {
    out.seconds_per_unit = 86400;
  } else {
    return InvalidArgument(
        "%s: time unit '%s' (in '%s') is not supported; use seconds, minutes, hours or days", where,
        unit, units);
  }
  const std::string s = u.substr(since + 7);
  size_t pos = 0;
  auto bad_date = [&]() {
    return InvalidArgument("%s: cannot read the reference time '%s' in time units '%s'", where, s,
                           units);
  };
  auto number = [&](int64_t* v, int max_digits) {
    const size_t start = pos;
    int64_t r = 0;
    while (pos < s.size() && pos - start < size_t(max_digits) && absl::ascii_isdigit(s[pos])) {
      r = r * 10 + (s[pos] - '0');
      ++pos;
    }
    *v = r;
    return pos > start;
  };
  auto eat = [&](char ch) {
    if (pos < s.size() && s[pos] == ch) {
      ++pos;
      return true;
    }
    return false;
  };
  int64_t year = 0, month = 0, day = 0, hour = 0, minute = 0;
  double second = 0;
  const bool negative_year = eat('-');
  if (!number(&year, 6) || !eat('-') || !number(&month, 2) || !eat('-') || !number(&day, 2)) {
    return bad_date();
  }
  if (negative_year) year = -year;
  if ((eat('t') || eat(' ')) && pos < s.size() && absl::ascii_isdigit(s[pos])) {
    if (!number(&hour, 2)) return bad_date();
    if (eat(':')) {
      if (!number(&minute, 2)) return bad_date();
      if (eat(':')) {
        int64_t whole = 0;
        if (!number(&whole, 2)) return bad_date();
        second = double(whole);
        if (eat('.')) {
          double scale = 0.1;
          while (pos < s.size() && absl::ascii_isdigit(s[pos])) {
            second += scale * (s[pos] - '0');
            scale *= 0.1;
            ++pos;
          }
        }
      }
    }
  }
  eat(' ');
  double offset_seconds = 0;
  if (pos < s.size()) {
    const std::string zone = s.substr(pos);
    if (OneOf(zone, {"z", "utc", "gmt"})) {
      pos = s.size();
    } else if (s[pos] == '+' || s[pos] == '-') {
      const double sign = s[pos] == '-' ? -1 : 1;
      ++pos;
      int64_t oh = 0, om = 0;
      const size_t start = pos;
      if (!number(&oh, 2)) return bad_date();
      if (eat(':')) {
        if (!number(&om, 2)) return bad_date();
      } else if (pos - start == 2 && pos < s.size()) {
        if (!number(&om, 2)) return bad_date();  // +hhmm
      }
      if (oh > 14 || om > 59) return bad_date();
      offset_seconds = sign * double(oh * 3600 + om * 60);
    }
    if (pos != s.size()) return bad_date();
  }
  static constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12 || day < 1 ||
      day > kDays[month - 1] + ((month == 2 && IsLeap(year)) ? 1 : 0) || hour > 24 || minute > 59 ||
      !(second < 61)) {
    return bad_date();
  }
  const std::string cal = NormalizedUnit(calendar);
  if (cal.empty() || cal == "standard" || cal == "gregorian") {
    if (year < 1582 || (year == 1582 && (month < 10 || (month == 10 && day < 15)))) {
      return InvalidArgument(
          "%s: reference time '%s' falls before 1582-10-15, where the '%s' calendar is Julian; "
          "only Gregorian dates are supported",
          where, s, cal.empty() ? "standard" : cal);
    }
  } else if (cal != "proleptic_gregorian") {
    return InvalidArgument(
        "%s: calendar '%s' is not supported; use standard, gregorian or proleptic_gregorian", where,
        calendar);
  }
  out.reference_epoch_seconds = double(DaysFromCivil(year, month, day)) * 86400.0 +
                                double(hour * 3600 + minute * 60) + second - offset_seconds;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Axes and values of one data variable.

const VarInfo* FindCoordinate(const FileInfo& info, const std::string& dim_name) {
  for (const VarInfo& v : info.vars) {
    if (v.coordinate && v.name == dim_name) return &v;
  }
  return nullptr;
}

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

// `full` without its member dimension, whose index `member` is read.
StatusOr<Component> ReadComponent(int ncid, const FileInfo& info, const VarInfo& full, Quantity q,
                                  bool is_wind, size_t member, std::vector<std::string>* notes) {
  VarInfo v = full;
  if (full.member_dim >= 0) {
    v.dims.erase(v.dims.begin() + full.member_dim);
    v.shape.erase(v.shape.begin() + full.member_dim);
    v.dim_names.erase(v.dim_names.begin() + full.member_dim);
  }
  const std::string& path = info.path;
  const size_t nd = v.dims.size();
  const std::string dims = absl::StrJoin(v.dim_names, ", ");
  auto bad_dims = [&](const std::string& why) {
    return InvalidArgument(
        "variable %s in %s has dimensions (%s): %s; expected (time, [depth or height of size 1], "
        "latitude, longitude), the level also before the time, and for wind a height axis "
        "holding 10 m",
        v.name, path, dims, why);
  };
  if (nd != 3 && nd != 4) return bad_dims(absl::StrCat(nd, " dimensions"));
  auto is_time = [&](size_t i) {
    const VarInfo* c = FindCoordinate(info, v.dim_names[i]);
    return c != nullptr && NormalizedUnit(c->units).find(" since ") != std::string::npos;
  };
  // (time, level, lat, lon) or, as Copernicus Marine writes some, (level, time, lat, lon).
  LevelChoice level;
  const size_t time_dim = (nd == 4 && !is_time(0) && is_time(1)) ? 1 : 0;
  level.dim = time_dim == 0 ? 1 : 0;
  for (size_t i : {time_dim, nd - 2, nd - 1}) {
    if (FindCoordinate(info, v.dim_names[i]) == nullptr) {
      return bad_dims(absl::StrCat("dimension '", v.dim_names[i], "' has no coordinate variable"));
    }
  }
  const VarInfo* tc = FindCoordinate(info, v.dim_names[time_dim]);
  const VarInfo* yc = FindCoordinate(info, v.dim_names[nd - 2]);
  const VarInfo* xc = FindCoordinate(info, v.dim_names[nd - 1]);
  if (!LooksLikeLatitude(*yc, TextAtt(ncid, yc->id, "axis"))) {
    return bad_dims(
        absl::StrCat("dimension '", yc->name, "' (units '", yc->units, "') is not latitude"));
  }
  if (!LooksLikeLongitude(*xc, TextAtt(ncid, xc->id, "axis"))) {
    return bad_dims(
        absl::StrCat("dimension '", xc->name, "' (units '", xc->units, "') is not longitude"));
  }
  if (!is_time(time_dim)) {
    return bad_dims(
        absl::StrCat("dimension '", tc->name, "' (units '", tc->units, "') is not a time"));
  }
  if (nd == 4) {
    const std::string& name = v.dim_names[level.dim];
    // The level's coordinate values, when it has a coordinate variable that can be read.
    const VarInfo* lc = FindCoordinate(info, name);
    std::vector<double> lv;
    if (lc != nullptr) {
      if (auto read = ReadCoordinateValues(ncid, *lc, path); read.ok()) lv = std::move(*read);
    }
    const std::string lunits = lc != nullptr ? NormalizedUnit(lc->units) : "";
    const bool metres = lunits == "m" || lunits == "meter" || lunits == "meters" ||
                        lunits == "metre" || lunits == "metres";
    if (v.shape[level.dim] != 1) {
      // Wind on several heights: the 10 m one, when the level axis is a height in metres.
      bool found = false;
      if (is_wind && metres && NormalizedUnit(TextAtt(ncid, lc->id, "positive")) != "down") {
        for (size_t i = 0; i < lv.size(); ++i) {
          if (std::fabs(lv[i] - 10.0) < 1e-6) {
            level.index = i;
            found = true;
            break;
          }
        }
      }
      if (!found) {
        return InvalidArgument(
            "variable %s in %s has a '%s' dimension of size %d; only a single level (size 1), "
            "or for wind a height axis in m holding 10 m, is supported, since which level is the "
            "surface is not guessed: extract it first (e.g. ncks -d %s,0)",
            v.name, path, name, v.shape[level.dim], name);
      }
      notes->push_back(absl::StrFormat("%s: level %d of %d of dimension '%s' (10 m) is used",
                                       v.name, level.index + 1, v.shape[level.dim], name));
    } else {
      const std::string value =
          lv.empty() ? std::string() : absl::StrFormat(" (%g %s)", lv[0], lc->units);
      notes->push_back(
          absl::StrFormat("%s: the single level of dimension '%s'%s is used", v.name, name, value));
    }
  }

  Component out;
  // Latitude and longitude.
  StatusOr<std::vector<double>> lat = ReadCoordinateValues(ncid, *yc, path);
  if (!lat.ok()) return lat.status();
  StatusOr<std::vector<double>> lon = ReadCoordinateValues(ncid, *xc, path);
  if (!lon.ok()) return lon.status();
  double lat0 = 0, dlat = 0, lon0 = 0, dlon = 0;
  if (Status s = RegularAxis(*lat, yc->type == NC_FLOAT, "latitude", v.name, path, &lat0, &dlat);
      !s.ok()) {
    return s;
  }
  if (Status s = RegularAxis(*lon, xc->type == NC_FLOAT, "longitude", v.name, path, &lon0, &dlon);
      !s.ok()) {
    return s;
  }
  if (dlon < 0) {
    return InvalidArgument(
        "variable %s in %s: longitudes decrease (%g to %g); only west-to-east columns are "
        "supported",
        v.name, path, lon->front(), lon->back());
  }
  const size_t nlat = lat->size(), nlon_file = lon->size();
  size_t nlon = nlon_file;
  if (double(nlon_file - 1) * dlon >= 360.0 - 1e-6 * 360.0) {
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
        v.name, lon->front(), lon->back(), nlon_file - nlon));
  }
  out.grid.lat0_deg = lat0;
  out.grid.dlat_deg = dlat;
  out.grid.nlat = static_cast<int>(nlat);
  out.grid.lon0_deg = lon0;
  out.grid.dlon_deg = dlon;
  out.grid.nlon = static_cast<int>(nlon);

  // Time.
  StatusOr<std::vector<double>> t = ReadCoordinateValues(ncid, *tc, path);
  if (!t.ok()) return t.status();
  const std::string twhere = absl::StrFormat("time coordinate %s of %s", tc->name, path);
  StatusOr<TimeAxisUnits> tu = ParseTimeUnits(tc->units, TextAtt(ncid, tc->id, "calendar"), twhere);
  if (!tu.ok()) return tu.status();
  if (t->empty()) return InvalidArgument("variable %s in %s has no time steps", v.name, path);
  for (size_t i = 0; i < t->size(); ++i) {
    const double hours = (tu->reference_epoch_seconds + (*t)[i] * tu->seconds_per_unit) / 3600.0;
    if (i > 0 && !(hours > out.times.back())) {
      return InvalidArgument("%s: times are not strictly increasing (step %d: %s after %s)", twhere,
                             i, FormatUtcHours(hours), FormatUtcHours(out.times.back()));
    }
    out.times.push_back(hours);
  }

  // Units.
  const std::optional<double> factor = UnitFactor(q, v.units);
  if (!factor) {
    if (v.units.empty()) {
      return InvalidArgument("variable %s in %s has no units attribute; accepted: %s", v.name, path,
                             AcceptedUnits(q));
    }
    return InvalidArgument("variable %s in %s has units '%s', which are not known; accepted: %s",
                           v.name, path, v.units, AcceptedUnits(q));
  }
  if (*factor != 1.0) {
    notes->push_back(absl::StrFormat("%s: converted from %s to %s", v.name, v.units,
                                     q == Quantity::kVelocity ? "m/s" : "core units"));
  }

  // Packing and missing values.
  if (!IsNumericType(v.type)) {
    return InvalidArgument("variable %s in %s is not numeric", v.name, path);
  }
  const int bits = v.type == NC_BYTE ? 8 : v.type == NC_SHORT ? 16 : v.type == NC_INT ? 32 : 0;
  const bool is_unsigned = bits > 0 && NormalizedUnit(TextAtt(ncid, v.id, "_Unsigned")) == "true";
  auto to_unsigned = [&](double r) { return is_unsigned && r < 0 ? r + std::ldexp(1.0, bits) : r; };
  const auto scale = NumAtt(ncid, v.id, "scale_factor");
  const auto offset = NumAtt(ncid, v.id, "add_offset");
  const bool packed = scale.has_value() || offset.has_value();
  const double sf = scale ? (*scale)[0] : 1.0, ao = offset ? (*offset)[0] : 0.0;
  std::vector<double> missing;
  if (auto fill = NumAtt(ncid, v.id, "_FillValue")) {
    missing.push_back(to_unsigned((*fill)[0]));
  } else {
    switch (v.type) {
      case NC_SHORT:
        missing.push_back(is_unsigned ? 32769.0 : -32767.0);
        break;
      case NC_INT:
        missing.push_back(is_unsigned ? 2147483649.0 : -2147483647.0);
        break;
      case NC_FLOAT:
        missing.push_back(double(NC_FILL_FLOAT));
        break;
      case NC_DOUBLE:
        missing.push_back(NC_FILL_DOUBLE);
        break;
      case NC_USHORT:
        missing.push_back(65535.0);
        break;
      case NC_UINT:
        missing.push_back(4294967295.0);
        break;
      default:
        break;  // bytes have no default fill; 64-bit fills are beyond double's precision
    }
  }
  if (auto mv = NumAtt(ncid, v.id, "missing_value")) {
    for (double m : *mv) missing.push_back(to_unsigned(m));
  }
  // valid_range / valid_min / valid_max: in packed units when of the variable's type (CF).
  double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
  bool range_unpacked = false;
  nc_type range_type = NC_NAT;
  if (auto vr = NumAtt(ncid, v.id, "valid_range", &range_type); vr && vr->size() == 2) {
    lo = to_unsigned((*vr)[0]);
    hi = to_unsigned((*vr)[1]);
    range_unpacked = packed && range_type != v.type;
  } else {
    if (auto vmin = NumAtt(ncid, v.id, "valid_min", &range_type)) {
      lo = to_unsigned((*vmin)[0]);
      range_unpacked = packed && range_type != v.type;
    }
    if (auto vmax = NumAtt(ncid, v.id, "valid_max", &range_type)) {
      hi = to_unsigned((*vmax)[0]);
      range_unpacked = packed && range_type != v.type;
    }
  }
  const bool single = v.type == NC_FLOAT;

  const size_t nt = out.times.size();
  if (double(nt) * double(nlat) * double(nlon) > double(kMaxValues)) {
    return InvalidArgument("variable %s in %s: %d x %d x %d values is too large", v.name, path, nt,
                           nlat, nlon);
  }
  out.values.resize(nt * nlat * nlon);
  std::vector<double> buf(nlat * nlon_file);
  size_t masked = 0;
  for (size_t ti = 0; ti < nt; ++ti) {
    size_t start[4] = {0, 0, 0, 0}, count[4] = {1, 1, 1, 1};
    start[time_dim] = ti;
    if (nd == 4) start[level.dim] = level.index;
    count[nd - 2] = nlat;
    count[nd - 1] = nlon_file;
    // With the member dimension put back in its place.
    size_t fstart[5] = {}, fcount[5] = {};
    for (size_t i = 0, j = 0; i < full.dims.size(); ++i) {
      if (int(i) == full.member_dim) {
        fstart[i] = member;
        fcount[i] = 1;
      } else {
        fstart[i] = start[j];
        fcount[i] = count[j];
        ++j;
      }
    }
    if (int s = nc_get_vara_double(ncid, v.id, fstart, fcount, buf.data()); s != NC_NOERR) {
      return InvalidArgument("cannot read variable %s (time step %d) from NetCDF file '%s': %s",
                             v.name, ti, path, nc_strerror(s));
    }
    float* dst = out.values.data() + ti * nlat * nlon;
    for (size_t r = 0; r < nlat; ++r) {
      for (size_t c = 0; c < nlon; ++c) {
        const double raw = to_unsigned(buf[r * nlon_file + c]);
        bool is_missing = !std::isfinite(raw);
        for (double m : missing) {
          if (single ? static_cast<float>(raw) == static_cast<float>(m) : raw == m) {
            is_missing = true;
          }
        }
        double x = packed ? raw * sf + ao : raw;
        const double checked = range_unpacked ? x : raw;
        if (checked < lo || checked > hi) is_missing = true;
        if (is_missing) {
          ++masked;
          dst[r * nlon + c] = std::numeric_limits<float>::quiet_NaN();
          continue;
        }
        if (*factor != 1.0) x *= *factor;
        if (q == Quantity::kDirection && (x < 0 || x > 360)) x = Wrap360(x);
        dst[r * nlon + c] = static_cast<float>(x);
      }
    }
  }
  if (masked > 0) {
    notes->push_back(
        absl::StrFormat("%s: %d of %d values missing (NaN)", v.name, masked, out.values.size()));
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

bool SameGrid(const LatLonGrid& a, const LatLonGrid& b) {
  return a.nlat == b.nlat && a.nlon == b.nlon && a.lat0_deg == b.lat0_deg &&
         a.dlat_deg == b.dlat_deg && a.lon0_deg == b.lon0_deg && a.dlon_deg == b.dlon_deg;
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
  if (Status s = Open(path, &file, &info); !s.ok()) return s;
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
  if (Status s = Open(path, &file, &info); !s.ok()) return s;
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
  if (Status s = Open(path, &file, &info); !s.ok()) return s;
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
    auto f = ReadField(ncid, info, "wind", *wu, Quantity::kVelocity, wv, Quantity::kVelocity,
                       member, &out.notes);
    if (!f.ok()) return f.status();
    out.fields.wind = std::move(*f);
  }
  if (hs) {
    auto f = ReadField(ncid, info, "wave", *hs, Quantity::kHeight, wd, Quantity::kDirection, member,
                       &out.notes);
    if (!f.ok()) return f.status();
    out.fields.waves = std::move(*f);
  }
  if (cu) {
    auto f = ReadField(ncid, info, "current", *cu, Quantity::kVelocity, cv, Quantity::kVelocity,
                       member, &out.notes);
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
