#include "core/router/local_data_resolver.h"

#include <filesystem>

#include "core/polar/polar_catalog.h"

namespace wxroute {

StatusOr<ResolvedPolar> LocalDataResolver::FindPolar(const std::string& id_or_path) {
  auto polar = LoadPolar(id_or_path, data_dir_);
  if (!polar.ok()) return polar.status();
  // The file LoadPolar read: the path itself, or the catalogue's file of the id.
  std::string path = id_or_path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    for (const PolarEntry& e : ListPolars(data_dir_)) {
      if (e.id == id_or_path) path = e.path;
    }
  }
  auto sha256 = Sha256OfFile(path);
  if (!sha256.ok()) return sha256.status();
  return ResolvedPolar{std::make_shared<const Polar>(*std::move(polar)), id_or_path, *sha256};
}

StatusOr<std::shared_ptr<const Dataset>> LocalDataResolver::FindDataset(
    const std::string& id_or_path) {
  return LoadDataset(id_or_path, data_dir_);
}

}  // namespace wxroute
