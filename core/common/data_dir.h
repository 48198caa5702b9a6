// Where the embedded default data (polars, weather datasets) lives.
#pragma once

#include <string>

namespace wxroute {

// The data directory: the environment variable WXROUTE_DATA_DIR if set, otherwise the `data/`
// folder of the source tree this binary was built from (compiled in).
std::string DefaultDataDir();

}  // namespace wxroute
