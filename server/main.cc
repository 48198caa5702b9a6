// wxroute-server: configuration from a JSON file plus flags, then serve until SIGTERM/SIGINT.
#include <signal.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <optional>

#include "CLI/CLI.hpp"
#include "core/common/data_dir.h"
#include "core/weather/dataset.h"
#include "core/weather/grib_reader.h"
#include "server/forecast_refresh.h"
#include "server/wxroute_server.h"

int main(int argc, char** argv) {
  using wxroute::server::ServerConfig;
  CLI::App app{"wxroute-server: marine weather routing over gRPC and REST", "wxroute-server"};
  app.set_version_flag("--version", WXROUTE_VERSION);
  std::string config_file;
  ServerConfig flags;
  app.add_option("--config", config_file, "JSON configuration file (flags override it)");
  auto* grpc = app.add_option("--grpc-listen", flags.grpc_listen, "gRPC HOST:PORT (port 0: any)")
                   ->capture_default_str();
  auto* http = app.add_option("--http-listen", flags.http_listen, "REST HOST:PORT (port 0: any)")
                   ->capture_default_str();
  auto* db = app.add_option("--db", flags.db_path,
                            "Run log: a SQLite file (PATH or sqlite:PATH) or "
                            "postgresql://USER@HOST:PORT/DB")
                 ->capture_default_str();
  auto* db_password = app.add_option(
      "--db-password-file", flags.db_password_file,
      "File whose first line is the PostgreSQL password (else the URL's or PGPASSWORD)");
  auto* data = app.add_option("--data-dir", flags.data_dir, "Data directory (default built-in)");
  auto* workers =
      app.add_option("--workers", flags.workers, "Solver threads (1-64)")->capture_default_str();
  auto* queue = app.add_option("--queue", flags.queue_capacity, "Queued requests (0-10000)")
                    ->capture_default_str();
  auto* token = app.add_option("--token", flags.bearer_token,
                               "Require \"authorization: Bearer TOKEN\" on every call");
  auto* drain = app.add_option("--drain-ms", flags.drain_ms, "Drain bound on shutdown, ms")
                    ->capture_default_str();
  auto* study_db =
      app.add_option("--study-db", flags.study_db_path,
                     "Study store, SQLite or PostgreSQL like --db (default <db dir>/studies.db, or "
                     "the --db database when that is PostgreSQL)");
  auto* study_lease =
      app.add_option("--study-lease-ms", flags.study_lease_ms,
                     "How long a replica's claim on a chunk of a study lasts unrenewed, ms "
                     "(1000-3600000); a dead replica's chunks are taken over after it")
          ->capture_default_str();
  auto* web = app.add_option("--web-dir", flags.web_dir,
                             "Web front end served at / (default the built client/web/dist)");
  auto* http_threads =
      app.add_option("--http-threads", flags.http_threads, "REST workers running requests (1-1024)")
          ->capture_default_str();
  auto* http_max = app.add_option("--http-max-connections", flags.http_max_connections,
                                  "Open REST connections, idle included; more get 503")
                       ->capture_default_str();
  auto* http_keep_alive =
      app.add_option("--http-keep-alive-ms", flags.http_keep_alive_ms,
                     "How long a REST connection may wait before sending a request, ms")
          ->capture_default_str();
  auto* http_header =
      app.add_option("--http-header-timeout-ms", flags.http_header_timeout_ms,
                     "How long request headers may take once started (then 408), ms")
          ->capture_default_str();
  auto* http_read = app.add_option("--http-read-timeout-ms", flags.http_read_timeout_ms,
                                   "How long a request body, and each response write, may take, ms")
                        ->capture_default_str();
  std::string port_file;
  std::string refresh_file;
  app.add_option("--refresh", refresh_file,
                 "JSON file of a forecast fetch to repeat on a schedule into DATA_DIR/weather "
                 "(docs/forecast-download.md)");
  app.add_option("--port-file", port_file,
                 "Write \"GRPC_PORT HTTP_PORT\" here once listening (for scripts and tests)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return e.get_exit_code() == 0 ? rc : 2;
  }
  ServerConfig config;
  if (!config_file.empty()) {
    if (auto s = wxroute::server::LoadServerConfigFile(config_file, &config); !s.ok()) {
      std::cerr << "wxroute-server: " << s.message() << "\n";
      return 2;
    }
  }
  // Flags given on the command line override the file.
  if (grpc->count()) config.grpc_listen = flags.grpc_listen;
  if (http->count()) config.http_listen = flags.http_listen;
  if (db->count()) config.db_path = flags.db_path;
  if (db_password->count()) config.db_password_file = flags.db_password_file;
  if (data->count()) config.data_dir = flags.data_dir;
  if (workers->count()) config.workers = flags.workers;
  if (queue->count()) config.queue_capacity = flags.queue_capacity;
  if (token->count()) config.bearer_token = flags.bearer_token;
  if (drain->count()) config.drain_ms = flags.drain_ms;
  if (study_db->count()) config.study_db_path = flags.study_db_path;
  if (study_lease->count()) config.study_lease_ms = flags.study_lease_ms;
  if (web->count()) config.web_dir = flags.web_dir;
  if (http_threads->count()) config.http_threads = flags.http_threads;
  if (http_max->count()) config.http_max_connections = flags.http_max_connections;
  if (http_keep_alive->count()) config.http_keep_alive_ms = flags.http_keep_alive_ms;
  if (http_header->count()) config.http_header_timeout_ms = flags.http_header_timeout_ms;
  if (http_read->count()) config.http_read_timeout_ms = flags.http_read_timeout_ms;

  std::optional<wxroute::server::RefreshConfig> refresh;
  if (!refresh_file.empty()) {
    auto r = wxroute::server::LoadRefreshConfig(refresh_file);
    if (!r.ok()) {
      std::cerr << "wxroute-server: " << r.status().message() << "\n";
      return 2;
    }
    refresh = std::move(*r);
  }

  // Signals are taken by a dedicated thread (sigwait), not by a handler.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // ecCodes' one-time start-up (its definition files and parameter tables), paid here once,
  // before serving, instead of by the first request that reads a GRIB dataset
  // (bench/forecast_load_bench.cc measures both).
  {
    const auto begin = std::chrono::steady_clock::now();
    const std::vector<std::string> files = wxroute::GribFilesToWarm(
        config.data_dir.empty() ? wxroute::DefaultDataDir() : config.data_dir);
    const wxroute::Status warmed = wxroute::WarmGribLibrary(files);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
    if (warmed.ok()) {
      spdlog::info("ecCodes warmed up on {} GRIB file(s) in {:.0f} ms (once, before serving)",
                   files.size(), ms);
    } else {
      spdlog::warn("ecCodes warm-up failed ({}); the first GRIB read pays its start-up",
                   std::string(warmed.message()));
    }
  }
  auto server = wxroute::server::WxrouteServer::Start(config);
  if (!server.ok()) {
    std::cerr << "wxroute-server: " << server.status().message() << "\n";
    return server.status().code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
  }
  if (!port_file.empty()) {
    FILE* f = std::fopen(port_file.c_str(), "w");
    if (f) {
      std::fprintf(f, "%d %d\n", (*server)->grpc_port(), (*server)->http_port());
      std::fclose(f);
    }
  }
  std::unique_ptr<wxroute::server::ForecastRefresher> refresher;
  if (refresh) {
    const std::string data_dir =
        config.data_dir.empty() ? wxroute::DefaultDataDir() : config.data_dir;
    refresher = std::make_unique<wxroute::server::ForecastRefresher>(std::move(*refresh),
                                                                     data_dir + "/weather");
    refresher->StartSchedule();
  }
  int sig = 0;
  sigwait(&signals, &sig);
  spdlog::info("signal {} received", sig);
  refresher.reset();  // a fetch in progress finishes first
  (*server)->Shutdown();
  return 0;
}
