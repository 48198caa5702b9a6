#include "core/common/data_dir.h"

#include <cstdlib>

namespace wxroute {

std::string DefaultDataDir() {
  if (const char* env = std::getenv("WXROUTE_DATA_DIR"); env != nullptr && env[0] != '\0') {
    return env;
  }
  return WXROUTE_BUILT_IN_DATA_DIR;
}

}  // namespace wxroute
