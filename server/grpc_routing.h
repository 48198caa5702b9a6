// The gRPC adapter: the wxroute.v1.Routing callback service over a running server's state.
// Solves go to the worker pool through a reactor that cancels the solve when the client goes
// away or the deadline passes, RunStudy streams its events, the quick calls answer inline; every
// call is authorised, its timestamps checked and its run-log row written (server/server_calls.h).
#pragma once

#include <memory>

#include "server/wxroute_server.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {

// The service for `server`, which must outlive it.
std::unique_ptr<v1::Routing::CallbackService> NewGrpcRouting(WxrouteServer::Impl* server);

}  // namespace wxroute::server
