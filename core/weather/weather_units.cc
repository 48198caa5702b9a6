#include "core/weather/weather_units.h"

#include <initializer_list>

#include "absl/strings/ascii.h"
#include "absl/strings/str_split.h"
#include "core/common/units.h"

namespace wxroute {
namespace {

const char* QuantityName(WeatherQuantity q) {
  switch (q) {
    case WeatherQuantity::kSpeed:
      return "speed";
    case WeatherQuantity::kLength:
      return "length";
    case WeatherQuantity::kDirection:
      return "direction";
  }
  return "quantity";
}

}  // namespace

bool OneOf(std::string_view s, std::initializer_list<const char*> options) {
  for (const char* o : options) {
    if (s == o) return true;
  }
  return false;
}

std::string NormalizedUnit(std::string_view units) {
  std::string out;
  for (absl::string_view part : absl::StrSplit(absl::AsciiStrToLower(std::string(units)),
                                               absl::ByAnyChar(" \t"), absl::SkipEmpty())) {
    if (!out.empty()) out += ' ';
    out.append(part.data(), part.size());
  }
  return out;
}

std::optional<double> WeatherUnitFactor(WeatherQuantity quantity, std::string_view units) {
  const std::string u = NormalizedUnit(units);
  switch (quantity) {
    case WeatherQuantity::kSpeed:
      if (OneOf(u, {"m s-1",
                    "m/s",
                    "m s**-1",
                    "m s**(-1)",
                    "m s^-1",
                    "m.s-1",
                    "m.s**-1",
                    "ms-1",
                    "m sec-1",
                    "m/sec",
                    "meter/sec",
                    "meters/sec",
                    "metre/sec",
                    "metres/sec",
                    "meter second-1",
                    "meters second-1",
                    "metre second-1",
                    "metres second-1",
                    "meter/second",
                    "meters/second",
                    "metre/second",
                    "metres/second",
                    "meters per second",
                    "metres per second"})) {
        return 1.0;
      }
      if (OneOf(u, {"knots", "knot", "kt", "kts", "kn"})) return 1.0 / kKnotsPerMps;
      if (OneOf(u, {"km h**-1", "km/h", "km h-1", "kph"})) return 1.0 / 3.6;
      if (OneOf(u, {"cm s-1", "cm/s", "cm s**-1", "cm s^-1", "cm.s-1", "cm sec-1", "cm/sec",
                    "centimeter/second", "centimeters/second", "centimetre/second",
                    "centimetres/second", "centimeters per second", "centimetres per second"})) {
        return 0.01;
      }
      return std::nullopt;
    case WeatherQuantity::kLength:
      if (OneOf(u, {"m", "meter", "meters", "metre", "metres"})) return 1.0;
      if (OneOf(u, {"cm"})) return 0.01;
      if (OneOf(u, {"ft", "feet", "foot"})) return 0.3048;
      return std::nullopt;
    case WeatherQuantity::kDirection:
      if (OneOf(u, {"degree", "degrees", "deg", "degree_true", "degrees_true", "degree true",
                    "degrees true", "deg true", "\xc2\xb0"})) {
        return 1.0;
      }
      if (OneOf(u, {"radian", "radians", "rad"})) return kDegPerRad;
      return std::nullopt;
  }
  return std::nullopt;
}

const char* AcceptedWeatherUnits(WeatherQuantity quantity) {
  switch (quantity) {
    case WeatherQuantity::kSpeed:
      return "m s-1 (m/s, m s**-1, ...), knots, km/h, cm s-1 (cm/s)";
    case WeatherQuantity::kLength:
      return "m (meter, metre), cm, ft";
    case WeatherQuantity::kDirection:
      return "degree, degrees, degree_true (Degree true), radians";
  }
  return "";
}

StatusOr<double> WeatherUnitFactorOrError(WeatherQuantity quantity, std::string_view units) {
  if (std::optional<double> f = WeatherUnitFactor(quantity, units)) return *f;
  return InvalidArgument("unit '%s' is not a %s the readers know; accepted: %s", std::string(units),
                         QuantityName(quantity), AcceptedWeatherUnits(quantity));
}

}  // namespace wxroute
