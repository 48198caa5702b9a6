// wxroute-server: the gRPC service (callback API, health, reflection) and the REST/JSON adapter
// (cpp-httplib, protobuf's JSON mapping) over one RoutingService, with a fixed worker pool, a
// bounded queue, a data cache and the SQLite run log.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "server/server_config.h"

namespace wxroute::server {

// A REST route as the server registered it: "get", "post" or "put", and cpp-httplib's pattern
// (a regular expression).
struct RegisteredRoute {
  std::string method;
  std::string pattern;
};

class WxrouteServer {
 public:
  // Opens the run log, binds both ports (port 0 picks a free one) and starts serving.
  static StatusOr<std::unique_ptr<WxrouteServer>> Start(const ServerConfig& config);
  ~WxrouteServer();

  int grpc_port() const;
  int http_port() const;
  // Every REST route registered, in order (tests compare them with the OpenAPI document).
  const std::vector<RegisteredRoute>& rest_routes() const;

  // Health NOT_SERVING, stop accepting, let running and queued work finish within the
  // configured drain bound (what is left is answered UNAVAILABLE and logged), stop. Idempotent.
  void Shutdown();
  // Blocks until Shutdown has completed.
  void Wait();

  class Impl;

 private:
  explicit WxrouteServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace wxroute::server
