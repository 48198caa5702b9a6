// Weather named by a short text, as the CLI takes it:
//   uniform:tws=KN,twd=DEG[,hs=M][,cu=KN,cv=KN]   the same everywhere and always; twd is the
//       direction the wind blows from; cu/cv the current in knots towards east and north
//   synthetic:seed=N[,step=H][,res=DEG][,days=D][,waves=0|1][,currents=0|1]
//       trade winds with travelling disturbances (core/weather/synthetic_weather.h) over the
//       route's region, from 6 h before the departure for D days (default 45) at H-hour steps
//       (default 6) on a RES-degree grid (default 0.5)
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "core/common/status.h"
#include "core/grid/route_grid.h"
#include "core/weather/weather.h"

namespace wxroute {

// The weather a generated spec (above) names, placed over `region` from `departure_hours`.
// To open any weather text, a dataset included, see OpenWeather (core/weather/open_weather.h).
StatusOr<std::shared_ptr<const WeatherSource>> MakeWeatherFromSpec(std::string_view spec,
                                                                   const BoundingBox& region,
                                                                   double departure_hours);

// True for the `uniform:` and `synthetic:` forms; anything else names a dataset.
bool IsGeneratedWeatherSpec(std::string_view spec);

}  // namespace wxroute
