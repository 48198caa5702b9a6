#include "core/weather/open_weather.h"

#include "core/weather/dataset.h"
#include "core/weather/weather_spec.h"

namespace wxroute {

StatusOr<std::shared_ptr<const WeatherSource>> OpenWeather(const std::string& text,
                                                           const std::string& data_dir,
                                                           const BoundingBox& region,
                                                           double departure_hours) {
  if (IsGeneratedWeatherSpec(text)) return MakeWeatherFromSpec(text, region, departure_hours);
  auto dataset = LoadDataset(text, data_dir);
  if (!dataset.ok()) return dataset.status();
  return std::shared_ptr<const WeatherSource>((*dataset)->weather());
}

}  // namespace wxroute
