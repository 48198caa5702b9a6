#include "core/weather/held_weather.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/common/time_utc.h"

namespace wxroute {

HeldWeather::HeldWeather(const WeatherSource& base)
    : base_(base), held_from_hours_(base.wind_time_coverage().end_hours) {
  description_ = base.Describe();
  if (std::isfinite(held_from_hours_)) {
    description_ += ", last step held after " + FormatUtcHours(held_from_hours_);
  }
}

TimeCoverage HeldWeather::wind_time_coverage() const {
  return {base_.wind_time_coverage().begin_hours, std::numeric_limits<double>::infinity()};
}

double HeldHours(double departure_hours, double arrival_hours, double held_from_hours) {
  if (!std::isfinite(departure_hours) || !std::isfinite(arrival_hours) ||
      !std::isfinite(held_from_hours)) {
    return 0;
  }
  return std::max(0.0, arrival_hours - std::max(departure_hours, held_from_hours));
}

}  // namespace wxroute
