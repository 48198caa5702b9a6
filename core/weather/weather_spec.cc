#include "core/weather/weather_spec.h"

#include <charconv>
#include <cmath>
#include <map>
#include <set>

#include "core/common/units.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/synthetic_weather.h"

namespace wxroute {
namespace {

constexpr const char* kSpecHelp =
    "allowed: uniform:tws=KN,twd=DEG[,hs=M][,cu=KN,cv=KN] or "
    "synthetic:seed=N[,step=H][,res=DEG][,days=D][,waves=0|1][,currents=0|1]";

StatusOr<std::map<std::string, double>> ParseParams(std::string_view params,
                                                    const std::set<std::string>& allowed,
                                                    std::string_view spec) {
  std::map<std::string, double> out;
  size_t pos = 0;
  while (pos <= params.size() && !params.empty()) {
    size_t comma = params.find(',', pos);
    if (comma == std::string_view::npos) comma = params.size();
    const std::string_view item = params.substr(pos, comma - pos);
    const size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      return InvalidArgument("weather '%s': '%s' is not KEY=VALUE; %s", std::string(spec),
                             std::string(item), kSpecHelp);
    }
    const std::string key(item.substr(0, eq));
    const std::string_view value = item.substr(eq + 1);
    if (!allowed.count(key)) {
      return InvalidArgument("weather '%s': unknown parameter '%s'; %s", std::string(spec), key,
                             kSpecHelp);
    }
    double v = 0;
    auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (ec != std::errc() || end != value.data() + value.size() || !std::isfinite(v)) {
      return InvalidArgument("weather '%s': %s='%s' is not a number", std::string(spec), key,
                             std::string(value));
    }
    if (out.count(key)) {
      return InvalidArgument("weather '%s': %s is given twice", std::string(spec), key);
    }
    out[key] = v;
    pos = comma + 1;
    if (comma == params.size()) break;
  }
  return out;
}

}  // namespace

bool IsGeneratedWeatherSpec(std::string_view spec) {
  return spec.rfind("uniform:", 0) == 0 || spec.rfind("synthetic:", 0) == 0 || spec == "synthetic";
}

StatusOr<std::shared_ptr<const WeatherSource>> MakeWeatherFromSpec(std::string_view spec,
                                                                   const BoundingBox& region,
                                                                   double departure_hours) {
  const size_t colon = spec.find(':');
  const std::string_view kind = spec.substr(0, colon);
  const std::string_view params =
      colon == std::string_view::npos ? std::string_view() : spec.substr(colon + 1);
  if (kind == "uniform") {
    auto p = ParseParams(params, {"tws", "twd", "hs", "cu", "cv"}, spec);
    if (!p.ok()) return p.status();
    if (!p->count("tws") || !p->count("twd")) {
      return InvalidArgument("weather '%s': uniform weather needs tws and twd; %s",
                             std::string(spec), kSpecHelp);
    }
    const double tws = p->at("tws"), twd = p->at("twd");
    if (tws < 0) return InvalidArgument("weather '%s': tws must be >= 0 kn", std::string(spec));
    std::optional<double> hs;
    if (p->count("hs")) {
      hs = p->at("hs");
      if (*hs < 0) return InvalidArgument("weather '%s': hs must be >= 0 m", std::string(spec));
    }
    if (p->count("cu") != p->count("cv")) {
      return InvalidArgument("weather '%s': give both cu and cv (knots towards east and north)",
                             std::string(spec));
    }
    const double cu = p->count("cu") ? p->at("cu") / kKnotsPerMps : 0.0;
    const double cv = p->count("cv") ? p->at("cv") / kKnotsPerMps : 0.0;
    return std::shared_ptr<const WeatherSource>(
        std::make_shared<const UniformWeather>(tws, twd, hs, cu, cv));
  }
  if (kind == "synthetic") {
    auto p = ParseParams(params, {"seed", "step", "res", "days", "waves", "currents"}, spec);
    if (!p.ok()) return p.status();
    SyntheticWeatherSpec s;
    const double seed = p->count("seed") ? p->at("seed") : 1.0;
    if (seed < 0 || seed != std::floor(seed) || seed > 9e15) {
      return InvalidArgument("weather '%s': seed must be a whole number >= 0", std::string(spec));
    }
    s.seed = static_cast<uint64_t>(seed);
    s.step_hours = p->count("step") ? p->at("step") : 6.0;
    s.resolution_deg = p->count("res") ? p->at("res") : 0.5;
    const double days = p->count("days") ? p->at("days") : 45.0;
    if (!(s.step_hours >= 0.25 && s.step_hours <= 48) ||
        !(s.resolution_deg >= 0.05 && s.resolution_deg <= 5) || !(days > 0 && days <= 400)) {
      return InvalidArgument("weather '%s': allowed: step 0.25-48 h, res 0.05-5 deg, days 0-400",
                             std::string(spec));
    }
    s.waves = !p->count("waves") || p->at("waves") != 0;
    s.currents = !p->count("currents") || p->at("currents") != 0;
    s.region = PadBox(region, 2.0);
    s.begin_hours = departure_hours - 6.0;
    s.end_hours = departure_hours + days * 24.0;
    auto w = MakeSyntheticWeather(s);
    if (!w.ok()) return w.status();
    return std::shared_ptr<const WeatherSource>(*w);
  }
  return InvalidArgument("weather '%s' is not recognised; %s", std::string(spec), kSpecHelp);
}

}  // namespace wxroute
