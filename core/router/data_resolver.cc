#include "core/router/data_resolver.h"

#include "core/weather/weather_spec.h"

namespace wxroute {

StatusOr<ResolvedPolar> DataResolver::InlinePolar(const std::string& name,
                                                  const std::vector<double>& twa_deg,
                                                  const std::vector<double>& tws_kn,
                                                  const std::vector<double>& speeds_kn) {
  auto p = Polar::Create(name.empty() ? "inline" : name, twa_deg, tws_kn, speeds_kn);
  if (!p.ok()) return p.status();
  ResolvedPolar out;
  out.id = "inline:" + p->name();
  out.polar = std::make_shared<const Polar>(*std::move(p));
  return out;
}

StatusOr<ResolvedWeather> DataResolver::Weather(const std::string& id, const BoundingBox& region,
                                                double from_hours) {
  ResolvedWeather out;
  if (IsGeneratedWeatherSpec(id)) {
    auto w = MakeWeatherFromSpec(id, region, from_hours);
    if (!w.ok()) return w.status();
    out.source = *std::move(w);
    return out;
  }
  auto d = FindDataset(id);
  if (!d.ok()) return d.status();
  out.source = (*d)->weather();
  out.version = DatasetVersion(**d);
  out.sha256 = DatasetHashes(**d);
  return out;
}

std::string DataResolver::DatasetVersion(const Dataset& dataset) {
  return dataset.manifest().version.empty() ? dataset.manifest().id : dataset.manifest().version;
}

std::vector<std::string> DataResolver::DatasetHashes(const Dataset& dataset) {
  std::vector<std::string> out;
  for (const DatasetFile& f : dataset.files()) out.push_back(f.sha256);
  return out;
}

}  // namespace wxroute
