// Where a solve gets its polar and its weather from, by the names a request gives them: the
// server resolves them through its caches (server/data_cache.h), the CLI's --local through the
// data directory (local_data_resolver.h). Both answer through this one interface, so a request
// names the same things in both places.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/grid/route_grid.h"
#include "core/polar/polar.h"
#include "core/weather/dataset.h"
#include "core/weather/weather.h"

namespace wxroute {

struct ResolvedPolar {
  std::shared_ptr<const Polar> polar;
  std::string id;      // as the run log names it: the id, or "inline:<name>" for a table
  std::string sha256;  // of the file it was read from, lower-case hex; empty for a table
};

struct ResolvedWeather {
  std::shared_ptr<const WeatherSource> source;
  // The dataset's version (its manifest's "version", else its id) and its files' SHA-256s;
  // empty for generated weather.
  std::string version;
  std::vector<std::string> sha256;
};

class DataResolver {
 public:
  virtual ~DataResolver() = default;

  // A polar by id; NotFound for an id that names none.
  virtual StatusOr<ResolvedPolar> FindPolar(const std::string& id) = 0;
  // A dataset by id (an ensemble dataset's members are Dataset::members()); NotFound for an id
  // that names none.
  virtual StatusOr<std::shared_ptr<const Dataset>> FindDataset(const std::string& id) = 0;

  // A polar given as a table (Polar::Create's checks), named `name` ("inline" when empty).
  static StatusOr<ResolvedPolar> InlinePolar(const std::string& name,
                                             const std::vector<double>& twa_deg,
                                             const std::vector<double>& tws_kn,
                                             const std::vector<double>& speeds_kn);

  // A weather source by id: a generated spec (core/weather/weather_spec.h) made over `region`
  // from `from_hours`, else a dataset's weather (FindDataset) with its version and hashes.
  StatusOr<ResolvedWeather> Weather(const std::string& id, const BoundingBox& region,
                                    double from_hours);

  // A dataset's version (its manifest's "version", else its id) and its files' SHA-256s.
  static std::string DatasetVersion(const Dataset& dataset);
  static std::vector<std::string> DatasetHashes(const Dataset& dataset);
};

}  // namespace wxroute
