#include "client/study_remote.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <set>
#include <thread>
#include <utility>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "api/study_convert.h"

namespace wxroute::cli {

StatusOr<std::string> ChannelTarget(const std::vector<std::string>& servers) {
  if (servers.empty()) return std::string("localhost:50051");
  if (servers.size() == 1) return servers[0];
  std::vector<std::string> v4, v6;
  for (const std::string& s : servers) {
    const size_t colon = s.rfind(':');
    if (colon == std::string::npos || s.find("://") != std::string::npos) {
      return InvalidArgument(
          "--server %s: with several servers each must be HOST:PORT (for DNS give one "
          "dns:///NAME:PORT)",
          s);
    }
    std::string host = s.substr(0, colon);
    const std::string port = s.substr(colon + 1);
    if (host == "localhost") host = "127.0.0.1";
    if (host.size() > 2 && host.front() == '[') {
      v6.push_back(host + ":" + port);
    } else {
      v4.push_back(host + ":" + port);
    }
  }
  if (!v4.empty() && !v6.empty()) {
    return InvalidArgument("--server: give either IPv4 or IPv6 addresses, not both");
  }
  return (v4.empty() ? "ipv6:" + absl::StrJoin(v6, ",") : "ipv4:" + absl::StrJoin(v4, ","));
}

// The departures still to send, their attempts, and the streams in flight.
struct RemoteStudyExecutor::Queue {
  std::mutex mu;
  std::condition_variable cv;
  std::deque<int32_t> departures;
  std::map<int32_t, int> attempts;
  int active = 0;
  bool failed = false;  // a departure ran out of attempts: nothing more is sent
};

StatusOr<std::unique_ptr<RemoteStudyExecutor>> RemoteStudyExecutor::Create(
    const StudySpec& spec, RemoteStudyOptions options) {
  auto target = ChannelTarget(options.servers);
  if (!target.ok()) return target.status();
  return std::unique_ptr<RemoteStudyExecutor>(
      new RemoteStudyExecutor(spec, std::move(options), *target));
}

RemoteStudyExecutor::RemoteStudyExecutor(const StudySpec& spec, RemoteStudyOptions options,
                                         std::string target)
    : options_(std::move(options)), target_(std::move(target)) {
  grpc::ChannelArguments args;
  args.SetLoadBalancingPolicyName("round_robin");
  args.SetMaxReceiveMessageSize(64 << 20);
  auto channel = grpc::CreateCustomChannel(target_, grpc::InsecureChannelCredentials(), args);
  stub_ = v1::Routing::NewStub(channel);
  api::StudySpecToProto(spec, &spec_proto_);
}

void RemoteStudyExecutor::Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
                              const Done& done) {
  Queue queue;
  queue.departures.assign(departures.begin(), departures.end());
  const int parallel = options_.parallel > 0
                           ? options_.parallel
                           : int(std::max<size_t>(2, 2 * options_.servers.size()));
  std::vector<std::thread> threads;
  for (int i = 0; i < parallel; ++i) {
    threads.emplace_back([&] { Worker(queue, cancel, done); });
  }
  for (auto& t : threads) t.join();
}

grpc::Status RemoteStudyExecutor::Stream(const std::vector<int32_t>& chunk,
                                         const CancelToken& cancel, const Done& done,
                                         std::vector<int32_t>* got, std::string* peer) {
  v1::RunStudyRequest request;
  *request.mutable_spec() = spec_proto_;
  for (int32_t d : chunk) request.add_departures(d);
  grpc::ClientContext ctx;
  if (!options_.token.empty()) ctx.AddMetadata("authorization", "Bearer " + options_.token);
  auto reader = stub_->RunStudy(&ctx, request);
  std::set<int32_t> seen;
  v1::StudyEvent event;
  while (reader->Read(&event)) {
    if (!event.has_result()) continue;
    const v1::StudyDepartureResult& r = event.result();
    std::vector<StudySample> samples;
    for (const v1::StudySample& s : r.samples()) samples.push_back(api::StudySampleFromProto(s));
    done(r.departure(), std::move(samples));
    if (cancel.IsCancelled()) {  // the run failed (its store, say) or was cancelled
      ctx.TryCancel();
      break;
    }
    if (seen.insert(r.departure()).second) got->push_back(r.departure());
  }
  const grpc::Status status = reader->Finish();
  *peer = ctx.peer();
  return status;
}

void RemoteStudyExecutor::Worker(Queue& queue, const CancelToken& cancel, const Done& done) {
  while (true) {
    std::vector<int32_t> chunk;
    {
      std::unique_lock lock(queue.mu);
      while (queue.departures.empty() && queue.active > 0 && !queue.failed &&
             !cancel.IsCancelled()) {
        queue.cv.wait_for(lock, std::chrono::milliseconds(50));
      }
      if (queue.failed || cancel.IsCancelled() || queue.departures.empty()) return;
      while (!queue.departures.empty() && int(chunk.size()) < std::max(1, options_.chunk)) {
        chunk.push_back(queue.departures.front());
        queue.departures.pop_front();
      }
      ++queue.active;
    }
    std::vector<int32_t> got;
    std::string peer;
    const grpc::Status status = Stream(chunk, cancel, done, &got, &peer);
    {
      std::lock_guard lock(mu_);
      by_peer_[peer] += int64_t(got.size());
    }
    std::unique_lock lock(queue.mu);
    --queue.active;
    if (!status.ok() && !cancel.IsCancelled()) {
      const auto code = status.error_code();
      const bool retry = code == grpc::StatusCode::UNAVAILABLE ||
                         code == grpc::StatusCode::CANCELLED ||
                         code == grpc::StatusCode::DEADLINE_EXCEEDED ||
                         code == grpc::StatusCode::RESOURCE_EXHAUSTED ||
                         code == grpc::StatusCode::INTERNAL || code == grpc::StatusCode::UNKNOWN;
      for (int32_t d : chunk) {
        if (std::find(got.begin(), got.end(), d) != got.end()) continue;
        if (!retry || ++queue.attempts[d] > options_.max_retries) {
          queue.failed = true;
          lock.unlock();
          done(d, absl::Status(
                      static_cast<absl::StatusCode>(code),
                      absl::StrFormat("departure %d on %s: %s", d, peer.empty() ? target_ : peer,
                                      status.error_message())));
          lock.lock();
          break;
        }
        queue.departures.push_back(d);
      }
      if (retry && !queue.failed) {
        // Give round_robin a moment to notice a server that went away.
        lock.unlock();
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        lock.lock();
      }
    }
    queue.cv.notify_all();
  }
}

std::map<std::string, int64_t> RemoteStudyExecutor::SolvedPerServer() const {
  std::lock_guard lock(mu_);
  std::map<std::string, int64_t> out;
  for (const auto& [peer, n] : by_peer_) {
    if (n > 0) out[peer] = n;
  }
  return out;
}

Status RemoteStudyExecutor::Explain(const Status& failure) const {
  if (failure.code() != absl::StatusCode::kUnavailable) return failure;
  return absl::UnavailableError(
      absl::StrFormat("no server at %s answers (%s); start one, give --server, or use --local",
                      target_, std::string(failure.message())));
}

}  // namespace wxroute::cli
