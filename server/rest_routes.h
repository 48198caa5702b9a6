// The REST adapter: the /v1 routes (protobuf's JSON mapping over the same calls as gRPC), the
// health, readiness, metrics and OpenAPI endpoints, and the web front end at /, registered on a
// server's HttpFront. Each request is authorised, its URL and body checked, and its run-log row
// written (server/server_calls.h); errors answer {"code", "message"} JSON.
#pragma once

#include "server/wxroute_server.h"

namespace wxroute::server {

// Registers every route on `server.http` (recording each in `server.rest_routes`, so that the
// OpenAPI document can be checked against what is served) and its error handlers. Call once,
// before binding the port.
void RegisterRestRoutes(WxrouteServer::Impl& server);

}  // namespace wxroute::server
