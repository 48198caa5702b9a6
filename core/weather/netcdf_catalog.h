// The catalogue of a NetCDF file as the reader sees it (internal to the NetCDF reader: included
// by netcdf_reader.cc and netcdf_catalog.cc only): every variable of the root group with its
// dimensions and attributes, the role each data variable is given (CF standard_name first,
// then a table of known model names; see netcdf_reader.h) and its ensemble member dimension.
// Every function here calls netCDF-C: the caller holds NetcdfMutex().
#pragma once

#include <netcdf.h>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace wxroute::netcdf_internal {

// An open netCDF-C file id, closed when destroyed.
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

// A text attribute ("" when absent or not text; the first string of an NC_STRING one).
std::string TextAtt(int ncid, int varid, const char* name);

inline bool IsNumericType(nc_type t) { return t >= NC_BYTE && t <= NC_UINT64 && t != NC_CHAR; }

// A numeric attribute as doubles; nullopt when absent or not numeric. *type_out, when given,
// receives its type.
std::optional<std::vector<double>> NumAtt(int ncid, int varid, const char* name,
                                          nc_type* type_out = nullptr);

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

// "name(dim1, dim2, ...)".
std::string Describe(const VarInfo& v);

// The 1-D coordinate variable of dimension `dim_name`; nullptr when it has none.
const VarInfo* FindCoordinate(const FileInfo& info, const std::string& dim_name);

// Opens `path` (checked first: CheckNetcdfFileBeforeOpen) into `file` and lists its variables
// into `info`, each data variable with its role and member dimension. NotFound when the file
// does not exist; InvalidArgument naming the file when it cannot be opened or listed.
Status OpenCatalog(const std::string& path, NcFile* file, FileInfo* info);

}  // namespace wxroute::netcdf_internal
