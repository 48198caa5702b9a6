#include "server/data_cache.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/polar/polar_catalog.h"
#include "core/polar/polar_io.h"
#include "spdlog/spdlog.h"

namespace wxroute::server {
namespace fs = std::filesystem;
namespace {

// How long after a file's last change its remembered hash is not trusted (see the header).
constexpr int64_t kRacyWindowNs = 2'000'000'000;
constexpr size_t kMaxManifestBytes = 1u << 20;  // as Dataset::FromManifest

bool IsId(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
           c == '_';
  });
}

Status BadId(const char* what, const std::string& id) {
  return InvalidArgument("%s id \"%s\" is not valid: use 1-64 letters, digits, '-' or '_'", what,
                         id);
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string ErrnoText(int err) { return std::error_code(err, std::generic_category()).message(); }

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The files of a manifest resolved as Dataset::FromManifest resolves them.
std::vector<std::string> ResolveFiles(const std::string& manifest_path,
                                      const DatasetManifest& manifest) {
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(fs::absolute(manifest_path).parent_path(), ec);
  std::vector<std::string> out;
  for (const DatasetFileEntry& e : manifest.files) {
    out.push_back(fs::weakly_canonical(base / e.path, ec).string());
  }
  // An ensemble's per-member files, each once, in the order Dataset::files() lists them.
  for (const DatasetMemberEntry& m : manifest.members) {
    for (const DatasetFileEntry& e : m.files) {
      const std::string path = fs::weakly_canonical(base / e.path, ec).string();
      if (std::find(out.begin(), out.end(), path) == out.end()) out.push_back(path);
    }
  }
  return out;
}

bool SameManifest(const DatasetManifest& a, const DatasetManifest& b) {
  if (a.id != b.id || a.description != b.description || a.licence != b.licence ||
      a.attribution != b.attribution || a.files.size() != b.files.size()) {
    return false;
  }
  for (size_t i = 0; i < a.files.size(); ++i) {
    if (a.files[i].path != b.files[i].path || a.files[i].sha256 != b.files[i].sha256) return false;
  }
  return true;
}

Status WriteAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return absl::InternalError(ErrnoText(errno));
    }
    done += static_cast<size_t>(n);
  }
  return absl::OkStatus();
}

}  // namespace

DataCache::DataCache(std::string data_dir, std::string user_polar_dir, size_t memory_cap_bytes,
                     size_t max_polar_bytes)
    : data_dir_(std::move(data_dir)),
      user_polar_dir_(std::move(user_polar_dir)),
      memory_cap_(memory_cap_bytes),
      max_polar_bytes_(max_polar_bytes) {}

size_t DataCache::PolarBytes(const Polar& polar) {
  return sizeof(Polar) + polar.name().size() +
         sizeof(double) *
             (polar.twa_deg().size() + polar.tws_kn().size() + polar.speed_kn().size());
}

// ---------------------------------------------------------------------------------------------
// File signatures and remembered hashes.

StatusOr<DataCache::FileSig> DataCache::Stat(const std::string& path, bool dir) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    return absl::NotFoundError(absl::StrFormat("cannot stat \"%s\": %s", path, ErrnoText(err)));
  }
  if (dir ? !S_ISDIR(st.st_mode) : !S_ISREG(st.st_mode)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("\"%s\" is not a %s", path, dir ? "folder" : "regular file"));
  }
  FileSig sig;
  sig.dev = static_cast<uint64_t>(st.st_dev);
  sig.ino = static_cast<uint64_t>(st.st_ino);
  sig.size = static_cast<int64_t>(st.st_size);
  sig.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  sig.ctime_ns = static_cast<int64_t>(st.st_ctim.tv_sec) * 1'000'000'000 + st.st_ctim.tv_nsec;
  return sig;
}

StatusOr<std::string> DataCache::FileSha256(const std::string& path, Kind kind, FileSig* sig_out) {
  StatusOr<FileSig> sig = Stat(path);
  if (!sig.ok()) return sig.status();
  *sig_out = *sig;
  std::promise<StatusOr<std::string>> promise;
  std::shared_future<StatusOr<std::string>> future;
  bool mine = false;
  {
    std::lock_guard<std::mutex> lock(hash_mu_);
    auto it = hashes_.find(path);
    if (it != hashes_.end() && it->second.trusted && it->second.sig == *sig) {
      future = it->second.sha256;  // known, or being computed by another request
    } else {
      mine = true;
      future = promise.get_future().share();
      // Taken before hashing: a change after this moment shows in the signature or keeps the
      // file racy.
      const bool racy = std::max(sig->mtime_ns, sig->ctime_ns) > NowNs() - kRacyWindowNs;
      hashes_[path] = HashMemo{*sig, !racy, future};
    }
  }
  if (!mine) return future.get();
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_[kind].files_hashed;
  }
  StatusOr<std::string> sha = absl::InternalError("hashing failed");
  try {
    sha = Sha256OfFile(path);
  } catch (const std::exception& e) {
    sha = absl::InternalError(absl::StrFormat("hashing \"%s\": %s", path, e.what()));
  }
  if (!sha.ok()) {
    std::lock_guard<std::mutex> lock(hash_mu_);
    auto it = hashes_.find(path);
    if (it != hashes_.end() && it->second.sig == *sig) it->second.trusted = false;  // retry later
  }
  promise.set_value(sha);
  return sha;
}

// ---------------------------------------------------------------------------------------------
// The LRU.

template <typename LoadFn>
StatusOr<DataCache::Value> DataCache::Lookup(Kind kind, const std::string& id,
                                             const std::string& key, LoadFn load) {
  std::promise<StatusOr<Value>> promise;
  std::shared_future<StatusOr<Value>> future;
  bool mine = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = index_.find(key); it != index_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);
      ++counters_[kind].hits;
      return it->second->value;
    }
    if (auto it = inflight_.find(key); it != inflight_.end()) {
      future = it->second;
    } else {
      mine = true;
      ++counters_[kind].misses;
      future = promise.get_future().share();
      inflight_.emplace(key, future);
    }
  }
  if (!mine) {
    // Another request is loading this key: share its result.
    StatusOr<Value> value = future.get();
    if (value.ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_[kind].hits;
    }
    return value;
  }

  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<Loaded> loaded = absl::InternalError("not loaded");
  try {
    loaded = load();
  } catch (const std::exception& e) {
    loaded = absl::InternalError(absl::StrFormat("loading %s: %s", id, e.what()));
  }
  StatusOr<Value> result = loaded.ok() ? StatusOr<Value>(loaded->value) : loaded.status();
  {
    std::lock_guard<std::mutex> lock(mu_);
    inflight_.erase(key);
    if (loaded.ok() && !loaded->cache_key.empty()) {
      InsertLocked(kind, id, loaded->cache_key, loaded->value);
    }
  }
  if (loaded.ok()) {
    spdlog::info("data cache: loaded {} {} ({} bytes) in {:.1f} ms",
                 kind == kDataset ? "dataset" : "polar", id, loaded->value.bytes, MsSince(t0));
  }
  promise.set_value(result);
  return result;
}

void DataCache::EraseLocked(std::list<Entry>::iterator it) {
  Counters& c = counters_[it->kind];
  c.bytes -= it->value.bytes;
  --c.entries;
  auto current = current_key_.find({it->kind, it->id});
  if (current != current_key_.end() && current->second == it->key) current_key_.erase(current);
  index_.erase(it->key);
  lru_.erase(it);
}

void DataCache::InsertLocked(Kind kind, const std::string& id, const std::string& key,
                             Value value) {
  if (auto it = index_.find(key); it != index_.end()) EraseLocked(it->second);
  // The previous version of this id is stale now.
  if (auto current = current_key_.find({kind, id}); current != current_key_.end()) {
    if (auto it = index_.find(current->second); it != index_.end()) EraseLocked(it->second);
  }
  Counters& c = counters_[kind];
  c.bytes += value.bytes;
  ++c.entries;
  lru_.push_front(Entry{kind, id, key, std::move(value)});
  index_[key] = lru_.begin();
  current_key_[{kind, id}] = key;
  while (!lru_.empty() && counters_[kDataset].bytes + counters_[kPolar].bytes > memory_cap_) {
    auto victim = std::prev(lru_.end());
    ++counters_[victim->kind].evictions;
    spdlog::info("data cache: evicted {} {} ({} bytes; cap {} bytes)",
                 victim->kind == kDataset ? "dataset" : "polar", victim->id, victim->value.bytes,
                 memory_cap_);
    EraseLocked(victim);
  }
}

CacheStats DataCache::StatsLocked(int kind) const {
  CacheStats s;
  for (int k = 0; k < 2; ++k) {
    if (kind >= 0 && k != kind) continue;
    s.hits += counters_[k].hits;
    s.misses += counters_[k].misses;
    s.evictions += counters_[k].evictions;
    s.files_hashed += counters_[k].files_hashed;
    s.scans += counters_[k].scans;
    s.bytes += counters_[k].bytes;
    s.entries += counters_[k].entries;
  }
  return s;
}

CacheStats DataCache::Stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return StatsLocked(-1);
}

CacheStats DataCache::DatasetStats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return StatsLocked(kDataset);
}

CacheStats DataCache::PolarStats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return StatsLocked(kPolar);
}

// ---------------------------------------------------------------------------------------------
// Datasets.

std::vector<std::pair<DatasetManifest, std::string>> DataCache::ScanManifests() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_[kDataset].scans;
  }
  const std::vector<std::string> paths = DatasetManifestPaths(data_dir_);

  std::vector<std::pair<DatasetManifest, std::string>> out;
  std::lock_guard<std::mutex> lock(manifest_mu_);
  std::map<std::string, ManifestMemo> next;  // drops the memos of vanished files
  for (const std::string& path : paths) {
    StatusOr<FileSig> sig = Stat(path);
    if (!sig.ok()) continue;
    auto it = manifests_.find(path);
    if (it != manifests_.end() && it->second.trusted && it->second.sig == *sig) {
      next.emplace(path, std::move(it->second));
      continue;
    }
    const bool racy = std::max(sig->mtime_ns, sig->ctime_ns) > NowNs() - kRacyWindowNs;
    ManifestMemo memo{*sig, !racy, absl::UnknownError("unread")};
    if (static_cast<size_t>(sig->size) > kMaxManifestBytes) {
      memo.manifest = InvalidArgument("dataset manifest \"%s\" is larger than 1 MiB", path);
    } else {
      std::ifstream in(path, std::ios::binary);
      const std::string text((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
      memo.manifest = ParseDatasetManifest(text, path);
    }
    if (!memo.manifest.ok()) {
      spdlog::warn("data cache: ignoring dataset manifest {}: {}", path,
                   std::string(memo.manifest.status().message()));
    }
    next.emplace(path, std::move(memo));
  }
  manifests_.swap(next);
  std::set<std::string> seen;
  for (const auto& [path, memo] : manifests_) {
    if (memo.manifest.ok() && seen.insert(memo.manifest->id).second) {
      out.emplace_back(*memo.manifest, path);
    }
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.first.id < b.first.id; });
  return out;
}

std::vector<DatasetInfo> DataCache::ListDatasets() {
  std::vector<DatasetInfo> out;
  for (auto& [m, path] : ScanManifests()) {
    out.push_back(DatasetInfo{m.id, m.description, m.licence, m.attribution, path, m.files});
  }
  return out;
}

StatusOr<std::shared_ptr<const Dataset>> DataCache::GetDataset(const std::string& id) {
  if (!IsId(id)) return BadId("dataset", id);
  const std::string weather_dir = (fs::path(data_dir_) / "weather").string();
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  std::shared_ptr<const DatasetProbe> probe = QuickProbe(id, weather_dir, now);
  if (!probe) {
    StatusOr<std::shared_ptr<const DatasetProbe>> full = FullProbe(id, weather_dir, now);
    if (!full.ok()) return full.status();
    if ((*full)->key.empty()) {
      // A file is missing or unreadable: let the loader say so (nothing is cached).
      {
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_[kDataset].misses;
      }
      return Dataset::FromManifest((*full)->manifest_path);
    }
    probe = *std::move(full);
  }
  return LoadProbed(id, *probe);
}

// The quick check: the folder, the manifest and the files as they were at the last full lookup
// of this id (a probe is only kept for files older than the racy window).
std::shared_ptr<const DataCache::DatasetProbe> DataCache::QuickProbe(const std::string& id,
                                                                     const std::string& weather_dir,
                                                                     int64_t now) {
  std::shared_ptr<const DatasetProbe> probe;
  {
    std::lock_guard<std::mutex> lock(probe_mu_);
    if (auto it = probes_.find(id);
        it != probes_.end() && now - it->second->scanned_ns < rescan_ns_.load()) {
      probe = it->second;  // shared: no copy of the manifest per request
    }
  }
  if (!probe) return nullptr;
  auto same = [](const std::string& path, const FileSig& sig, bool dir) {
    StatusOr<FileSig> now_sig = Stat(path, dir);
    return now_sig.ok() && *now_sig == sig;
  };
  bool fresh =
      same(weather_dir, probe->dir, true) && same(probe->manifest_path, probe->manifest_sig, false);
  for (size_t i = 0; fresh && i < probe->resolved.size(); ++i) {
    fresh = same(probe->resolved[i], probe->file_sigs[i], false);
  }
  return fresh ? probe : nullptr;
}

// The full lookup: the folder's signature first (a change after it shows next time), then the
// listing, the manifest's files resolved, and every file's hash.
StatusOr<std::shared_ptr<const DataCache::DatasetProbe>> DataCache::FullProbe(
    const std::string& id, const std::string& weather_dir, int64_t now) {
  auto made = std::make_shared<DatasetProbe>();
  DatasetProbe& full = *made;
  full.scanned_ns = now;
  StatusOr<FileSig> dir_sig = Stat(weather_dir, true);
  const auto manifests = ScanManifests();
  const DatasetManifest* manifest = nullptr;
  std::vector<std::string> ids;
  for (const auto& [m, path] : manifests) {
    ids.push_back(m.id);
    if (m.id == id) {
      manifest = &m;
      full.manifest_path = path;
    }
  }
  if (manifest == nullptr) {
    std::lock_guard<std::mutex> lock(probe_mu_);
    probes_.erase(id);
    return absl::NotFoundError(
        absl::StrFormat("dataset '%s' is not known; known datasets (in %s/weather): %s", id,
                        data_dir_, ids.empty() ? std::string("none") : absl::StrJoin(ids, ", ")));
  }
  full.manifest = *manifest;

  // The content key: id, manifest hash, file hashes (remembered by stat signature).
  StatusOr<std::string> manifest_sha = FileSha256(full.manifest_path, kDataset, &full.manifest_sig);
  full.resolved = ResolveFiles(full.manifest_path, *manifest);
  bool keyed = manifest_sha.ok();
  if (keyed) {
    full.manifest_sha = *manifest_sha;
    full.key = absl::StrCat("dataset:", id, "|", *manifest_sha);
  }
  for (size_t i = 0; keyed && i < full.resolved.size(); ++i) {
    FileSig sig;
    StatusOr<std::string> sha = FileSha256(full.resolved[i], kDataset, &sig);
    keyed = sha.ok();
    if (keyed) {
      absl::StrAppend(&full.key, "|", *sha);
      full.file_sigs.push_back(sig);
    }
  }
  // Remembered only when keyed and nothing is within the racy window (a change in the same
  // timestamp tick would otherwise keep the signatures).
  const int64_t racy_after = NowNs() - kRacyWindowNs;
  auto quiet = [&](const FileSig& sig) {
    return std::max(sig.mtime_ns, sig.ctime_ns) <= racy_after;
  };
  bool keep = keyed && dir_sig.ok() && quiet(*dir_sig) && quiet(full.manifest_sig);
  for (const FileSig& sig : full.file_sigs) keep = keep && quiet(sig);
  if (!keyed) full.key.clear();
  std::lock_guard<std::mutex> lock(probe_mu_);
  if (keep) {
    full.dir = *dir_sig;
    probes_[id] = made;
  } else {
    probes_.erase(id);
  }
  return std::shared_ptr<const DatasetProbe>(std::move(made));
}

// The dataset under the probe's key, cached under the hashes of what was actually read.
StatusOr<std::shared_ptr<const Dataset>> DataCache::LoadProbed(const std::string& id,
                                                               const DatasetProbe& probe) {
  auto load = [&]() -> StatusOr<Loaded> {
    StatusOr<std::shared_ptr<const Dataset>> d = Dataset::FromManifest(probe.manifest_path);
    if (!d.ok()) return d.status();
    Loaded loaded;
    loaded.value.dataset = *d;
    loaded.value.bytes = (*d)->MemoryBytes() + sizeof(Dataset);
    // Cache under the hashes of what was actually read (the loader hashes every file it
    // reads); if the manifest changed under us, do not cache at all.
    const std::vector<DatasetFile>& files = (*d)->files();
    bool same =
        SameManifest((*d)->manifest(), probe.manifest) && files.size() == probe.resolved.size();
    std::string actual = absl::StrCat("dataset:", id, "|", probe.manifest_sha);
    for (size_t i = 0; same && i < files.size(); ++i) {
      same = files[i].path == probe.resolved[i];
      absl::StrAppend(&actual, "|", files[i].sha256);
    }
    if (same) loaded.cache_key = actual;
    return loaded;
  };
  StatusOr<Value> value = Lookup(kDataset, id, probe.key, load);
  if (!value.ok()) return value.status();
  return value->dataset;
}

// ---------------------------------------------------------------------------------------------
// Polars.

std::string DataCache::PolarPath(const std::string& id, bool* shipped) const {
  std::error_code ec;
  const fs::path shipped_path = fs::path(data_dir_) / "polars" / (id + ".csv");
  if (fs::is_regular_file(shipped_path, ec)) {
    *shipped = true;
    return shipped_path.string();
  }
  *shipped = false;
  if (user_polar_dir_.empty()) return "";
  const fs::path user_path = fs::path(user_polar_dir_) / (id + ".csv");
  if (fs::is_regular_file(user_path, ec)) return user_path.string();
  return "";
}

std::vector<PolarInfo> DataCache::ListPolars() {
  std::vector<PolarInfo> out;
  std::set<std::string> shipped;
  for (const PolarEntry& e : ::wxroute::ListPolars(data_dir_)) {
    if (!IsId(e.id)) continue;
    shipped.insert(e.id);
    out.push_back(PolarInfo{e.id, e.path, true});
  }
  if (!user_polar_dir_.empty()) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(user_polar_dir_, ec)) {
      std::error_code type_ec;
      const std::string id = entry.path().stem().string();
      if (entry.path().extension() == ".csv" && entry.is_regular_file(type_ec) && IsId(id) &&
          !shipped.count(id)) {
        out.push_back(PolarInfo{id, entry.path().string(), false});
      }
    }
  }
  std::sort(out.begin(), out.end(),
            [](const PolarInfo& a, const PolarInfo& b) { return a.id < b.id; });
  return out;
}

StatusOr<PolarHandle> DataCache::GetPolar(const std::string& id) {
  if (!IsId(id)) return BadId("polar", id);
  bool shipped = false;
  const std::string path = PolarPath(id, &shipped);
  if (path.empty()) {
    std::vector<std::string> ids;
    for (const PolarInfo& p : ListPolars()) ids.push_back(p.id);
    return absl::NotFoundError(
        absl::StrFormat("polar '%s' is not known; known polars: %s", id,
                        ids.empty() ? std::string("none") : absl::StrJoin(ids, ", ")));
  }
  FileSig sig;
  StatusOr<std::string> sha = FileSha256(path, kPolar, &sig);
  if (!sha.ok()) return sha.status();
  const std::string key = absl::StrCat("polar:", id, "|", *sha);
  auto load = [&]() -> StatusOr<Loaded> {
    StatusOr<Polar> polar = ReadPolarFile(path);
    if (!polar.ok()) return polar.status();
    Loaded loaded;
    loaded.value.bytes = PolarBytes(*polar);
    loaded.value.polar = PolarHandle{std::make_shared<const Polar>(*std::move(polar)), *sha, id};
    // Cache only if the file did not change between hashing and reading it.
    StatusOr<FileSig> after = Stat(path);
    if (after.ok() && *after == sig) loaded.cache_key = key;
    return loaded;
  };
  StatusOr<Value> value = Lookup(kPolar, id, key, load);
  if (!value.ok()) return value.status();
  return value->polar;
}

Status DataCache::PutPolar(const std::string& id, const std::string& text) {
  if (!IsId(id)) return BadId("polar", id);
  if (text.size() > max_polar_bytes_) {
    return InvalidArgument("polar '%s' is %d bytes; the limit is %d bytes", id, text.size(),
                           max_polar_bytes_);
  }
  std::error_code ec;
  if (fs::exists(fs::path(data_dir_) / "polars" / (id + ".csv"), ec)) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "polar '%s' is a shipped polar and cannot be replaced; store it under another id", id));
  }
  if (user_polar_dir_.empty()) {
    return absl::FailedPreconditionError("this server has no user polar directory configured");
  }
  const std::string source = id + ".csv";
  const PolarLintReport report = LintPolarText(text, source);
  if (!report.ok()) {
    std::vector<std::string> lines;
    for (const PolarDefect& d : report.defects) {
      lines.push_back(absl::StrFormat("%d:%d: %s", d.line, d.column, d.message));
    }
    return InvalidArgument("polar '%s' has %d defect%s:\n%s", id, report.defects.size(),
                           report.defects.size() == 1 ? "" : "s", absl::StrJoin(lines, "\n"));
  }
  if (StatusOr<Polar> parsed = ParsePolarText(text, source); !parsed.ok()) {
    return parsed.status();  // the linter and the parser agree; this is a safety net
  }

  // Atomically: a unique temporary file in the same folder, fsync, rename over the target,
  // fsync the folder.
  fs::create_directories(user_polar_dir_, ec);
  if (ec) {
    return absl::InternalError(absl::StrFormat("cannot create the user polar directory %s: %s",
                                               user_polar_dir_, ec.message()));
  }
  const std::string final_path = (fs::path(user_polar_dir_) / source).string();
  const std::string temp_path =
      (fs::path(user_polar_dir_) /
       absl::StrCat(".", source, ".tmp-", ::getpid(), "-", put_serial_.fetch_add(1)))
          .string();
  const int fd = ::open(temp_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    return absl::InternalError(
        absl::StrFormat("cannot create \"%s\": %s", temp_path, ErrnoText(err)));
  }
  Status written = WriteAll(fd, text);
  if (written.ok() && ::fsync(fd) != 0) written = absl::InternalError(ErrnoText(errno));
  if (::close(fd) != 0 && written.ok()) written = absl::InternalError(ErrnoText(errno));
  if (written.ok() && ::rename(temp_path.c_str(), final_path.c_str()) != 0) {
    written = absl::InternalError(ErrnoText(errno));
  }
  if (!written.ok()) {
    ::unlink(temp_path.c_str());
    return absl::InternalError(absl::StrFormat("cannot write polar '%s' to \"%s\": %s", id,
                                               final_path, std::string(written.message())));
  }
  if (const int dir_fd = ::open(user_polar_dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
      dir_fd >= 0) {
    ::fsync(dir_fd);  // best effort: the rename is durable once the folder is synced
    ::close(dir_fd);
  }
  spdlog::info("data cache: stored polar {} ({} bytes) at {}", id, text.size(), final_path);
  return absl::OkStatus();
}

StatusOr<ResolvedPolar> DataCacheResolver::FindPolar(const std::string& id) {
  auto h = cache_->GetPolar(id);
  if (!h.ok()) return h.status();
  return ResolvedPolar{h->polar, id, h->sha256};
}

StatusOr<std::shared_ptr<const Dataset>> DataCacheResolver::FindDataset(const std::string& id) {
  return cache_->GetDataset(id);
}

}  // namespace wxroute::server
