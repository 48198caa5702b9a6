// Owning pointers for ecCodes handles and the C files ecCodes reads from, for the GRIB reader
// (grib_reader.cc) and the load benchmark's GRIB generator (bench/gfs_subset.cc). Include it
// only where ecCodes itself is used (its header is needed; the core links it privately).
#pragma once

#include <eccodes.h>

#include <cstdio>
#include <memory>

namespace wxroute {

struct EccodesHandleDeleter {
  void operator()(codes_handle* h) const { codes_handle_delete(h); }
};
// A GRIB message handle, deleted with codes_handle_delete.
using EccodesHandle = std::unique_ptr<codes_handle, EccodesHandleDeleter>;

struct CFileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
// A C file, closed with fclose.
using CFile = std::unique_ptr<std::FILE, CFileCloser>;

}  // namespace wxroute
