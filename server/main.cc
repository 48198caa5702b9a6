// wxroute-server: configuration from a JSON file plus flags, then serve until SIGTERM/SIGINT.
#include <signal.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "core/common/data_dir.h"
#include "core/weather/dataset.h"
#include "core/weather/grib_reader.h"
#include "server/forecast_refresh.h"
#include "server/wxroute_server.h"

namespace {

using wxroute::server::ServerConfig;

// The flags that override a field of the configuration file, each only when given.
class ConfigFlags {
 public:
  template <typename T>
  CLI::Option* Add(CLI::App& app, const std::string& name, T ServerConfig::*field,
                   const std::string& help) {
    CLI::Option* option = app.add_option(name, flags_.*field, help);
    overrides_.push_back([this, option, field](ServerConfig& config) {
      if (option->count()) config.*field = flags_.*field;
    });
    return option;
  }
  void ApplyTo(ServerConfig& config) const {
    for (const auto& apply : overrides_) apply(config);
  }

 private:
  ServerConfig flags_;  // the flags' values (and, for --help, the defaults)
  std::vector<std::function<void(ServerConfig&)>> overrides_;
};

void AddConfigFlags(CLI::App& app, ConfigFlags& flags) {
  flags.Add(app, "--grpc-listen", &ServerConfig::grpc_listen, "gRPC HOST:PORT (port 0: any)")
      ->capture_default_str();
  flags.Add(app, "--http-listen", &ServerConfig::http_listen, "REST HOST:PORT (port 0: any)")
      ->capture_default_str();
  flags
      .Add(app, "--db", &ServerConfig::db_path,
           "Run log: a SQLite file (PATH or sqlite:PATH) or "
           "postgresql://USER@HOST:PORT/DB")
      ->capture_default_str();
  flags.Add(app, "--db-password-file", &ServerConfig::db_password_file,
            "File whose first line is the PostgreSQL password (else the URL's or PGPASSWORD)");
  flags.Add(app, "--data-dir", &ServerConfig::data_dir, "Data directory (default built-in)");
  flags.Add(app, "--workers", &ServerConfig::workers, "Solver threads (1-64)")
      ->capture_default_str();
  flags.Add(app, "--queue", &ServerConfig::queue_capacity, "Queued requests (0-10000)")
      ->capture_default_str();
  flags.Add(app, "--token", &ServerConfig::bearer_token,
            "Require \"authorization: Bearer TOKEN\" on every call");
  flags.Add(app, "--drain-ms", &ServerConfig::drain_ms, "Drain bound on shutdown, ms")
      ->capture_default_str();
  flags.Add(app, "--study-db", &ServerConfig::study_db_path,
            "Study store, SQLite or PostgreSQL like --db (default <db dir>/studies.db, or "
            "the --db database when that is PostgreSQL)");
  flags
      .Add(app, "--study-lease-ms", &ServerConfig::study_lease_ms,
           "How long a replica's claim on a chunk of a study lasts unrenewed, ms "
           "(1000-3600000); a dead replica's chunks are taken over after it")
      ->capture_default_str();
  flags.Add(app, "--web-dir", &ServerConfig::web_dir,
            "Web front end served at / (default the built client/web/dist)");
  flags
      .Add(app, "--http-threads", &ServerConfig::http_threads,
           "REST workers running requests (1-1024)")
      ->capture_default_str();
  flags
      .Add(app, "--http-max-connections", &ServerConfig::http_max_connections,
           "Open REST connections, idle included; more get 503")
      ->capture_default_str();
  flags
      .Add(app, "--http-keep-alive-ms", &ServerConfig::http_keep_alive_ms,
           "How long a REST connection may wait before sending a request, ms")
      ->capture_default_str();
  flags
      .Add(app, "--http-header-timeout-ms", &ServerConfig::http_header_timeout_ms,
           "How long request headers may take once started (then 408), ms")
      ->capture_default_str();
  flags
      .Add(app, "--http-read-timeout-ms", &ServerConfig::http_read_timeout_ms,
           "How long a request body, and each response write, may take, ms")
      ->capture_default_str();
}

// ecCodes' one-time start-up (its definition files and parameter tables), paid here once,
// before serving, instead of by the first request that reads a GRIB dataset
// (bench/forecast_load_bench.cc measures both).
void WarmGrib(const ServerConfig& config) {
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wxroute-server: marine weather routing over gRPC and REST", "wxroute-server"};
  app.set_version_flag("--version", WXROUTE_VERSION);
  std::string config_file;
  ConfigFlags flags;
  app.add_option("--config", config_file, "JSON configuration file (flags override it)");
  AddConfigFlags(app, flags);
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
  flags.ApplyTo(config);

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

  WarmGrib(config);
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
