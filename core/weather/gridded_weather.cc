#include "core/weather/gridded_weather.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "core/common/units.h"

namespace wxroute {

void WindComponentsFromSpeedDirection(double speed_kn, double from_deg, double* u_mps,
                                      double* v_mps) {
  const double speed_mps = speed_kn / kKnotsPerMps;
  // Blowing from `from_deg` means moving towards from_deg + 180.
  *u_mps = -speed_mps * std::sin(DegToRad(from_deg));
  *v_mps = -speed_mps * std::cos(DegToRad(from_deg));
}

double FromDirectionDeg(double u, double v) { return Wrap360(RadToDeg(std::atan2(-u, -v))); }
double TowardsDirectionDeg(double u, double v) { return Wrap360(RadToDeg(std::atan2(u, v))); }

StatusOr<GriddedWeather> GriddedWeather::Create(std::string description, GriddedField wind,
                                                std::optional<GriddedField> waves,
                                                std::optional<GriddedField> currents) {
  if (wind.components() != 2) {
    return InvalidArgument("wind field '%s' has %d components; it needs u and v", wind.name(),
                           wind.components());
  }
  if (currents && currents->components() != 2) {
    return InvalidArgument("current field '%s' has %d components; it needs u and v",
                           currents->name(), currents->components());
  }
  GriddedWeather w;
  w.description_ = std::move(description);
  w.wind_ = std::move(wind);
  w.currents_ = std::move(currents);
  if (waves) {
    const int nc = waves->components();
    if (nc != 1 && nc != 2) {
      return InvalidArgument(
          "wave field '%s' has %d components; it needs Hs and optionally the "
          "direction",
          waves->name(), nc);
    }
    const LatLonGrid& g = waves->grid();
    const size_t plane = size_t(g.nlat) * g.nlon;
    const size_t steps = waves->times_hours().size();
    std::vector<float> packed(steps * 3 * plane);
    for (size_t t = 0; t < steps; ++t) {
      for (int r = 0; r < g.nlat; ++r) {
        for (int c = 0; c < g.nlon; ++c) {
          const size_t cell = size_t(r) * g.nlon + c;
          const float hs = waves->value(t, 0, r, c);
          const float dir = nc == 2 ? waves->value(t, 1, r, c) : std::nanf("");
          // A missing direction must not mask Hs: it is stored as a zero vector.
          float s = 0, co = 0;
          if (std::isnan(hs)) {
            s = co = std::nanf("");
          } else if (!std::isnan(dir)) {
            s = static_cast<float>(std::sin(DegToRad(double(dir))));
            co = static_cast<float>(std::cos(DegToRad(double(dir))));
          }
          packed[(t * 3 + 0) * plane + cell] = hs;
          packed[(t * 3 + 1) * plane + cell] = s;
          packed[(t * 3 + 2) * plane + cell] = co;
        }
      }
    }
    auto f = GriddedField::Create(waves->name(), g, waves->times_hours(), 3, std::move(packed));
    if (!f.ok()) return f.status();
    w.waves_ = std::move(*f);
  }
  w.waves_on_wind_axes_ = w.waves_ && w.waves_->SameAxes(*w.wind_);
  w.currents_on_wind_axes_ = w.currents_ && w.currents_->SameAxes(*w.wind_);
  return w;
}

StatusOr<GriddedWeather> GriddedWeather::Create(std::string description, WeatherFields fields) {
  if (!fields.wind) {
    return InvalidArgument("weather '%s' has no wind field (10 m u and v); wind is required",
                           description);
  }
  return Create(std::move(description), std::move(*fields.wind), std::move(fields.waves),
                std::move(fields.currents));
}

bool GriddedWeather::Sample(double lat_deg, double lon_deg, double t_hours,
                            TimeInterpolation interp, FieldSelection fields,
                            WeatherSample* out) const {
  return SampleAt(lat_deg, lon_deg, t_hours, false, interp, fields, out);
}

bool GriddedWeather::SampleHeld(double lat_deg, double lon_deg, double t_hours,
                                TimeInterpolation interp, FieldSelection fields,
                                WeatherSample* out) const {
  return SampleAt(lat_deg, lon_deg, t_hours, true, interp, fields, out);
}

bool GriddedWeather::SampleAt(double lat_deg, double lon_deg, double t_hours, bool hold,
                              TimeInterpolation interp, FieldSelection fields,
                              WeatherSample* out) const {
  // Held: a time after a field's last step is that step's time (the same for fields on the
  // wind's axes).
  auto at = [&](const GriddedField& f) {
    return hold ? std::min(t_hours, f.times_hours().back()) : t_hours;
  };
  FieldPoint wind_point, other;
  double v[3];
  if (!wind_->Find(lat_deg, lon_deg, at(*wind_), interp, &wind_point) ||
      !wind_->SampleAt(wind_point, 0, 2, v)) {
    return false;
  }
  out->wind_u_mps = v[0];
  out->wind_v_mps = v[1];
  out->has_waves = false;
  out->has_current = false;
  if (fields.waves && waves_) {
    const FieldPoint* p = &wind_point;
    if (!waves_on_wind_axes_) {
      if (!waves_->Find(lat_deg, lon_deg, at(*waves_), interp, &other)) return false;
      p = &other;
    }
    // Hs alone when the direction is not asked for: its (sin, cos) are missing exactly where Hs
    // is (Create), so the answer's availability is the same.
    if (!waves_->SampleAt(*p, 0, fields.wave_direction ? 3 : 1, v)) return false;
    out->has_waves = true;
    out->hs_m = std::max(0.0, v[0]);
    out->wave_from_deg = !fields.wave_direction || (v[1] == 0 && v[2] == 0)
                             ? std::nan("")
                             : Wrap360(RadToDeg(std::atan2(v[1], v[2])));
  }
  if (fields.currents && currents_) {
    const FieldPoint* p = &wind_point;
    if (!currents_on_wind_axes_) {
      if (!currents_->Find(lat_deg, lon_deg, at(*currents_), interp, &other)) return false;
      p = &other;
    }
    if (!currents_->SampleAt(*p, 0, 2, v)) return false;
    out->has_current = true;
    out->current_u_mps = v[0];
    out->current_v_mps = v[1];
  }
  return true;
}

UniformWeather::UniformWeather(double tws_kn, double wind_from_deg, std::optional<double> hs_m,
                               double current_u_mps, double current_v_mps)
    : hs_m_(hs_m),
      wave_from_deg_(Wrap360(wind_from_deg)),
      current_u_mps_(current_u_mps),
      current_v_mps_(current_v_mps) {
  WindComponentsFromSpeedDirection(tws_kn, wind_from_deg, &wind_u_mps_, &wind_v_mps_);
  description_ = absl::StrFormat("uniform wind %.2f kn from %.1f deg", tws_kn, wind_from_deg);
  if (hs_m_) description_ += absl::StrFormat(", Hs %.2f m", *hs_m_);
  if (has_currents()) {
    description_ += absl::StrFormat(", current %.2f kn towards %.1f deg",
                                    std::hypot(current_u_mps, current_v_mps) * kKnotsPerMps,
                                    TowardsDirectionDeg(current_u_mps, current_v_mps));
  }
}

bool UniformWeather::Sample(double, double, double t_hours, TimeInterpolation,
                            FieldSelection fields, WeatherSample* out) const {
  if (!std::isfinite(t_hours)) return false;
  out->wind_u_mps = wind_u_mps_;
  out->wind_v_mps = wind_v_mps_;
  out->has_waves = fields.waves && hs_m_.has_value();
  out->hs_m = out->has_waves ? *hs_m_ : 0;
  out->wave_from_deg = fields.wave_direction ? wave_from_deg_ : std::nan("");
  out->has_current = fields.currents && has_currents();
  out->current_u_mps = out->has_current ? current_u_mps_ : 0;
  out->current_v_mps = out->has_current ? current_v_mps_ : 0;
  return true;
}

}  // namespace wxroute
