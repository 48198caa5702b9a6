// Sets an optional proto field only for a finite value: NaN and infinities have no JSON form
// and mean "absent" in the core's results.
#pragma once

#include <cmath>

namespace wxroute::api {

template <typename Setter>
void SetIfFinite(double v, Setter set) {
  if (std::isfinite(v)) set(v);
}

}  // namespace wxroute::api
