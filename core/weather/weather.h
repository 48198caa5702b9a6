// Time-varying weather on regular latitude/longitude grids (docs/paper-method.md §3 item 2).
//
// A WeatherSource offers wind, waves and currents, each optional and each with its own grid and
// time axis. Vectors are u/v components in m/s towards east and north (wind and current alike)
// and are interpolated by component. Outside a field's space or time coverage, or where a grid
// value is missing (masked), there is no data: the sample fails. The last time step is never
// reused beyond the end of the axis, except on request: SampleHeld, and the HeldWeather wrapper
// (core/weather/held_weather.h) that a solve with SolveOptions::hold_weather routes on.
//
// Implementations are immutable after construction and safe to share between threads.
#pragma once

#include <limits>
#include <string>

namespace wxroute {

enum class TimeInterpolation {
  kLinear,   // linear between the two neighbouring steps (default)
  kNearest,  // nearest step (the paper's choice); ties take the earlier step
};

// Which fields a solve uses; a field the source lacks is simply absent.
struct FieldSelection {
  bool waves = true;
  bool currents = true;
  // The waves' direction (WeatherSample::wave_from_deg); false leaves it NaN (no arc cost reads
  // it, and it costs an atan2 per sample).
  bool wave_direction = true;
};

struct WeatherSample {
  double wind_u_mps = 0, wind_v_mps = 0;  // towards east, towards north
  bool has_waves = false;
  double hs_m = 0;
  double wave_from_deg = std::numeric_limits<double>::quiet_NaN();  // NaN: none, or not asked
  bool has_current = false;
  double current_u_mps = 0, current_v_mps = 0;  // towards east, towards north
};

// Interval of times (epoch hours) covered by the wind field, the one field every solve needs.
struct TimeCoverage {
  double begin_hours = -std::numeric_limits<double>::infinity();
  double end_hours = std::numeric_limits<double>::infinity();
  bool Contains(double t) const { return t >= begin_hours && t <= end_hours; }
};

class WeatherSource {
 public:
  virtual ~WeatherSource() = default;

  // Samples the wind and every selected field the source has at (lat, lon) and time t (epoch
  // hours). Returns false (no data) when any of them has no value there; `out` is then
  // unspecified. Longitude in any convention.
  virtual bool Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                      FieldSelection fields, WeatherSample* out) const = 0;

  // As Sample, but a time after a field's last step takes that field's last step (each field
  // its own: wind, waves and currents may end at different times). Times before a field's first
  // step still have no data. This default holds at the end of the wind's coverage.
  virtual bool SampleHeld(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                          FieldSelection fields, WeatherSample* out) const {
    const double end = wind_time_coverage().end_hours;
    return Sample(lat_deg, lon_deg, t_hours > end ? end : t_hours, interp, fields, out);
  }

  virtual TimeCoverage wind_time_coverage() const = 0;
  virtual bool has_waves() const = 0;
  virtual bool has_currents() const = 0;
  // One line for people and logs, e.g. "synthetic trade winds seed 7, 0.5 deg, 6 h steps".
  virtual std::string Describe() const = 0;
};

}  // namespace wxroute
