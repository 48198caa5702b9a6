// The CLI's remote study executor (core/study/study_runner.h): departures as RunStudy shards on
// one or more wxroute-servers (gRPC round_robin over the addresses, or over the addresses a DNS
// name resolves to), `parallel` streams at once, each of `chunk` departures. A failed stream's
// unfinished departures go back in the queue (up to `max_retries` times each) and round_robin
// sends them to another server; the departures each server solved are tallied.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/study/study_runner.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::cli {

// The gRPC target for the --server list: one address as given (dns:///name:port and other
// schemes included), several as an ipv4:/ipv6: list (names resolved here).
StatusOr<std::string> ChannelTarget(const std::vector<std::string>& servers);

struct RemoteStudyOptions {
  std::vector<std::string> servers;  // empty: localhost:50051
  std::string token;                 // bearer token, when not empty
  int parallel = 0;                  // streams at once; <= 0: 2 per server (at least 2)
  int chunk = 1;                     // departures per stream
  int max_retries = 5;               // attempts per departure after a server fails
};

class RemoteStudyExecutor : public StudyExecutor {
 public:
  // InvalidArgument for a bad --server list.
  static StatusOr<std::unique_ptr<RemoteStudyExecutor>> Create(const StudySpec& spec,
                                                               RemoteStudyOptions options);
  void Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
           const Done& done) override;

  // Departures solved per server (by gRPC peer), those with none left out.
  std::map<std::string, int64_t> SolvedPerServer() const;
  // `failure` with a hint when no server answered (Unavailable); otherwise unchanged.
  Status Explain(const Status& failure) const;

 private:
  RemoteStudyExecutor(const StudySpec& spec, RemoteStudyOptions options, std::string target);
  struct Queue;
  void Worker(Queue& queue, const CancelToken& cancel, const Done& done);
  // One RunStudy stream of `chunk`: each result handed to `done`; returns the departures it
  // got, the stream's status and its peer.
  grpc::Status Stream(const std::vector<int32_t>& chunk, const CancelToken& cancel,
                      const Done& done, std::vector<int32_t>* got, std::string* peer);

  RemoteStudyOptions options_;
  std::string target_;
  std::unique_ptr<v1::Routing::Stub> stub_;
  v1::StudySpec spec_proto_;
  mutable std::mutex mu_;
  std::map<std::string, int64_t> by_peer_;  // guarded by mu_
};

}  // namespace wxroute::cli
