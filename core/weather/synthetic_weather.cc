#include "core/weather/synthetic_weather.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "absl/strings/str_format.h"
#include "core/common/units.h"

namespace wxroute {
namespace {

// A travelling disturbance: a vortex moving along a straight track, alive around t_peak.
struct Vortex {
  double lat0, lon0;  // position at t_peak
  double dlat_per_h, dlon_per_h;
  double t_peak_hours;
  double lifetime_hours;  // e-folding half-life of the envelope
  double radius_deg;
  double peak_mps;  // peak tangential wind
  double sense;     // +1 counter-clockwise, -1 clockwise (seen from above)
};

class Uniform01 {
 public:
  explicit Uniform01(uint64_t seed) : rng_(seed) {}
  double operator()() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  double In(double lo, double hi) { return lo + (hi - lo) * (*this)(); }

 private:
  std::mt19937_64 rng_;
};

constexpr double kTwoPi = 2 * kPi;

Status CheckSpec(const SyntheticWeatherSpec& spec) {
  const BoundingBox& r = spec.region;
  if (!(r.lat_max_deg > r.lat_min_deg) || r.lat_min_deg < -90 || r.lat_max_deg > 90 ||
      !(r.lon_max_deg > r.lon_min_deg) || !std::isfinite(r.lon_min_deg) ||
      !std::isfinite(r.lon_max_deg)) {
    return InvalidArgument(
        "synthetic weather: region lat %g..%g lon %g..%g is empty or outside "
        "[-90, 90] latitude",
        r.lat_min_deg, r.lat_max_deg, r.lon_min_deg, r.lon_max_deg);
  }
  if (!(spec.step_hours > 0) || !(spec.resolution_deg > 0) || !std::isfinite(spec.begin_hours) ||
      !(spec.end_hours > spec.begin_hours)) {
    return InvalidArgument(
        "synthetic weather: needs step > 0 h, resolution > 0 deg and an end "
        "after the beginning");
  }
  return absl::OkStatus();
}

// The region's grid at the spec's resolution (rows clipped at 90 degrees, columns at one turn).
LatLonGrid SyntheticGrid(const SyntheticWeatherSpec& spec) {
  const BoundingBox& r = spec.region;
  LatLonGrid g;
  g.lat0_deg = r.lat_min_deg;
  g.dlat_deg = spec.resolution_deg;
  g.nlat = static_cast<int>(std::ceil((r.lat_max_deg - r.lat_min_deg) / spec.resolution_deg)) + 1;
  if (g.lat0_deg + g.dlat_deg * (g.nlat - 1) > 90) g.dlat_deg = (90 - g.lat0_deg) / (g.nlat - 1);
  g.lon0_deg = r.lon_min_deg;
  g.dlon_deg = spec.resolution_deg;
  g.nlon = static_cast<int>(std::ceil((r.lon_max_deg - r.lon_min_deg) / spec.resolution_deg)) + 1;
  if (g.nlon * g.dlon_deg >= 360.0) {
    g.nlon = static_cast<int>(std::round(360.0 / spec.resolution_deg));
    g.dlon_deg = 360.0 / g.nlon;
  }
  return g;
}

// What the seed draws: the phases of the slow trade-wind variations and of the current
// pattern, the trade wind's mean direction, and the disturbances.
struct Pattern {
  double ph_dir, ph_speed, ph_lat, ph_swell, ph_cu, ph_cv;
  double trade_from;
  std::vector<Vortex> vortices;
};

Pattern DrawPattern(const SyntheticWeatherSpec& spec) {
  const BoundingBox& r = spec.region;
  Uniform01 u(spec.seed);
  Pattern p;
  p.ph_dir = u.In(0, kTwoPi);
  p.ph_speed = u.In(0, kTwoPi);
  p.ph_lat = u.In(0, kTwoPi);
  p.ph_swell = u.In(0, kTwoPi);
  p.ph_cu = u.In(0, kTwoPi);
  p.ph_cv = u.In(0, kTwoPi);
  p.trade_from = u.In(95, 125);
  // One disturbance per 60 h on average, drawn over the period widened by ten days.
  const double t_lo = spec.begin_hours - 240, t_hi = spec.end_hours + 240;
  const int vortex_count = static_cast<int>(std::ceil((t_hi - t_lo) / 60.0));
  p.vortices.reserve(vortex_count);
  const double lat_span = r.lat_max_deg - r.lat_min_deg, lon_span = r.lon_max_deg - r.lon_min_deg;
  for (int i = 0; i < vortex_count; ++i) {
    Vortex v;
    v.t_peak_hours = u.In(t_lo, t_hi);
    v.lat0 = r.lat_min_deg + u.In(-0.1, 1.1) * lat_span;
    v.lon0 = r.lon_min_deg + u.In(-0.1, 1.1) * lon_span;
    v.dlon_per_h = -u.In(1.0, 3.0) / 24.0;  // westwards, 1-3 degrees a day
    v.dlat_per_h = u.In(-1.0, 1.0) / 24.0;
    v.lifetime_hours = u.In(48, 120);
    v.radius_deg = u.In(4.0, 9.0);
    v.peak_mps = u.In(2.0, 5.5);
    v.sense = u() < 0.7 ? -1.0 : 1.0;  // mostly clockwise: southern-hemisphere cyclonic
    p.vortices.push_back(v);
  }
  return p;
}

// The wind of the disturbances `active` at (lat, lon) at time t, added to *wu, *wv.
void AddVortexWind(const std::vector<const Vortex*>& active, double t, double lat, double lon,
                   double* wu, double* wv) {
  for (const Vortex* v : active) {
    const double dt = t - v->t_peak_hours;
    const double clat = v->lat0 + v->dlat_per_h * dt;
    const double clon = v->lon0 + v->dlon_per_h * dt;
    const double dy = lat - clat;
    const double dx = Wrap180(lon - clon) * std::cos(DegToRad(lat));
    const double rr = std::sqrt(dx * dx + dy * dy) / v->radius_deg;
    if (rr > 4) continue;
    const double envelope = std::exp(-std::pow(dt / v->lifetime_hours, 2));
    const double speed = v->peak_mps * envelope * rr * std::exp(0.5 * (1 - rr * rr));
    if (rr < 1e-9) continue;
    // Tangential unit vector (counter-clockwise): (-dy, dx) / r.
    const double norm = std::sqrt(dx * dx + dy * dy);
    *wu += v->sense * speed * (-dy / norm);
    *wv += v->sense * speed * (dx / norm);
  }
}

// The values of the fields, [step][component][row][column]; waves and current empty when the
// spec has none.
struct SyntheticValues {
  std::vector<float> wind, waves, current;
};

// Fills time step s (time t) of every field.
void FillStep(const SyntheticWeatherSpec& spec, const Pattern& p, const LatLonGrid& g, int s,
              double t, SyntheticValues* out) {
  std::vector<const Vortex*> active;
  for (const Vortex& v : p.vortices) {
    if (std::fabs(t - v.t_peak_hours) < 3 * v.lifetime_hours) active.push_back(&v);
  }
  const size_t plane = size_t(g.nlat) * g.nlon;
  const double dir_t = 12.0 * std::sin(kTwoPi * t / 240.0 + p.ph_dir);
  const double speed_t = 1.0 + 0.15 * std::sin(kTwoPi * t / 96.0 + p.ph_speed);
  const double swell_t = 1.3 + 0.4 * std::sin(kTwoPi * t / 150.0 + p.ph_swell);
  for (int row = 0; row < g.nlat; ++row) {
    const double lat = g.lat0_deg + row * g.dlat_deg;
    const double shape = 0.75 + 0.25 * std::exp(-std::pow((lat + 15.0) / 10.0, 2));
    for (int col = 0; col < g.nlon; ++col) {
      const double lon = g.lon0_deg + col * g.dlon_deg;
      const double from = p.trade_from + dir_t + 8.0 * std::sin(kTwoPi * lat / 25.0 + p.ph_lat) +
                          4.0 * std::sin(kTwoPi * lon / 40.0);
      double wu = 0, wv = 0;
      WindComponentsFromSpeedDirection(13.0 * shape * speed_t, from, &wu, &wv);
      AddVortexWind(active, t, lat, lon, &wu, &wv);
      const size_t cell = size_t(row) * g.nlon + col;
      out->wind[(size_t(s) * 2 + 0) * plane + cell] = static_cast<float>(wu);
      out->wind[(size_t(s) * 2 + 1) * plane + cell] = static_cast<float>(wv);
      if (spec.waves) {
        const double speed2 = wu * wu + wv * wv;
        const double sea = 0.0214 * speed2;  // fully developed wind sea, Hs = 0.21 U^2 / g
        const double swell = swell_t + 0.2 * std::sin(kTwoPi * lon / 30.0);
        out->waves[(size_t(s) * 2 + 0) * plane + cell] =
            static_cast<float>(std::sqrt(sea * sea + swell * swell));
        out->waves[(size_t(s) * 2 + 1) * plane + cell] =
            static_cast<float>(FromDirectionDeg(wu, wv));
      }
      if (spec.currents) {
        out->current[(size_t(s) * 2 + 0) * plane + cell] = static_cast<float>(
            -0.15 - 0.05 * std::sin(kTwoPi * lat / 20.0 + p.ph_cu + kTwoPi * t / 720.0));
        out->current[(size_t(s) * 2 + 1) * plane + cell] =
            static_cast<float>(0.03 * std::cos(kTwoPi * lon / 15.0 + p.ph_cv));
      }
    }
  }
}

}  // namespace

BoundingBox PadBox(const BoundingBox& box, double margin_deg) {
  return {std::max(-90.0, box.lat_min_deg - margin_deg),
          std::min(90.0, box.lat_max_deg + margin_deg), box.lon_min_deg - margin_deg,
          box.lon_max_deg + margin_deg};
}

std::string DescribeSyntheticSpec(const SyntheticWeatherSpec& spec) {
  return absl::StrFormat("synthetic trade winds, seed %d, %.2f deg, %.0f h steps", spec.seed,
                         spec.resolution_deg, spec.step_hours);
}

StatusOr<std::shared_ptr<const GriddedWeather>> MakeSyntheticWeather(
    const SyntheticWeatherSpec& spec) {
  auto fields = MakeSyntheticFields(spec);
  if (!fields.ok()) return fields.status();
  auto weather = GriddedWeather::Create(DescribeSyntheticSpec(spec), std::move(*fields));
  if (!weather.ok()) return weather.status();
  return std::make_shared<const GriddedWeather>(std::move(*weather));
}

StatusOr<WeatherFields> MakeSyntheticFields(const SyntheticWeatherSpec& spec) {
  if (Status s = CheckSpec(spec); !s.ok()) return s;
  const LatLonGrid g = SyntheticGrid(spec);
  const int steps =
      static_cast<int>(std::ceil((spec.end_hours - spec.begin_hours) / spec.step_hours)) + 1;
  const double total = double(steps) * g.nlat * g.nlon * 6;
  if (total > 2e9) {
    return InvalidArgument(
        "synthetic weather: %d steps x %d x %d points is too large; use a "
        "coarser resolution, a longer step or a shorter period",
        steps, g.nlat, g.nlon);
  }
  const Pattern pattern = DrawPattern(spec);
  std::vector<double> times(steps);
  for (int s = 0; s < steps; ++s) times[s] = spec.begin_hours + s * spec.step_hours;
  const size_t plane = size_t(g.nlat) * g.nlon;
  SyntheticValues v;
  v.wind.resize(size_t(steps) * 2 * plane);
  v.waves.resize(spec.waves ? size_t(steps) * 2 * plane : 0);
  v.current.resize(spec.currents ? size_t(steps) * 2 * plane : 0);
  for (int s = 0; s < steps; ++s) FillStep(spec, pattern, g, s, times[s], &v);

  const std::string tag = absl::StrFormat("synthetic seed %d", spec.seed);
  WeatherFields out;
  auto wind_field = GriddedField::Create(tag + " wind", g, times, 2, std::move(v.wind));
  if (!wind_field.ok()) return wind_field.status();
  out.wind = std::move(*wind_field);
  if (spec.waves) {
    auto f = GriddedField::Create(tag + " waves", g, times, 2, std::move(v.waves));
    if (!f.ok()) return f.status();
    out.waves = std::move(*f);
  }
  if (spec.currents) {
    auto f = GriddedField::Create(tag + " current", g, times, 2, std::move(v.current));
    if (!f.ok()) return f.status();
    out.currents = std::move(*f);
  }
  return out;
}

}  // namespace wxroute
