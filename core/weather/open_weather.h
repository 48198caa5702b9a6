// The weather a CLI-style text names, whichever kind it is: a generated spec (`uniform:` or
// `synthetic:`, core/weather/weather_spec.h) or a dataset (an id in the data directory, a
// manifest, or weather files: LoadDataset in core/weather/dataset.h).
#pragma once

#include <memory>
#include <string>

#include "core/common/status.h"
#include "core/grid/route_grid.h"
#include "core/weather/weather.h"

namespace wxroute {

// A generated spec is made over `region` from `departure_hours` (MakeWeatherFromSpec); anything
// else is loaded as a dataset from `data_dir` (LoadDataset). Their errors as they give them.
StatusOr<std::shared_ptr<const WeatherSource>> OpenWeather(const std::string& text,
                                                           const std::string& data_dir,
                                                           const BoundingBox& region,
                                                           double departure_hours);

}  // namespace wxroute
