// The server's forecast refresh (--refresh FILE, docs/forecast-download.md): a configured
// `weather fetch` of the latest run, repeated on a schedule. Each new run becomes a new dataset
// version <alias>-YYYYMMDDHH in <data_dir>/weather, published atomically by the fetch; then the
// alias manifest <alias>.json (the id requests name) is replaced atomically by a copy naming the
// new version's files, with "version" set to the version's id. Requests that already hold the
// previous version keep it (DataCache hands out shared_ptrs; the files stay on disk, see below).
//
// Eviction policy: the newest `keep` versions (at least 2) stay on disk; older ones are deleted
// (manifest first, then files) after the alias has moved on. A request that read the alias just
// before it moved loads the previous version, which is always among those kept.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "client/fetch/fetcher.h"
#include "core/common/status.h"

namespace wxroute::server {

struct RefreshConfig {
  std::string alias;             // the dataset id requests use ("gfs-latest")
  fetch::FetchRequest request;   // run: latest; out_dir and id_prefix are set by the refresher
  int64_t every_seconds = 3600;  // 1-86400
  int keep = 3;                  // 2-100 versions kept on disk
};

// Reads the refresh configuration (JSON; keys alias, model, steps, vars, bbox, grib_filter,
// member, every_seconds, keep, probe_cycles, probe_from, url, inventory_url, filter_url,
// retries, backoff_seconds, stall_seconds). Unknown keys and bad values name the key.
StatusOr<RefreshConfig> LoadRefreshConfig(const std::string& path);

// What one refresh did.
struct RefreshResult {
  bool new_version = false;
  std::string version;  // the alias's version after the refresh
  std::vector<std::string> evicted;
};

class ForecastRefresher {
 public:
  ForecastRefresher(RefreshConfig config, std::string weather_dir);
  ~ForecastRefresher();  // stops the schedule (a fetch in progress finishes first)
  ForecastRefresher(const ForecastRefresher&) = delete;
  ForecastRefresher& operator=(const ForecastRefresher&) = delete;

  // One refresh now, on the caller's thread (the schedule calls this too).
  StatusOr<RefreshResult> RefreshOnce();
  // Starts refreshing now and every every_seconds on a thread of its own.
  void StartSchedule();

 private:
  Status PublishAlias(const std::string& version_manifest, const std::string& version);
  std::vector<std::string> Evict(const std::string& current);

  const RefreshConfig config_;
  const std::string weather_dir_;
  std::mutex refresh_mu_;  // one refresh at a time
  std::mutex mu_;          // guards stop_
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace wxroute::server
