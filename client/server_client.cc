#include "client/server_client.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"

namespace wxroute::cli {

ServerClient::ServerClient(const std::string& address, std::string token)
    : address_(address), token_(std::move(token)) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  stub_ = v1::Routing::NewStub(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

void ServerClient::Prepare(grpc::ClientContext* ctx) const {
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(std::llround(deadline_seconds_ * 1000)));
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
}

Status ServerClient::FromGrpc(const grpc::Status& s) const {
  if (s.ok()) return absl::OkStatus();
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return absl::UnavailableError(absl::StrFormat(
        "wxroute-server at %s is not answering (%s); start it, give --server, or use --local",
        address_, s.error_message()));
  }
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

StatusOr<v1::SolveRouteResponse> ServerClient::SolveRoute(const v1::SolveRouteRequest& request) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::SolveRouteResponse response;
  if (Status s = FromGrpc(stub_->SolveRoute(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::SolveEnsembleResponse> ServerClient::SolveEnsemble(
    const v1::SolveEnsembleRequest& request) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::SolveEnsembleResponse response;
  if (Status s = FromGrpc(stub_->SolveEnsemble(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::ListRunsResponse> ServerClient::ListRuns(const v1::ListRunsRequest& request) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::ListRunsResponse response;
  if (Status s = FromGrpc(stub_->ListRuns(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::Run> ServerClient::GetRun(const std::string& id) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::GetRunRequest request;
  request.set_id(id);
  v1::Run response;
  if (Status s = FromGrpc(stub_->GetRun(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::ListDatasetsResponse> ServerClient::ListDatasets() {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::ListDatasetsResponse response;
  if (Status s = FromGrpc(stub_->ListDatasets(&ctx, {}, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::ListPolarsResponse> ServerClient::ListPolars() {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::ListPolarsResponse response;
  if (Status s = FromGrpc(stub_->ListPolars(&ctx, {}, &response)); !s.ok()) return s;
  return response;
}

}  // namespace wxroute::cli
