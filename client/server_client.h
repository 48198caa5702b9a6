// The CLI's gRPC side: requests to wxroute-server (the conversions of its messages are the API
// layer's, api/route_convert.h).
#pragma once

#include <memory>
#include <string>

#include "core/common/status.h"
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

}  // namespace wxroute::cli
