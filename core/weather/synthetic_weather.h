// Deterministic synthetic weather for tests, demos and benchmarks.
//
// "Trade winds with travelling disturbances": a south-easterly trade wind whose speed and
// direction vary slowly with latitude and time, plus seeded vortices (radius a few degrees,
// lifetime a few days) drifting westwards; wind-sea plus swell waves from the wind; and a weak
// westward current. Smooth in space and time, so grid convergence can be studied on it.
// The same spec gives bit-identical fields on every platform (std::mt19937_64 with a fixed
// mapping to doubles; no implementation-defined distributions).
#pragma once

#include <cstdint>
#include <memory>

#include "core/common/status.h"
#include "core/grid/route_grid.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/weather_fields.h"

namespace wxroute {

struct SyntheticWeatherSpec {
  uint64_t seed = 1;
  BoundingBox region;  // unwrapped longitudes allowed (lon_max_deg > 180 across the antimeridian)
  double begin_hours = 0;  // epoch hours
  double end_hours = 0;
  double step_hours = 6;
  double resolution_deg = 0.5;
  bool waves = true;
  bool currents = true;
};

// Validates the spec (a region of positive size within +-90 latitude, end after begin, steps and
// resolution > 0, at most 2e9 values) and generates the fields (waves as Hs and direction).
StatusOr<WeatherFields> MakeSyntheticFields(const SyntheticWeatherSpec& spec);

// The same fields behind the WeatherSource interface.
StatusOr<std::shared_ptr<const GriddedWeather>> MakeSyntheticWeather(
    const SyntheticWeatherSpec& spec);

// One line describing the spec ("synthetic trade winds, seed 7, 0.50 deg, 6 h steps").
std::string DescribeSyntheticSpec(const SyntheticWeatherSpec& spec);

// The region a route needs: its grid's bounding box widened by `margin_deg` on every side.
BoundingBox PadBox(const BoundingBox& box, double margin_deg);

}  // namespace wxroute
