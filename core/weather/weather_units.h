// The units the weather file readers (GRIB: grib_reader.cc, NetCDF: netcdf_reader.cc) accept
// for their variables, and the factor that turns each into the core's unit. One table for both
// formats, so a file's unit is understood the same whichever format carries it.
#pragma once

#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include "core/common/status.h"

namespace wxroute {

// What a variable measures, for the units it may be given in.
enum class WeatherQuantity {
  kSpeed,      // wind and current components; core unit m/s
  kLength,     // wave height; core unit m
  kDirection,  // wave direction; core unit degrees
};

// `units` lower-cased, blanks (spaces, tabs) at the ends dropped and runs of them inside
// collapsed to one space: "  M  s-1 " becomes "m s-1". Units are compared in this form.
std::string NormalizedUnit(std::string_view units);

// Whether `s` is one of `options` (exactly; normalize first). For the tables of unit and
// coordinate names the readers keep.
bool OneOf(std::string_view s, std::initializer_list<const char*> options);

// The factor that turns a value in `units` into the core's unit for `quantity`, compared in
// NormalizedUnit form:
//   speed      m/s (m s-1, m s**-1, m s^-1, m.s-1, ms-1, meter/second, metres per second, ...)
//              1; knots (knot, kt, kts, kn) 1852/3600; km/h (km h-1, km h**-1, kph) 1/3.6;
//              cm/s (cm s-1, cm s**-1, centimetres per second, ...) 0.01
//   length     m (meter, metre, ...) 1; cm 0.01; ft (feet, foot) 0.3048
//   direction  degree(s), deg, degree_true, degree(s) true, deg true, the degree sign 1;
//              radian(s), rad 180/pi
// nullopt for any other unit. Pure.
std::optional<double> WeatherUnitFactor(WeatherQuantity quantity, std::string_view units);

// The units WeatherUnitFactor accepts for `quantity`, in short, for error messages.
const char* AcceptedWeatherUnits(WeatherQuantity quantity);

// WeatherUnitFactor, with InvalidArgument naming the unit and what is accepted when it is not
// known for that quantity (a speed unit given for a height, say). Pure.
StatusOr<double> WeatherUnitFactorOrError(WeatherQuantity quantity, std::string_view units);

}  // namespace wxroute
