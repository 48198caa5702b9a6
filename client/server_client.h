// The CLI's gRPC side: requests to wxroute-server and the answers turned back into the core's
// result types, so every output format prints a served route exactly like a local one.
#pragma once

#include <memory>
#include <string>

#include "core/common/status.h"
#include "core/router/router.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::cli {

// A connection to a server ("HOST:PORT"; "dns:///name:port" for a DNS name), with an optional
// bearer token sent on every call.
class ServerClient {
 public:
  ServerClient(const std::string& address, std::string token);

  // Deadline for each call, in seconds.
  void set_deadline_seconds(double s) { deadline_seconds_ = s; }

  StatusOr<v1::SolveRouteResponse> SolveRoute(const v1::SolveRouteRequest& request);
  StatusOr<v1::SolveEnsembleResponse> SolveEnsemble(const v1::SolveEnsembleRequest& request);
  StatusOr<v1::ListRunsResponse> ListRuns(const v1::ListRunsRequest& request);
  StatusOr<v1::Run> GetRun(const std::string& id);
  StatusOr<v1::ListDatasetsResponse> ListDatasets();
  StatusOr<v1::ListPolarsResponse> ListPolars();

  const std::string& address() const { return address_; }

 private:
  void Prepare(grpc::ClientContext* ctx) const;
  Status FromGrpc(const grpc::Status& s) const;

  std::string address_;
  std::string token_;
  double deadline_seconds_ = 600;
  std::unique_ptr<v1::Routing::Stub> stub_;
};

// The request message for a core route request plus the ids the server resolves.
v1::SolveRouteRequest ToProto(const RouteRequest& request, const std::string& dataset_id,
                              const std::string& polar_id);

// The server's answer as the core's result (NaN where a field is absent).
RouteResult FromProto(const v1::SolveRouteResponse& response);

}  // namespace wxroute::cli
