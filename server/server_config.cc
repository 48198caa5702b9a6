#include "server/server_config.h"

#include <fstream>

#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"
#include "store/store_url.h"

namespace wxroute::server {
namespace {

Status SetString(const nlohmann::json& v, const std::string& key, std::string* out) {
  if (!v.is_string()) return InvalidArgument("config key \"%s\" must be a string", key);
  *out = v.get<std::string>();
  return absl::OkStatus();
}

template <typename T>
Status SetInt(const nlohmann::json& v, const std::string& key, T* out) {
  if (!v.is_number_integer()) return InvalidArgument("config key \"%s\" must be an integer", key);
  *out = v.get<T>();
  return absl::OkStatus();
}

bool ValidListen(const std::string& s) {
  const size_t colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= s.size()) return false;
  const std::string port = s.substr(colon + 1);
  if (port.find_first_not_of("0123456789") != std::string::npos || port.size() > 5) return false;
  return std::stoi(port) <= 65535;
}

}  // namespace

Status LoadServerConfigFile(const std::string& path, ServerConfig* c) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrFormat("config file \"%s\" cannot be opened", path));
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return InvalidArgument("config file \"%s\" is not a JSON object", path);
  }
  for (const auto& [key, v] : j.items()) {
    Status s;
    if (key == "grpc_listen")
      s = SetString(v, key, &c->grpc_listen);
    else if (key == "http_listen")
      s = SetString(v, key, &c->http_listen);
    else if (key == "db_path")
      s = SetString(v, key, &c->db_path);
    else if (key == "db_password_file")
      s = SetString(v, key, &c->db_password_file);
    else if (key == "data_dir")
      s = SetString(v, key, &c->data_dir);
    else if (key == "user_polar_dir")
      s = SetString(v, key, &c->user_polar_dir);
    else if (key == "bearer_token")
      s = SetString(v, key, &c->bearer_token);
    else if (key == "workers")
      s = SetInt(v, key, &c->workers);
    else if (key == "queue_capacity")
      s = SetInt(v, key, &c->queue_capacity);
    else if (key == "cache_bytes")
      s = SetInt(v, key, &c->cache_bytes);
    else if (key == "max_request_bytes")
      s = SetInt(v, key, &c->max_request_bytes);
    else if (key == "max_arcs_per_grid")
      s = SetInt(v, key, &c->max_arcs_per_grid);
    else if (key == "http_timeout_ms")
      s = SetInt(v, key, &c->http_timeout_ms);
    else if (key == "drain_ms")
      s = SetInt(v, key, &c->drain_ms);
    else if (key == "study_db_path")
      s = SetString(v, key, &c->study_db_path);
    else if (key == "max_study_solves")
      s = SetInt(v, key, &c->max_study_solves);
    else if (key == "study_lease_ms")
      s = SetInt(v, key, &c->study_lease_ms);
    else if (key == "web_dir")
      s = SetString(v, key, &c->web_dir);
    else if (key == "http_threads")
      s = SetInt(v, key, &c->http_threads);
    else if (key == "http_max_connections")
      s = SetInt(v, key, &c->http_max_connections);
    else if (key == "http_keep_alive_ms")
      s = SetInt(v, key, &c->http_keep_alive_ms);
    else if (key == "http_header_timeout_ms")
      s = SetInt(v, key, &c->http_header_timeout_ms);
    else if (key == "http_read_timeout_ms")
      s = SetInt(v, key, &c->http_read_timeout_ms);
    else
      return InvalidArgument("config file \"%s\": unknown key \"%s\"", path, key);
    if (!s.ok()) return InvalidArgument("config file \"%s\": %s", path, std::string(s.message()));
  }
  return absl::OkStatus();
}

Status ValidateServerConfig(const ServerConfig& c) {
  if (!ValidListen(c.grpc_listen)) {
    return InvalidArgument("grpc_listen \"%s\" is not HOST:PORT (port 0-65535)", c.grpc_listen);
  }
  if (!ValidListen(c.http_listen)) {
    return InvalidArgument("http_listen \"%s\" is not HOST:PORT (port 0-65535)", c.http_listen);
  }
  if (c.workers < 1 || c.workers > 64)
    return InvalidArgument("workers = %d; allowed 1-64", c.workers);
  if (c.queue_capacity < 0 || c.queue_capacity > 10000) {
    return InvalidArgument("queue_capacity = %d; allowed 0-10000", c.queue_capacity);
  }
  if (c.cache_bytes < (1 << 20)) return InvalidArgument("cache_bytes must be at least 1 MiB");
  if (c.max_request_bytes < 1024 || c.max_request_bytes > (64 << 20)) {
    return InvalidArgument("max_request_bytes = %d; allowed 1 KiB to 64 MiB", c.max_request_bytes);
  }
  if (c.max_arcs_per_grid < 1000) return InvalidArgument("max_arcs_per_grid must be >= 1000");
  if (c.http_timeout_ms < 1 || c.drain_ms < 0) {
    return InvalidArgument("http_timeout_ms must be > 0 and drain_ms >= 0");
  }
  if (c.db_path.empty()) return InvalidArgument("db_path must not be empty");
  if (auto where = store::ParseStoreLocation(c.db_path); !where.ok()) {
    return InvalidArgument("db_path: %s", std::string(where.status().message()));
  }
  if (!c.study_db_path.empty()) {
    if (auto where = store::ParseStoreLocation(c.study_db_path); !where.ok()) {
      return InvalidArgument("study_db_path: %s", std::string(where.status().message()));
    }
  }
  if (c.max_study_solves < 1) return InvalidArgument("max_study_solves must be >= 1");
  if (c.study_lease_ms < 1000 || c.study_lease_ms > 3'600'000) {
    return InvalidArgument("study_lease_ms = %d; allowed 1000-3600000 (1 s to 1 h)",
                           c.study_lease_ms);
  }
  if (c.http_threads < 1 || c.http_threads > 1024) {
    return InvalidArgument("http_threads = %d; allowed 1-1024", c.http_threads);
  }
  if (c.http_max_connections < 1 || c.http_max_connections > 100000) {
    return InvalidArgument("http_max_connections = %d; allowed 1-100000", c.http_max_connections);
  }
  constexpr int64_t kHour = 3'600'000;
  for (const auto& [name, value] :
       {std::pair<const char*, int64_t>{"http_keep_alive_ms", c.http_keep_alive_ms},
        {"http_header_timeout_ms", c.http_header_timeout_ms},
        {"http_read_timeout_ms", c.http_read_timeout_ms}}) {
    if (value < 1 || value > kHour) {
      return InvalidArgument("%s = %d; allowed 1 to 3600000 (one hour)", name, value);
    }
  }
  return absl::OkStatus();
}

std::string DescribeServerConfig(const ServerConfig& c) {
  return absl::StrFormat(
      "grpc_listen=%s http_listen=%s db_path=%s db_password_file=%s data_dir=%s user_polar_dir=%s "
      "workers=%d "
      "queue_capacity=%d cache_bytes=%d max_request_bytes=%d max_arcs_per_grid=%d "
      "http_timeout_ms=%d drain_ms=%d bearer_token=%s study_db_path=%s max_study_solves=%d "
      "study_lease_ms=%d web_dir=%s http_threads=%d http_max_connections=%d http_keep_alive_ms=%d "
      "http_header_timeout_ms=%d http_read_timeout_ms=%d",
      c.grpc_listen, c.http_listen, store::RedactUrl(c.db_path),
      c.db_password_file.empty() ? "(none)" : c.db_password_file,
      c.data_dir.empty() ? "(built-in)" : c.data_dir,
      c.user_polar_dir.empty() ? "(<db dir>/polars)" : c.user_polar_dir, c.workers,
      c.queue_capacity, c.cache_bytes, c.max_request_bytes, c.max_arcs_per_grid, c.http_timeout_ms,
      c.drain_ms, c.bearer_token.empty() ? "unset" : "set",
      c.study_db_path.empty() ? "(default)" : store::RedactUrl(c.study_db_path), c.max_study_solves,
      c.study_lease_ms, c.web_dir.empty() ? "(built-in)" : c.web_dir, c.http_threads,
      c.http_max_connections, c.http_keep_alive_ms, c.http_header_timeout_ms,
      c.http_read_timeout_ms);
}

}  // namespace wxroute::server
