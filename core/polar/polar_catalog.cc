#include "core/polar/polar_catalog.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_join.h"
#include "core/polar/polar_io.h"

namespace wxroute {
namespace {

bool LooksLikeId(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
           c == '_';
  });
}

}  // namespace

std::vector<PolarEntry> ListPolars(const std::string& data_dir) {
  std::vector<PolarEntry> out;
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::path(data_dir) / "polars";
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".csv" && entry.is_regular_file(ec)) {
      out.push_back({entry.path().stem().string(), entry.path().string()});
    }
  }
  std::sort(out.begin(), out.end(),
            [](const PolarEntry& a, const PolarEntry& b) { return a.id < b.id; });
  return out;
}

StatusOr<Polar> LoadPolar(const std::string& id_or_path, const std::string& data_dir) {
  std::error_code ec;
  if (!LooksLikeId(id_or_path) || std::filesystem::is_regular_file(id_or_path, ec)) {
    return ReadPolarFile(id_or_path);
  }
  for (const PolarEntry& e : ListPolars(data_dir)) {
    if (e.id == id_or_path) return ReadPolarFile(e.path);
  }
  std::vector<std::string> ids;
  for (const PolarEntry& e : ListPolars(data_dir)) ids.push_back(e.id);
  return absl::NotFoundError(absl::StrFormat(
      "polar '%s' is neither a file nor a known polar id; known ids (in %s/polars): %s", id_or_path,
      data_dir, ids.empty() ? std::string("none") : absl::StrJoin(ids, ", ")));
}

}  // namespace wxroute
