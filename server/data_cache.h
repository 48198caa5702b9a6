// The server's cache of weather datasets and polars, loaded on first use and kept in one LRU
// under a memory cap.
//
// Ids only: a dataset id names a manifest in <data_dir>/weather/*.json (by its "id" field, as
// LoadDataset does), a polar id <data_dir>/polars/<id>.csv (shipped) or <user_polar_dir>/<id>.csv
// (stored by PutPolar). Paths are never accepted, so a request cannot make the server read an
// arbitrary file. Ids are 1-64 characters of [A-Za-z0-9_-].
//
// Entries are keyed by content: a dataset by its id, its manifest's SHA-256 and its files'
// SHA-256s; a polar by its id and its file's SHA-256. A file changed on disk is therefore
// reloaded, never served stale. Hashing a big file on every lookup would be too slow, so each
// file's hash is remembered with the file's stat signature (device, inode, size, mtime and ctime
// in nanoseconds) and recomputed only when that changes. As in git's "racy" check, a hash is
// not trusted while the file's timestamps are within 2 s of when it was hashed (a same-size
// rewrite inside one timestamp tick would otherwise go unseen): such a file is re-hashed on
// each lookup until it has been quiet for 2 s.
//
// GetDataset lists <data_dir>/weather and canonicalises the manifest's paths only when it must:
// it remembers, per id, the stat signatures of the weather folder, the manifest and the
// dataset's files (once all of them are older than the 2 s window) and the key they gave, and
// while all of these are unchanged, and the last full scan for that id is less than
// kDefaultRescanMs old, it stats only those few files. A file replaced, edited or touched, or a
// manifest added to or removed from the folder, changes a signature and takes the full path;
// any other change (another manifest edited in place to claim the id) shows within
// kDefaultRescanMs (set_dataset_rescan_ms).
//
// The memory cap counts Dataset::MemoryBytes() (plus the object) for datasets and the table's
// size for polars. When an insertion takes the total over the cap, least recently used entries
// are evicted (the new entry too, last, if it alone is over the cap: it is still returned).
// Eviction drops the cache's reference only; a request holding a shared_ptr keeps its data
// alive. A new version of an id replaces the old one in the cache (not counted as an eviction).
//
// Thread safety: every member function may be called from any thread. Concurrent first
// requests for the same key load it once: the others wait for that load (a per-key
// std::shared_future) and share its result, success or error. Failed loads are not cached.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/common/status.h"
#include "core/polar/polar.h"
#include "core/router/data_resolver.h"
#include "core/weather/dataset.h"

namespace wxroute::server {

// A cached polar and what identifies it.
struct PolarHandle {
  std::shared_ptr<const Polar> polar;
  std::string sha256;  // of the file it was read from, lower-case hex
  std::string id;
};

// A dataset manifest found in <data_dir>/weather (not loaded).
struct DatasetInfo {
  std::string id;
  std::string description;
  std::string licence;
  std::string attribution;
  std::string manifest_path;
  std::vector<DatasetFileEntry> files;  // as the manifest lists them
};

struct PolarInfo {
  std::string id;
  std::string path;
  bool shipped = false;  // in <data_dir>/polars (read-only through the API); else a user polar
};

struct CacheStats {
  uint64_t hits = 0;          // lookups answered from the cache or from another request's load
  uint64_t misses = 0;        // loads started (failed ones included)
  uint64_t evictions = 0;     // entries dropped to keep under the memory cap
  size_t bytes = 0;           // held now
  size_t entries = 0;         // held now
  uint64_t files_hashed = 0;  // SHA-256s computed to key lookups (remembered ones not counted)
  uint64_t scans = 0;         // listings of <data_dir>/weather (ListDatasets, GetDataset)
};

class DataCache {
 public:
  static constexpr size_t kDefaultMaxPolarBytes = 256 * 1024;
  // How long GetDataset's quick check of an id is used before its next full scan.
  static constexpr int64_t kDefaultRescanMs = 1000;

  // `data_dir` holds the shipped weather/ and polars/; `user_polar_dir` is where PutPolar
  // stores polars (created on first use; empty: PutPolar is refused); `memory_cap_bytes` bounds
  // what the cache keeps; `max_polar_bytes` bounds a PutPolar text.
  DataCache(std::string data_dir, std::string user_polar_dir, size_t memory_cap_bytes,
            size_t max_polar_bytes = kDefaultMaxPolarBytes);

  DataCache(const DataCache&) = delete;
  DataCache& operator=(const DataCache&) = delete;

  // The dataset with this id, from the cache or loaded (and cached). InvalidArgument for a
  // malformed id, NotFound (listing the known ids) for an unknown one, else Dataset's errors.
  StatusOr<std::shared_ptr<const Dataset>> GetDataset(const std::string& id);

  // The polar with this id (shipped first, then the user's), from the cache or loaded.
  // InvalidArgument for a malformed id or a defective file, NotFound (listing the known ids)
  // for an unknown one.
  StatusOr<PolarHandle> GetPolar(const std::string& id);

  // Validates `text` as a polar and stores it as <user_polar_dir>/<id>.csv, atomically (a
  // temporary file in the same folder, fsync, rename), replacing an earlier user polar of that
  // id; the next GetPolar(id) serves it. InvalidArgument for a malformed id, a text over
  // max_polar_bytes, or a text with defects (the message lists every defect as
  // "LINE:COL: message", one per line); FailedPrecondition for the id of a shipped polar or when
  // no user polar directory is configured; Internal when the file cannot be written.
  Status PutPolar(const std::string& id, const std::string& text);

  // The dataset manifests in <data_dir>/weather, sorted by id. Manifests that do not parse are
  // left out (and logged); of two manifests with the same id the first by file name is used.
  std::vector<DatasetInfo> ListDatasets();
  // Shipped and user polars with valid ids, sorted by id; a user polar with a shipped polar's
  // id is hidden by it.
  std::vector<PolarInfo> ListPolars();

  // Counters for everything, datasets only, polars only (snapshots).
  CacheStats Stats() const;
  CacheStats DatasetStats() const;
  CacheStats PolarStats() const;

  // What a polar counts against the memory cap, bytes.
  static size_t PolarBytes(const Polar& polar);

  // The full scan's interval (see the file comment); 0: every GetDataset scans (0 to 1 day).
  void set_dataset_rescan_ms(int64_t ms) {
    rescan_ns_.store(std::clamp<int64_t>(ms, 0, 86'400'000) * 1'000'000);
  }

  const std::string& data_dir() const { return data_dir_; }
  const std::string& user_polar_dir() const { return user_polar_dir_; }
  size_t memory_cap_bytes() const { return memory_cap_; }

 private:
  enum Kind { kDataset = 0, kPolar = 1 };

  // A file's stat signature; see the file comment.
  struct FileSig {
    uint64_t dev = 0, ino = 0;
    int64_t size = 0, mtime_ns = 0, ctime_ns = 0;
    bool operator==(const FileSig&) const = default;
  };

  // What an entry holds: a dataset or a polar.
  struct Value {
    std::shared_ptr<const Dataset> dataset;
    PolarHandle polar;
    size_t bytes = 0;
  };
  // A load's result: the value, and the key to cache it under (empty: do not cache).
  struct Loaded {
    Value value;
    std::string cache_key;
  };
  struct Entry {
    Kind kind;
    std::string id;
    std::string key;
    Value value;
  };
  struct Counters {
    uint64_t hits = 0, misses = 0, evictions = 0, files_hashed = 0, scans = 0;
    size_t bytes = 0, entries = 0;
  };
  struct HashMemo {
    FileSig sig;
    bool trusted = false;  // false while racy: the next lookup re-hashes
    std::shared_future<StatusOr<std::string>> sha256;
  };
  struct ManifestMemo {
    FileSig sig;
    bool trusted = false;
    StatusOr<DatasetManifest> manifest;
  };

  // What GetDataset remembers of an id's last full lookup (see the file comment).
  struct DatasetProbe {
    int64_t scanned_ns = 0;  // steady clock
    FileSig dir, manifest_sig;
    std::vector<FileSig> file_sigs;
    std::string manifest_path;
    DatasetManifest manifest;
    std::vector<std::string> resolved;
    std::string manifest_sha;
    std::string key;
  };

  // GetDataset's phases: the last full lookup of `id` if its folder, manifest and files are
  // unchanged (else null); a full lookup (NotFound listing the known ids; a probe with an empty
  // key when a file is missing or unreadable, which is then loaded uncached); the load under the
  // probe's key.
  std::shared_ptr<const DatasetProbe> QuickProbe(const std::string& id,
                                                 const std::string& weather_dir, int64_t now);
  StatusOr<std::shared_ptr<const DatasetProbe>> FullProbe(const std::string& id,
                                                          const std::string& weather_dir,
                                                          int64_t now);
  StatusOr<std::shared_ptr<const Dataset>> LoadProbed(const std::string& id,
                                                      const DatasetProbe& probe);

  // The signature of a file (a regular file unless `dir`).
  static StatusOr<FileSig> Stat(const std::string& path, bool dir = false);
  // The SHA-256 of a file, remembered by stat signature; `sig` gets the signature it is for.
  // A computed hash counts in `kind`'s files_hashed.
  StatusOr<std::string> FileSha256(const std::string& path, Kind kind, FileSig* sig);
  // The valid manifests in <data_dir>/weather as (manifest, path), sorted by id, first file
  // name winning for a repeated id; parsed again only when a file's signature changes.
  std::vector<std::pair<DatasetManifest, std::string>> ScanManifests();
  // The file of a polar id ("" if none) and whether it is shipped.
  std::string PolarPath(const std::string& id, bool* shipped) const;

  // The value under `key`: cached, another request's load in progress, or loaded by `load`.
  template <typename LoadFn>
  StatusOr<Value> Lookup(Kind kind, const std::string& id, const std::string& key, LoadFn load);
  // Caches `value` under `key` as the current version of (kind, id), then evicts to the cap.
  // mu_ must be held.
  void InsertLocked(Kind kind, const std::string& id, const std::string& key, Value value);
  void EraseLocked(std::list<Entry>::iterator it);
  CacheStats StatsLocked(int kind) const;

  const std::string data_dir_;
  const std::string user_polar_dir_;
  const size_t memory_cap_;
  const size_t max_polar_bytes_;

  mutable std::mutex mu_;  // guards the LRU, the in-flight loads and the counters
  std::list<Entry> lru_;   // most recently used first
  std::unordered_map<std::string, std::list<Entry>::iterator> index_;
  std::map<std::pair<int, std::string>, std::string> current_key_;  // (kind, id) -> key
  std::unordered_map<std::string, std::shared_future<StatusOr<Value>>> inflight_;
  Counters counters_[2];

  std::mutex hash_mu_;
  std::unordered_map<std::string, HashMemo> hashes_;  // by path

  std::mutex manifest_mu_;
  std::map<std::string, ManifestMemo> manifests_;  // by path

  std::mutex probe_mu_;
  std::map<std::string, std::shared_ptr<const DatasetProbe>> probes_;  // by dataset id

  std::atomic<int64_t> rescan_ns_{kDefaultRescanMs * 1'000'000};

  std::atomic<uint64_t> put_serial_{0};  // makes PutPolar's temporary file names unique
};

// The cache as the API layer's resolver: polars and datasets by id only (never a path).
class DataCacheResolver : public DataResolver {
 public:
  explicit DataCacheResolver(DataCache* cache) : cache_(cache) {}
  StatusOr<ResolvedPolar> FindPolar(const std::string& id) override;
  StatusOr<std::shared_ptr<const Dataset>> FindDataset(const std::string& id) override;

 private:
  DataCache* cache_;
};

}  // namespace wxroute::server
