// Helpers shared by the server tests: building route and study requests, JSON, gRPC deadlines and
// tokens, and the gRPC health check without the health proto.
#pragma once

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "gtest/gtest.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::server {

inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// A route request leaving 2000-07-01T00:00:00Z.
inline v1::SolveRouteRequest Route(double start_lat, double start_lon, double finish_lat,
                                   double finish_lon, double dn_nm, const std::string& dataset) {
  v1::SolveRouteRequest r;
  r.mutable_start()->set_lat(start_lat);
  r.mutable_start()->set_lon(start_lon);
  r.mutable_finish()->set_lat(finish_lat);
  r.mutable_finish()->set_lon(finish_lon);
  EXPECT_TRUE(
      google::protobuf::util::TimeUtil::FromString("2000-07-01T00:00:00Z", r.mutable_departure()));
  r.set_dn_nm(dn_nm);
  r.set_dataset_id(dataset);
  return r;
}

// Moorea to Hiva Oa over ERA-Interim July 2000 (tahiti-2000-07), `departures` departures every
// 6 h from 2000-07-01T00:00Z plus `minute` minutes (a distinct minute is a distinct study), at
// `factors`, on the default ladder of 5 grids: a departure at 3 factors takes a few tenths of a
// second.
inline v1::StudySpec TahitiStudy(int departures, std::vector<double> factors = {0.9, 1.0, 1.1},
                                 int minute = 0) {
  using google::protobuf::util::TimeUtil;
  v1::StudySpec s;
  s.mutable_start()->set_lat(-17.53);
  s.mutable_start()->set_lon(-149.83);
  s.mutable_finish()->set_lat(-9.80);
  s.mutable_finish()->set_lon(-139.03);
  EXPECT_TRUE(TimeUtil::FromString("2000-07-01T00:00:00Z", s.mutable_depart_from()));
  *s.mutable_depart_from() = TimeUtil::MillisecondsToTimestamp(
      TimeUtil::TimestampToMilliseconds(s.depart_from()) + int64_t(minute) * 60000);
  *s.mutable_depart_to() = TimeUtil::MillisecondsToTimestamp(
      TimeUtil::TimestampToMilliseconds(s.depart_from()) + int64_t(departures - 1) * 6 * 3600000);
  s.set_every_hours(6);
  for (double f : factors) s.add_factors(f);
  s.set_dataset_id("tahiti-2000-07");
  return s;
}

inline std::string ToJson(const google::protobuf::Message& m) {
  std::string out;
  const auto s = google::protobuf::util::MessageToJsonString(m, &out);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return out;
}

inline std::string CodeName(grpc::StatusCode code) {
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

inline void Prepare(grpc::ClientContext* ctx, int deadline_ms, const std::string& token = "") {
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(deadline_ms));
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
}

// grpc.health.v1.Health/Check through a GenericStub: the health proto is not installed, so
// HealthCheckRequest {string service = 1} and HealthCheckResponse {ServingStatus status = 1}
// are encoded by hand. `serving` gets 0 UNKNOWN, 1 SERVING, 2 NOT_SERVING, -1 on error, -2 for
// an answer that is not a HealthCheckResponse.
inline grpc::Status HealthCheck(const std::shared_ptr<grpc::Channel>& channel,
                                const std::string& service, int deadline_ms, int* serving) {
  std::string bytes;
  if (!service.empty()) {
    bytes.push_back('\x0a');  // field 1, length-delimited
    bytes.push_back(char(service.size()));
    bytes += service;
  }
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  grpc::ClientContext ctx;
  Prepare(&ctx, deadline_ms);
  grpc::GenericStub stub(channel);
  std::promise<grpc::Status> result;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&result](grpc::Status s) { result.set_value(std::move(s)); });
  grpc::Status s = result.get_future().get();
  *serving = -1;
  if (!s.ok()) return s;
  std::vector<grpc::Slice> slices;
  std::string out;
  if (response.Dump(&slices).ok()) {
    for (const grpc::Slice& sl : slices) {
      out.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
    }
  }
  *serving = out.empty() ? 0 : (out.size() == 2 && out[0] == '\x08') ? out[1] : -2;
  return s;
}

}  // namespace wxroute::server
