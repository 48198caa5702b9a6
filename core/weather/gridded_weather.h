// Weather made of gridded fields held in memory: wind (required), waves and currents
// (optional), each on its own grid and time axis.
#pragma once

#include <optional>
#include <string>

#include "core/common/status.h"
#include "core/weather/gridded_field.h"
#include "core/weather/weather.h"
#include "core/weather/weather_fields.h"

namespace wxroute {

class GriddedWeather final : public WeatherSource {
 public:
  // wind: 2 components (u, v) in m/s. waves: 2 components (Hs m, direction "from" deg) or 1
  // (Hs only). currents: 2 components (u, v) in m/s towards east/north.
  static StatusOr<GriddedWeather> Create(std::string description, GriddedField wind,
                                         std::optional<GriddedField> waves,
                                         std::optional<GriddedField> currents);
  // The same from a WeatherFields; the wind is required.
  static StatusOr<GriddedWeather> Create(std::string description, WeatherFields fields);

  bool Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
              FieldSelection fields, WeatherSample* out) const override;
  // Each field held at its own last step.
  bool SampleHeld(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                  FieldSelection fields, WeatherSample* out) const override;
  TimeCoverage wind_time_coverage() const override { return wind_->time_coverage(); }
  bool has_waves() const override { return waves_.has_value(); }
  bool has_currents() const override { return currents_.has_value(); }
  std::string Describe() const override { return description_; }

  const GriddedField& wind() const { return *wind_; }

 private:
  GriddedWeather() = default;
  bool SampleAt(double lat_deg, double lon_deg, double t_hours, bool hold, TimeInterpolation interp,
                FieldSelection fields, WeatherSample* out) const;
  std::string description_;
  std::optional<GriddedField> wind_;
  // Waves are stored as (Hs, sin(from), cos(from)) so the direction interpolates by component.
  std::optional<GriddedField> waves_;
  std::optional<GriddedField> currents_;
  // Waves / currents on the wind's grid and time axis: a sample locates the point once.
  bool waves_on_wind_axes_ = false;
  bool currents_on_wind_axes_ = false;
};

// The same wind, waves and current everywhere and at every time (for tests and the CLI's
// `uniform:` weather).
class UniformWeather final : public WeatherSource {
 public:
  // wind_from_deg: meteorological (from). current_u/v: m/s towards east/north.
  UniformWeather(double tws_kn, double wind_from_deg, std::optional<double> hs_m,
                 double current_u_mps, double current_v_mps);

  bool Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
              FieldSelection fields, WeatherSample* out) const override;
  TimeCoverage wind_time_coverage() const override { return {}; }
  bool has_waves() const override { return hs_m_.has_value(); }
  bool has_currents() const override { return current_u_mps_ != 0 || current_v_mps_ != 0; }
  std::string Describe() const override { return description_; }

 private:
  double wind_u_mps_, wind_v_mps_;
  std::optional<double> hs_m_;
  double wave_from_deg_;
  double current_u_mps_, current_v_mps_;
  std::string description_;
};

// Wind u/v (m/s, towards) from speed (kn) and meteorological "from" direction (deg), and back.
void WindComponentsFromSpeedDirection(double speed_kn, double from_deg, double* u_mps,
                                      double* v_mps);
// Direction (deg, 0-360) that a u/v vector comes from.
double FromDirectionDeg(double u, double v);
// Direction (deg, 0-360) that a u/v vector points towards.
double TowardsDirectionDeg(double u, double v);

}  // namespace wxroute
