// Weather whose last time step is kept beyond the end of the data, for routing on one analysis
// (or a short forecast) on purpose: `--hold-weather`, SolveOptions::hold_weather.
//
// Sampling a time after a field's last step gives that field's value at its last step (each
// field its own; see WeatherSource::SampleHeld); times before the first step still have no
// data. The wind's coverage becomes open-ended, so a departure or an arrival after the data's
// end is accepted. held_from_hours() is the wind's last step: the route is sailed on held
// weather from then on. Holds a reference to the wrapped source, which must outlive it.
#pragma once

#include <string>

#include "core/weather/weather.h"

namespace wxroute {

class HeldWeather final : public WeatherSource {
 public:
  explicit HeldWeather(const WeatherSource& base);

  bool Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
              FieldSelection fields, WeatherSample* out) const override {
    return base_.SampleHeld(lat_deg, lon_deg, t_hours, interp, fields, out);
  }
  bool SampleHeld(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                  FieldSelection fields, WeatherSample* out) const override {
    return base_.SampleHeld(lat_deg, lon_deg, t_hours, interp, fields, out);
  }
  // From the data's first step on, without end.
  TimeCoverage wind_time_coverage() const override;
  bool has_waves() const override { return base_.has_waves(); }
  bool has_currents() const override { return base_.has_currents(); }
  std::string Describe() const override { return description_; }

  // The wrapped source's wind coverage end: weather after it is held (+inf when the source
  // never ends, e.g. uniform weather).
  double held_from_hours() const { return held_from_hours_; }

 private:
  const WeatherSource& base_;
  double held_from_hours_;
  std::string description_;
};

// Hours of a voyage from `departure_hours` to `arrival_hours` that fall after `held_from_hours`
// (0 when the voyage ends before it, or when either time is not finite).
double HeldHours(double departure_hours, double arrival_hours, double held_from_hours);

}  // namespace wxroute
