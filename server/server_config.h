// wxroute-server's configuration: a JSON file (--config) overridden by flags.
#pragma once

#include <cstdint>
#include <string>

#include "core/common/status.h"

namespace wxroute::server {

struct ServerConfig {
  std::string grpc_listen = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free port
  std::string http_listen = "127.0.0.1:8080";
  // The run log: a SQLite file (a path or sqlite:PATH) or a PostgreSQL database
  // (postgresql://USER@HOST:PORT/DB), see docs/storage.md.
  std::string db_path = "wxroute-runs.db";
  // A file whose first line is the PostgreSQL password (else the URL's, or PGPASSWORD's).
  std::string db_password_file;
  std::string data_dir;             // empty: the built-in data directory
  std::string user_polar_dir;       // empty: <db dir>/polars
  int workers = 2;                  // solver threads
  int queue_capacity = 16;          // requests waiting for a worker
  int64_t cache_bytes = 1LL << 30;  // datasets and polars held in memory
  int64_t max_request_bytes = 1 << 20;
  int64_t max_arcs_per_grid = 250'000'000;
  int64_t http_timeout_ms = 120'000;  // a REST solve is cancelled after this
  int64_t drain_ms = 10'000;          // on SIGTERM, how long running work may finish
  std::string bearer_token;           // when set, every call must carry it
  // The study store, SQLite or PostgreSQL like db_path; empty: <db dir>/studies.db next to a
  // SQLite run log, the run log's own database when that is PostgreSQL.
  std::string study_db_path;
  int64_t max_study_solves = 200'000;  // a study asking for more is refused
  // How long a replica's claim on a chunk of a study lasts without renewal (renewed every third
  // of it): a replica that dies has its chunks taken over after this; 1 s to 1 h.
  int64_t study_lease_ms = 30'000;
  std::string web_dir;  // the web front end served at /; empty: the built-in client/web/dist
  // REST connections (server/http_front.h): workers running requests, open connections (idle
  // included; one more is answered 503), how long a connection may wait before sending a
  // request, how long its headers may take once started (then 408), and the body and each write.
  int http_threads = 32;
  int http_max_connections = 512;
  int64_t http_keep_alive_ms = 5000;
  int64_t http_header_timeout_ms = 10000;
  int64_t http_read_timeout_ms = 30000;
};

// Reads a JSON config file whose keys are the fields above ("grpc_listen", "workers", ...);
// unknown keys and wrong types are errors naming the key.
Status LoadServerConfigFile(const std::string& path, ServerConfig* config);

// Checks ranges (workers 1-64, queue 0-10000, ...) and HOST:PORT forms.
Status ValidateServerConfig(const ServerConfig& config);

// One line per setting, for the start-up log (the token is shown as set/unset only, database
// URLs without their passwords).
std::string DescribeServerConfig(const ServerConfig& config);

}  // namespace wxroute::server
