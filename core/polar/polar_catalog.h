// Polars by id: the ones shipped in <data dir>/polars/ (boeck-v2, tongiaki, first40-orgi,
// first40-farr, and any <id>.csv a user drops there), or a file path.
#pragma once

#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/polar/polar.h"

namespace wxroute {

struct PolarEntry {
  std::string id;
  std::string path;
};

// The polars in <data_dir>/polars, sorted by id.
std::vector<PolarEntry> ListPolars(const std::string& data_dir);

// An id (letters, digits, '-', '_', '.', no '/') names <data_dir>/polars/<id>.csv; anything with
// a '/' or an existing file is read as a path. An unknown id is NotFound listing the known ones.
StatusOr<Polar> LoadPolar(const std::string& id_or_path, const std::string& data_dir);

}  // namespace wxroute
