#include "core/weather/dataset.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <system_error>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/weather/grib_reader.h"
#include "core/weather/netcdf_reader.h"
#include "nlohmann/json.hpp"

namespace wxroute {
namespace fs = std::filesystem;
namespace {

enum class FileFormat { kGrib, kNetcdf, kOther };

// The format from the first bytes, as ReadWeatherFile sniffs it.
FileFormat SniffFormat(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, sizeof(magic));
  const std::string head(magic, size_t(in.gcount()));
  if (head.rfind("GRIB", 0) == 0) return FileFormat::kGrib;
  if (head.rfind("CDF\x01", 0) == 0 || head.rfind("CDF\x02", 0) == 0 ||
      head.rfind("CDF\x05", 0) == 0 || head.rfind("\x89HDF", 0) == 0) {
    return FileFormat::kNetcdf;
  }
  return FileFormat::kOther;
}

bool IsId(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
           c == '_';
  });
}

bool IsHex64(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

// A relative path that stays inside its base folder, lexically: no root, no "..", no empty.
bool StaysInside(const std::string& p) {
  const fs::path path(p);
  if (p.empty() || path.is_absolute() || path.has_root_name() || path.has_root_directory()) {
    return false;
  }
  for (const auto& part : path.lexically_normal()) {
    if (part == "..") return false;
  }
  return true;
}

std::string GetString(const nlohmann::json& j, const char* key, bool required,
                      std::string_view source, Status* error) {
  if (!j.contains(key)) {
    if (required && error->ok()) {
      *error = InvalidArgument("manifest %s: \"%s\" is missing", std::string(source), key);
    }
    return "";
  }
  if (!j[key].is_string()) {
    if (error->ok()) {
      *error = InvalidArgument("manifest %s: \"%s\" must be a string", std::string(source), key);
    }
    return "";
  }
  return j[key].get<std::string>();
}

FieldSummary Summarise(const std::string& kind, const GriddedField& f) {
  FieldSummary s;
  s.kind = kind;
  s.grid = f.grid();
  const auto& t = f.times_hours();
  s.steps = t.size();
  s.begin_hours = t.front();
  s.end_hours = t.back();
  if (t.size() > 1) {
    const double step = t[1] - t[0];
    bool regular = true;
    for (size_t i = 2; i < t.size(); ++i) regular &= std::fabs((t[i] - t[i - 1]) - step) < 1e-6;
    s.step_hours = regular ? step : 0.0;
  }
  return s;
}

// Adds `field` (of `kind`, from `path`) to `slot`, merging along time with what is there.
Status AddField(const std::string& kind, const std::string& path, GriddedField field,
                std::optional<GriddedField>* slot, std::map<std::string, std::string>* origin) {
  if (!slot->has_value()) {
    *slot = std::move(field);
    (*origin)[kind] = path;
    return absl::OkStatus();
  }
  auto merged = MergeAlongTime(**slot, field);
  if (!merged.ok()) {
    return InvalidArgument("%s in \"%s\" cannot be joined with the %s from \"%s\": %s", kind, path,
                           kind, (*origin)[kind], std::string(merged.status().message()));
  }
  *slot = std::move(*merged);
  return absl::OkStatus();
}

// One {"path": ..., "sha256": ...} entry of a file list.
StatusOr<DatasetFileEntry> ParseFileEntry(const nlohmann::json& f, std::string_view source) {
  if (!f.is_object()) {
    return InvalidArgument("manifest %s: each entry of \"files\" must be an object with a path",
                           std::string(source));
  }
  Status error;
  DatasetFileEntry e;
  e.path = GetString(f, "path", true, source, &error);
  e.sha256 = GetString(f, "sha256", false, source, &error);
  if (!error.ok()) return error;
  if (!StaysInside(e.path)) {
    return InvalidArgument(
        "manifest %s: file path \"%s\" would leave the manifest's folder; "
        "paths must be relative, without '..'",
        std::string(source), e.path);
  }
  std::transform(e.sha256.begin(), e.sha256.end(), e.sha256.begin(),
                 [](char c) { return (c >= 'A' && c <= 'F') ? char(c - 'A' + 'a') : c; });
  if (!e.sha256.empty() && !IsHex64(e.sha256)) {
    return InvalidArgument("manifest %s: sha256 of \"%s\" must be 64 hex digits",
                           std::string(source), e.path);
  }
  return e;
}

std::string DefaultMemberLabel(int number) {
  return number == 0 ? "control" : absl::StrFormat("member %d", number);
}

// The optional "members" array (docs/ensembles.md, "Ensemble datasets").
Status ParseMemberEntries(const nlohmann::json& j, std::string_view source,
                          std::vector<DatasetMemberEntry>* out) {
  if (!j.contains("members")) return absl::OkStatus();
  const nlohmann::json& list = j["members"];
  if (!list.is_array() || list.empty() || list.size() > size_t(kMaxDatasetMembers)) {
    return InvalidArgument(
        "manifest %s: \"members\" must be an array of 1 to %d objects {\"number\": N, "
        "\"label\": ..., \"files\": [...]}",
        std::string(source), kMaxDatasetMembers);
  }
  std::set<int> seen;
  for (const auto& entry : list) {
    if (!entry.is_object() || !entry.contains("number") || !entry["number"].is_number_integer()) {
      return InvalidArgument(
          "manifest %s: each member must be an object with a whole \"number\" (0 the "
          "control, 0..999)",
          std::string(source));
    }
    const int64_t number = entry["number"].get<int64_t>();
    if (number < 0 || number > 999) {
      return InvalidArgument("manifest %s: member number %d is not allowed; use 0 to 999",
                             std::string(source), number);
    }
    if (!seen.insert(int(number)).second) {
      return InvalidArgument("manifest %s: member number %d appears twice; list each member once",
                             std::string(source), number);
    }
    DatasetMemberEntry m;
    m.number = int(number);
    Status error;
    m.label = GetString(entry, "label", false, source, &error);
    if (!error.ok()) return error;
    if (m.label.size() > 64) {
      return InvalidArgument("manifest %s: member %d's label is longer than 64 characters",
                             std::string(source), number);
    }
    if (m.label.empty()) m.label = DefaultMemberLabel(m.number);
    if (entry.contains("files")) {
      if (!entry["files"].is_array()) {
        return InvalidArgument("manifest %s: member %d's \"files\" must be an array",
                               std::string(source), number);
      }
      for (const auto& f : entry["files"]) {
        auto e = ParseFileEntry(f, source);
        if (!e.ok()) return e.status();
        m.files.push_back(std::move(*e));
      }
    }
    out->push_back(std::move(m));
  }
  std::sort(out->begin(), out->end(), [](const DatasetMemberEntry& a, const DatasetMemberEntry& b) {
    return a.number < b.number;
  });
  return absl::OkStatus();
}

}  // namespace

StatusOr<DatasetManifest> ParseDatasetManifest(std::string_view json_text,
                                               std::string_view source) {
  const nlohmann::json j = nlohmann::json::parse(json_text.begin(), json_text.end(), nullptr,
                                                 /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return InvalidArgument("manifest %s is not valid JSON", std::string(source));
  }
  if (!j.is_object()) {
    return InvalidArgument(
        "manifest %s must be a JSON object with id, description, licence and "
        "files",
        std::string(source));
  }
  Status error;
  DatasetManifest m;
  m.id = GetString(j, "id", true, source, &error);
  m.description = GetString(j, "description", true, source, &error);
  m.licence = GetString(j, "licence", true, source, &error);
  m.attribution = GetString(j, "attribution", false, source, &error);
  m.version = GetString(j, "version", false, source, &error);
  if (!error.ok()) return error;
  if (!IsId(m.id)) {
    return InvalidArgument(
        "manifest %s: id \"%s\" is not allowed; use 1-64 letters, digits, '-' "
        "or '_'",
        std::string(source), m.id);
  }
  const bool has_members = j.contains("members");
  if (!j.contains("files") && has_members) {
    // An ensemble given member by member may have no shared files.
  } else if (!j.contains("files") || !j["files"].is_array() ||
             (j["files"].empty() && !has_members)) {
    return InvalidArgument("manifest %s: \"files\" must be a non-empty array of {\"path\": ...}",
                           std::string(source));
  }
  if (Status s = ParseMemberEntries(j, source, &m.members); !s.ok()) return s;
  for (const auto& f : j.contains("files") ? j["files"] : nlohmann::json::array()) {
    auto e = ParseFileEntry(f, source);
    if (!e.ok()) return e.status();
    m.files.push_back(std::move(*e));
  }
  for (const DatasetMemberEntry& e : m.members) {
    if (e.files.empty() && m.files.empty()) {
      return InvalidArgument(
          "manifest %s: member %d has no files and there are no shared \"files\" to read it "
          "from; give the member its \"files\", or shared GRIB files keyed by member number",
          std::string(source), e.number);
    }
  }
  return m;
}

StatusOr<std::string> Sha256OfFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("cannot open \"%s\"", path));
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  if (ctx == nullptr || EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr) != 1) {
    EVP_MD_CTX_free(ctx);
    return absl::InternalError("OpenSSL could not start a SHA-256 digest");
  }
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    if (in.gcount() > 0) EVP_DigestUpdate(ctx, buf.data(), size_t(in.gcount()));
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx, digest, &len);
  EVP_MD_CTX_free(ctx);
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) hex += absl::StrFormat("%02x", digest[i]);
  return hex;
}

StatusOr<WeatherFileContents> ReadWeatherFile(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return absl::NotFoundError(absl::StrFormat("weather file \"%s\" does not exist", path));
  }
  if (!fs::is_regular_file(path, ec)) {
    return InvalidArgument("weather file \"%s\" is not a regular file", path);
  }
  if (fs::file_size(path, ec) == 0 && !ec) {
    return InvalidArgument("weather file \"%s\" is empty", path);
  }
  switch (SniffFormat(path)) {
    case FileFormat::kGrib:
      return ReadGribFile(path);
    case FileFormat::kNetcdf:
      return ReadNetcdfFile(path);
    case FileFormat::kOther:
      break;
  }
  return InvalidArgument(
      "weather file \"%s\" is neither GRIB (starts with \"GRIB\") nor NetCDF "
      "(\"CDF\" or HDF5); supported: GRIB1, GRIB2, NetCDF-3, NetCDF-4",
      path);
}

StatusOr<GriddedField> MergeAlongTime(const GriddedField& a, const GriddedField& b) {
  if (a.components() != b.components()) {
    return InvalidArgument("%d components against %d", a.components(), b.components());
  }
  if (!SameGrid(a.grid(), b.grid())) return InvalidArgument("the grids differ");
  std::vector<std::pair<double, std::pair<const GriddedField*, size_t>>> steps;
  for (size_t t = 0; t < a.times_hours().size(); ++t)
    steps.push_back({a.times_hours()[t], {&a, t}});
  for (size_t t = 0; t < b.times_hours().size(); ++t)
    steps.push_back({b.times_hours()[t], {&b, t}});
  std::sort(steps.begin(), steps.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  for (size_t i = 1; i < steps.size(); ++i) {
    if (steps[i].first == steps[i - 1].first) {
      return InvalidArgument("both hold the time step %.3f h", steps[i].first);
    }
  }
  const LatLonGrid& g = a.grid();
  const size_t plane = size_t(g.nlat) * g.nlon;
  std::vector<double> times;
  std::vector<float> values;
  values.reserve(steps.size() * a.components() * plane);
  for (const auto& [t, src] : steps) {
    times.push_back(t);
    for (int c = 0; c < a.components(); ++c)
      for (int r = 0; r < g.nlat; ++r)
        for (int k = 0; k < g.nlon; ++k) values.push_back(src.first->value(src.second, c, r, k));
  }
  return GriddedField::Create(a.name(), g, std::move(times), a.components(), std::move(values));
}

namespace {

// One file of a dataset, looked at once however many members use it.
struct SourceFile {
  std::string path;
  std::string sha256;
  FileFormat format = FileFormat::kOther;
  // The member numbers its GRIB messages or NetCDF member dimension carry (sorted); more than
  // one makes it member-keyed: each member reads its own part.
  std::vector<int> members;
  // A GRIB file, read in one pass when first looked at: each member's part, by number.
  std::vector<GribMember> grib;
  // The whole file, read once, for other files that are not member-keyed.
  std::optional<WeatherFileContents> whole;
};

// Reads a GRIB file's members at once, or lists a NetCDF file's (each is read when used);
// other files have none (ReadWeatherFile names the problem when they are read).
Status LookInside(SourceFile* f) {
  if (f->format == FileFormat::kNetcdf) {
    auto numbers = ListNetcdfMembers(f->path);
    if (!numbers.ok()) return numbers.status();
    f->members = std::move(*numbers);
  } else if (f->format == FileFormat::kGrib) {
    auto parts = ReadGribMembers(f->path);
    if (!parts.ok()) return parts.status();
    f->grib = std::move(*parts);
    for (const GribMember& m : f->grib) {
      if (m.number) f->members.push_back(*m.number);
    }
  }
  return absl::OkStatus();
}

// Hashes each distinct file once (checked against the manifest's sha256 when it gives one) and
// lists its members once. `files` holds (path, expected sha256) in manifest order.
StatusOr<std::map<std::string, SourceFile>> LookAtFiles(
    const std::string& id, const std::vector<std::pair<std::string, std::string>>& files) {
  std::map<std::string, SourceFile> out;
  for (const auto& [path, expected] : files) {
    auto it = out.find(path);
    if (it == out.end()) {
      auto sha = Sha256OfFile(path);
      if (!sha.ok()) {
        return absl::NotFoundError(absl::StrFormat(
            "dataset %s: file \"%s\" (from the manifest) cannot be read", id, path));
      }
      SourceFile f;
      f.path = path;
      f.sha256 = *sha;
      f.format = SniffFormat(path);
      if (Status s = LookInside(&f); !s.ok()) {
        return Status(s.code(), absl::StrFormat("dataset %s: %s", id, std::string(s.message())));
      }
      it = out.emplace(path, std::move(f)).first;
    }
    if (!expected.empty() && expected != it->second.sha256) {
      return InvalidArgument(
          "dataset %s: file \"%s\" has SHA-256 %s but the manifest says %s; the file changed or "
          "the manifest is wrong",
          id, path, it->second.sha256, expected);
    }
  }
  return out;
}

// Reads `f` for member `number` (nullopt: a deterministic dataset): its own part of a
// member-keyed file, the whole file otherwise (GRIB files were read when first looked at, others
// are read once here and shared by the members).
StatusOr<WeatherFileContents> ReadFor(SourceFile& f, std::optional<int> number) {
  const bool keyed = number.has_value() && f.members.size() > 1;
  if (f.format == FileFormat::kGrib) {
    if (!keyed) return f.grib.front().contents;
    for (const GribMember& m : f.grib) {
      if (m.number == number) return m.contents;
    }
    return InvalidArgument("GRIB file '%s' has no ensemble member %d; it holds members %s", f.path,
                           *number, absl::StrJoin(f.members, ", "));
  }
  if (keyed) {
    NetcdfReadOptions options;
    options.member = *number;
    return ReadNetcdfFile(f.path, options);
  }
  if (!f.whole) {
    auto contents = ReadWeatherFile(f.path);
    if (!contents.ok()) return contents.status();
    f.whole = std::move(*contents);
  }
  return *f.whole;
}

size_t FieldBytes(const std::optional<GriddedField>& f) {
  if (!f) return 0;
  return f->times_hours().size() * size_t(f->components()) * f->grid().nlat * f->grid().nlon *
         sizeof(float);
}

}  // namespace

StatusOr<std::shared_ptr<const Dataset>> Dataset::Load(
    DatasetManifest manifest, std::vector<std::string> shared,
    std::vector<std::vector<std::string>> member_paths) {
  auto ds = std::shared_ptr<Dataset>(new Dataset());
  std::vector<std::pair<std::string, std::string>> listed;
  for (size_t i = 0; i < shared.size(); ++i)
    listed.push_back({shared[i], manifest.files[i].sha256});
  for (size_t k = 0; k < member_paths.size(); ++k) {
    for (size_t i = 0; i < member_paths[k].size(); ++i) {
      listed.push_back({member_paths[k][i], manifest.members[k].files[i].sha256});
    }
  }
  auto looked = LookAtFiles(manifest.id, listed);
  if (!looked.ok()) return looked.status();
  std::map<std::string, SourceFile>& files = *looked;
  // An ensemble when the manifest lists members or a shared file is member-keyed; its members
  // are then the manifest's, or every number the shared files carry.
  std::set<int> numbers;
  for (const std::string& p : shared) {
    numbers.insert(files[p].members.begin(), files[p].members.end());
  }
  const bool ensemble = !manifest.members.empty() ||
                        std::any_of(shared.begin(), shared.end(), [&](const std::string& p) {
                          return files[p].members.size() > 1;
                        });
  std::vector<DatasetMemberEntry> entries = manifest.members;
  if (ensemble && entries.empty()) {
    if (numbers.size() > size_t(kMaxDatasetMembers)) {
      return InvalidArgument("dataset %s holds %d members; at most %d are allowed", manifest.id,
                             numbers.size(), kMaxDatasetMembers);
    }
    for (int n : numbers) entries.push_back({n, DefaultMemberLabel(n), {}});
  }
  member_paths.resize(entries.size());
  // A deterministic dataset is read as one member without a number.
  const size_t count = ensemble ? entries.size() : 1;
  std::set<std::string> seen;
  for (size_t k = 0; k < count; ++k) {
    const std::optional<int> number =
        ensemble ? std::optional<int>(entries[k].number) : std::nullopt;
    const std::string who = ensemble
                                ? absl::StrFormat("dataset %s, member %d", manifest.id, *number)
                                : absl::StrFormat("dataset %s", manifest.id);
    std::vector<std::string> mine = shared;
    if (ensemble) mine.insert(mine.end(), member_paths[k].begin(), member_paths[k].end());
    WeatherFields fields;
    std::map<std::string, std::string> origin;
    for (const std::string& path : mine) {
      SourceFile& f = files[path];
      auto contents = ReadFor(f, number);
      if (!contents.ok()) {
        return Status(contents.status().code(),
                      absl::StrFormat("%s: %s", who, std::string(contents.status().message())));
      }
      DatasetFile file{path, f.sha256, contents->format, {}, contents->notes, contents->choices};
      struct Slot {
        const char* kind;
        std::optional<GriddedField>* from;
        std::optional<GriddedField>* to;
      };
      for (const Slot& slot : {Slot{"wind", &contents->fields.wind, &fields.wind},
                               Slot{"waves", &contents->fields.waves, &fields.waves},
                               Slot{"currents", &contents->fields.currents, &fields.currents}}) {
        if (!slot.from->has_value()) continue;
        file.fields.push_back(slot.kind);
        if (Status s = AddField(slot.kind, path, std::move(**slot.from), slot.to, &origin);
            !s.ok()) {
          return s;
        }
      }
      if (file.fields.empty()) {
        return InvalidArgument("%s: file \"%s\" holds no wind, waves or currents", who, path);
      }
      if (seen.insert(path).second) ds->files_.push_back(std::move(file));
    }
    if (!fields.wind) {
      return InvalidArgument(
          "%s has no wind field (10 m u and v) in any of its %d files; wind is required", who,
          mine.size());
    }
    ds->bytes_ += FieldBytes(fields.wind) + FieldBytes(fields.waves) + FieldBytes(fields.currents);
    if (k == 0) {
      if (fields.wind) ds->summaries_.push_back(Summarise("wind", *fields.wind));
      if (fields.waves) ds->summaries_.push_back(Summarise("waves", *fields.waves));
      if (fields.currents) ds->summaries_.push_back(Summarise("currents", *fields.currents));
    }
    const std::string description =
        ensemble ? absl::StrFormat("%s %s: %s", manifest.id, entries[k].label, manifest.description)
                 : manifest.id + ": " + manifest.description;
    auto weather = GriddedWeather::Create(description, std::move(fields));
    if (!weather.ok()) return weather.status();
    auto shared_weather = std::make_shared<const GriddedWeather>(std::move(*weather));
    if (ensemble) ds->members_.push_back({entries[k].number, entries[k].label, shared_weather});
    if (k == 0) ds->weather_ = shared_weather;
  }
  if (ensemble) manifest.members = std::move(entries);
  ds->manifest_ = std::move(manifest);
  return std::shared_ptr<const Dataset>(std::move(ds));
}

std::vector<FieldSummary> Dataset::Summaries() const { return summaries_; }

StatusOr<std::shared_ptr<const Dataset>> Dataset::FromManifest(const std::string& manifest_path) {
  std::ifstream in(manifest_path, std::ios::binary);
  if (!in) {
    return absl::NotFoundError(
        absl::StrFormat("dataset manifest \"%s\" cannot be opened", manifest_path));
  }
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.size() > (1u << 20)) {
    return InvalidArgument("dataset manifest \"%s\" is larger than 1 MiB", manifest_path);
  }
  auto manifest = ParseDatasetManifest(text, manifest_path);
  if (!manifest.ok()) return manifest.status();
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(fs::absolute(manifest_path).parent_path(), ec);
  auto resolve = [&](const std::vector<DatasetFileEntry>& entries,
                     std::vector<std::string>* out) -> Status {
    for (const DatasetFileEntry& e : entries) {
      const fs::path full = fs::weakly_canonical(base / e.path, ec);
      // Links may not lead out of the manifest's folder either.
      const auto rel = full.lexically_relative(base);
      if (ec || rel.empty() || *rel.begin() == "..") {
        return InvalidArgument("manifest %s: file \"%s\" resolves outside the manifest's folder %s",
                               manifest_path, e.path, base.string());
      }
      out->push_back(full.string());
    }
    return absl::OkStatus();
  };
  std::vector<std::string> resolved;
  if (Status s = resolve(manifest->files, &resolved); !s.ok()) return s;
  std::vector<std::vector<std::string>> member_paths;
  for (const DatasetMemberEntry& m : manifest->members) {
    if (Status s = resolve(m.files, &member_paths.emplace_back()); !s.ok()) return s;
  }
  return Load(std::move(*manifest), std::move(resolved), std::move(member_paths));
}

StatusOr<std::shared_ptr<const Dataset>> Dataset::FromFiles(const std::vector<std::string>& paths) {
  if (paths.empty()) return InvalidArgument("no weather files given");
  DatasetManifest m;
  m.id = "files";
  m.description = absl::StrJoin(paths, ", ");
  m.licence = "as the files' own terms";
  for (const std::string& p : paths) m.files.push_back({p, ""});
  return Load(std::move(m), paths, {});
}

std::vector<std::string> DatasetManifestPaths(const std::string& data_dir) {
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(data_dir) / "weather", ec)) {
    std::error_code type_ec;
    if (entry.path().extension() == ".json" && entry.is_regular_file(type_ec)) {
      paths.push_back(entry.path().string());
    }
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

StatusOr<std::vector<std::pair<DatasetManifest, std::string>>> ListDatasetManifests(
    const std::string& data_dir) {
  std::vector<std::pair<DatasetManifest, std::string>> out;
  for (const std::string& path : DatasetManifestPaths(data_dir)) {
    std::ifstream in(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto m = ParseDatasetManifest(text, path);
    if (!m.ok()) return m.status();
    out.push_back({std::move(*m), path});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.first.id < b.first.id; });
  return out;
}

std::vector<std::string> GribFilesToWarm(const std::string& data_dir) {
  std::vector<std::string> out;
  auto manifests = ListDatasetManifests(data_dir);
  if (!manifests.ok()) return out;
  for (const auto& [m, manifest_path] : *manifests) {
    const fs::path base = fs::path(manifest_path).parent_path();
    for (const DatasetFileEntry& e : m.files) {
      const std::string path = (base / e.path).string();
      if (SniffFormat(path) == FileFormat::kGrib) {
        out.push_back(path);
        break;
      }
    }
    if (out.size() >= 64) break;
  }
  return out;
}

StatusOr<std::shared_ptr<const Dataset>> LoadDataset(const std::string& id_or_path,
                                                     const std::string& data_dir) {
  if (IsId(id_or_path)) {
    auto manifests = ListDatasetManifests(data_dir);
    if (!manifests.ok()) return manifests.status();
    std::vector<std::string> ids;
    for (const auto& [m, path] : *manifests) {
      if (m.id == id_or_path) return Dataset::FromManifest(path);
      ids.push_back(m.id);
    }
    std::error_code ec;
    if (!fs::exists(id_or_path, ec)) {
      return absl::NotFoundError(absl::StrFormat(
          "dataset '%s' is not known; known datasets (in %s/weather): %s", id_or_path, data_dir,
          ids.empty() ? std::string("none") : absl::StrJoin(ids, ", ")));
    }
  }
  if (id_or_path.size() > 5 && id_or_path.substr(id_or_path.size() - 5) == ".json") {
    return Dataset::FromManifest(id_or_path);
  }
  std::vector<std::string> paths = absl::StrSplit(id_or_path, ',', absl::SkipEmpty());
  return Dataset::FromFiles(paths);
}

}  // namespace wxroute
