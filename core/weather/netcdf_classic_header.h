// The NetCDF file before netCDF-C opens it: that it exists, is a file and is not empty, and for
// NetCDF-3 (classic, 64-bit offset, CDF5) that its header is well formed and the file is as long
// as the header says. netCDF-C reads the missing tail of a truncated classic file as zeros
// without complaint, and older versions abort on some corrupt headers; NetCDF-4 (HDF5) files
// are left to the library. Plain C++ (netcdf.h for its type codes only), no netCDF-C calls:
// needs no NetcdfMutex().
#pragma once

#include <cstdint>
#include <string>

#include "core/common/status.h"

namespace wxroute {

// What a file's first bytes say it is.
enum class NetcdfContainer {
  kClassic,  // "CDF" and version 1, 2 or 5, checked as above
  kHdf5,     // the HDF5 signature (NetCDF-4)
  kUnknown,  // neither: netCDF-C decides
};

// Checks `path` as above. NotFound when it does not exist; InvalidArgument naming the file for a
// directory, an empty file, a corrupt or truncated classic header and a classic file shorter
// than its data.
StatusOr<NetcdfContainer> CheckNetcdfFileBeforeOpen(const std::string& path);

namespace netcdf_internal {

struct ClassicHeaderCheck {
  bool incomplete = false;  // the buffer ended inside the header: read more and try again
  std::string error;        // the header is malformed
  uint64_t data_end = 0;    // bytes the variables need (0 when the record count is "streaming")
};

// Walks a NetCDF-3 (CDF-1, CDF-2, CDF-5) header at the start of `buf` (at least 4 bytes: "CDF"
// and the version) as laid out in the format specification and computes where the last
// variable's data ends. Pure.
ClassicHeaderCheck CheckClassicHeader(const std::string& buf);

}  // namespace netcdf_internal
}  // namespace wxroute
