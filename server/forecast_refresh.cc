#include "server/forecast_refresh.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <type_traits>

#include "absl/strings/str_join.h"
#include "nlohmann/json.hpp"
#include "spdlog/spdlog.h"

namespace wxroute::server {
namespace fs = std::filesystem;
namespace {

StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("cannot read \"%s\"", path));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

StatusOr<RefreshConfig> LoadRefreshConfig(const std::string& path) {
  auto text = ReadText(path);
  if (!text.ok())
    return absl::NotFoundError(absl::StrFormat("--refresh: %s", text.status().message()));
  const nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return InvalidArgument("--refresh %s must be a JSON object (docs/forecast-download.md)", path);
  }
  RefreshConfig c;
  std::string model = "gfs-0p25", steps = "0-120/3", vars = "wind", bbox, probe_from;
  std::string url, inventory_url, filter_url;
  int member = -1;
  for (const auto& [key, v] : j.items()) {
    const auto want_string = [&](std::string* out) -> Status {
      if (!v.is_string())
        return InvalidArgument("--refresh %s: \"%s\" must be a string", path, key);
      *out = v.get<std::string>();
      return absl::OkStatus();
    };
    const auto want_number = [&](auto* out, double lo, double hi) -> Status {
      if (!v.is_number() || v.get<double>() < lo || v.get<double>() > hi) {
        return InvalidArgument("--refresh %s: \"%s\" must be a number from %g to %g", path, key, lo,
                               hi);
      }
      *out = static_cast<std::remove_pointer_t<decltype(out)>>(v.get<double>());
      return absl::OkStatus();
    };
    Status s;
    if (key == "alias")
      s = want_string(&c.alias);
    else if (key == "model")
      s = want_string(&model);
    else if (key == "steps")
      s = want_string(&steps);
    else if (key == "vars")
      s = want_string(&vars);
    else if (key == "bbox")
      s = want_string(&bbox);
    else if (key == "probe_from")
      s = want_string(&probe_from);
    else if (key == "url")
      s = want_string(&url);
    else if (key == "inventory_url")
      s = want_string(&inventory_url);
    else if (key == "filter_url")
      s = want_string(&filter_url);
    else if (key == "grib_filter") {
      if (!v.is_boolean())
        return InvalidArgument("--refresh %s: \"grib_filter\" must be true or false", path);
      c.request.grib_filter = v.get<bool>();
    } else if (key == "member")
      s = want_number(&member, 0, 50);
    else if (key == "every_seconds")
      s = want_number(&c.every_seconds, 1, 86400);
    else if (key == "keep")
      s = want_number(&c.keep, 2, 100);
    else if (key == "probe_cycles")
      s = want_number(&c.request.probe_cycles, 1, 40);
    else if (key == "retries")
      s = want_number(&c.request.http.retries, 0, 20);
    else if (key == "backoff_seconds")
      s = want_number(&c.request.http.backoff_seconds, 0, 60);
    else if (key == "stall_seconds")
      s = want_number(&c.request.http.stall_seconds, 1, 3600);
    else {
      return InvalidArgument(
          "--refresh %s: key \"%s\" is not known; use alias, model, steps, vars, bbox, "
          "grib_filter, member, every_seconds, keep, probe_cycles, probe_from, url, "
          "inventory_url, filter_url, retries, backoff_seconds, stall_seconds",
          path, key);
    }
    if (!s.ok()) return s;
  }
  if (c.alias.empty() || c.alias.size() > 48 ||
      !std::all_of(c.alias.begin(), c.alias.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_';
      })) {
    return InvalidArgument(
        "--refresh %s: \"alias\" (the dataset id requests use) is required: 1-48 letters, "
        "digits, '-' or '_'",
        path);
  }
  auto m = fetch::FindModel(model);
  if (!m.ok()) return InvalidArgument("--refresh %s: %s", path, m.status().message());
  c.request.model = *m;
  if (!url.empty()) fetch::SetDataUrl(&c.request.model, url);
  if (!inventory_url.empty()) c.request.model.sources.inventory = inventory_url;
  if (!filter_url.empty()) c.request.model.sources.filter = filter_url;
  auto st = fetch::ParseSteps(steps);
  if (!st.ok()) return InvalidArgument("--refresh %s: %s", path, st.status().message());
  c.request.steps = *st;
  auto vs = fetch::ParseVariables(vars, c.request.model);
  if (!vs.ok()) return InvalidArgument("--refresh %s: %s", path, vs.status().message());
  c.request.variables = *vs;
  if (!bbox.empty()) {
    auto b = fetch::ParseBoundingBox(bbox);
    if (!b.ok()) return InvalidArgument("--refresh %s: %s", path, b.status().message());
    c.request.bbox = *b;
  }
  if (!probe_from.empty()) {
    auto r = fetch::ParseRun(probe_from);
    if (!r.ok()) return InvalidArgument("--refresh %s: probe_from: %s", path, r.status().message());
    c.request.probe_from = *r;
  }
  if (member >= 0) c.request.member = member;
  c.request.id_prefix = c.alias;
  return c;
}

ForecastRefresher::ForecastRefresher(RefreshConfig config, std::string weather_dir)
    : config_(std::move(config)), weather_dir_(std::move(weather_dir)) {}

ForecastRefresher::~ForecastRefresher() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Status ForecastRefresher::PublishAlias(const std::string& version_manifest,
                                       const std::string& version) {
  auto text = ReadText(version_manifest);
  if (!text.ok()) return text.status();
  nlohmann::json m = nlohmann::json::parse(*text, nullptr, false);
  if (m.is_discarded() || !m.is_object()) {
    return absl::DataLossError(absl::StrFormat("%s is not a JSON manifest", version_manifest));
  }
  m["id"] = config_.alias;
  m["version"] = version;
  m["description"] = absl::StrFormat("%s (the newest refreshed version: %s)",
                                     m.value("description", std::string()), version);
  const std::string final_path = weather_dir_ + "/" + config_.alias + ".json";
  const std::string tmp = weather_dir_ + "/." + config_.alias + ".json.tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << m.dump(2) << "\n";
    if (!out.flush()) return absl::InternalError(absl::StrFormat("cannot write %s", tmp));
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) {
    return absl::InternalError(
        absl::StrFormat("cannot rename %s to %s: %s", tmp, final_path, ec.message()));
  }
  return absl::OkStatus();
}

std::vector<std::string> ForecastRefresher::Evict(const std::string& current) {
  // Versions are <alias>-YYYYMMDDHH[-mNN].json: their names sort by run.
  std::vector<std::string> versions;
  std::error_code ec;
  const std::string prefix = config_.alias + "-";
  for (const auto& e : fs::directory_iterator(weather_dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (!name.starts_with(prefix) || !name.ends_with(".json")) continue;
    const std::string id = name.substr(0, name.size() - 5);
    const std::string run = id.substr(prefix.size());
    if (run.size() < 10 || !std::all_of(run.begin(), run.begin() + 10,
                                        [](char ch) { return ch >= '0' && ch <= '9'; })) {
      continue;
    }
    versions.push_back(id);
  }
  std::sort(versions.rbegin(), versions.rend());
  std::vector<std::string> evicted;
  for (size_t i = size_t(config_.keep); i < versions.size(); ++i) {
    if (versions[i] == current) continue;
    fs::remove(weather_dir_ + "/" + versions[i] + ".json", ec);  // no new request finds it
    fs::remove_all(weather_dir_ + "/" + versions[i], ec);
    evicted.push_back(versions[i]);
  }
  return evicted;
}

StatusOr<RefreshResult> ForecastRefresher::RefreshOnce() {
  std::lock_guard<std::mutex> one_at_a_time(refresh_mu_);
  fetch::FetchRequest req = config_.request;
  req.out_dir = weather_dir_;
  RefreshResult result;
  auto report = fetch::Fetch(req, nullptr);
  std::string version_manifest;
  if (report.ok()) {
    result.new_version = true;
    result.version = report->id;
    version_manifest = report->manifest_path;
  } else if (report.status().code() == absl::StatusCode::kAlreadyExists) {
    // The latest run is here already: nothing new (the alias is republished if it is missing).
    const std::string alias_path = weather_dir_ + "/" + config_.alias + ".json";
    auto alias = ReadText(alias_path);
    if (alias.ok()) {
      const nlohmann::json m = nlohmann::json::parse(*alias, nullptr, false);
      if (!m.is_discarded() && m.is_object()) result.version = m.value("version", std::string());
      return result;
    }
    return report.status();
  } else {
    return report.status();
  }
  if (Status s = PublishAlias(version_manifest, result.version); !s.ok()) return s;
  result.evicted = Evict(result.version);
  return result;
}

void ForecastRefresher::StartSchedule() {
  thread_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(mu_);
    while (!stop_) {
      lock.unlock();
      auto r = RefreshOnce();
      if (!r.ok()) {
        spdlog::warn("refresh {}: {}", config_.alias, std::string(r.status().message()));
      } else if (r->new_version) {
        spdlog::info("refresh {}: new version {} (evicted: {})", config_.alias, r->version,
                     r->evicted.empty() ? std::string("none") : absl::StrJoin(r->evicted, ", "));
      }
      lock.lock();
      cv_.wait_for(lock, std::chrono::seconds(config_.every_seconds), [this] { return stop_; });
    }
  });
}

}  // namespace wxroute::server
