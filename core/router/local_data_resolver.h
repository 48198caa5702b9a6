// The data directory as a DataResolver (the CLI's --local): polars by id or file (LoadPolar),
// datasets by id, manifest or weather files (LoadDataset), as the CLI names them.
#pragma once

#include <string>

#include "core/router/data_resolver.h"

namespace wxroute {

class LocalDataResolver : public DataResolver {
 public:
  explicit LocalDataResolver(std::string data_dir) : data_dir_(std::move(data_dir)) {}

  StatusOr<ResolvedPolar> FindPolar(const std::string& id_or_path) override;
  StatusOr<std::shared_ptr<const Dataset>> FindDataset(const std::string& id_or_path) override;

 private:
  std::string data_dir_;
};

}  // namespace wxroute
