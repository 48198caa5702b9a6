#include "server/grpc_routing.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <string>

#include "api/json.h"
#include "server/request_checks.h"
#include "server/server_calls.h"

namespace wxroute::server {
namespace {

grpc::Status ToGrpc(const absl::Status& s) {
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

// The gRPC side: solves go to the pool through a reactor that cancels the solve when the client
// goes away or the deadline passes; the quick calls answer inline.
// A cancel token that carries the call's deadline, if it has one.
std::shared_ptr<CancelToken> TokenFor(grpc::CallbackServerContext* ctx) {
  auto token = std::make_shared<CancelToken>();
  const auto deadline = ctx->deadline();
  if (deadline != std::chrono::system_clock::time_point::max()) {
    token->SetDeadline(std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           deadline - std::chrono::system_clock::now()));
  }
  return token;
}

class GrpcRouting final : public v1::Routing::CallbackService {
 public:
  explicit GrpcRouting(WxrouteServer::Impl* s) : s_(s) {}
  // The callback overloads below replace the (disabled) synchronous ones; keep those visible.
  using v1::Routing::CallbackService::CancelStudy;
  using v1::Routing::CallbackService::GetRun;
  using v1::Routing::CallbackService::GetStudy;
  using v1::Routing::CallbackService::GetWindField;
  using v1::Routing::CallbackService::ListDatasets;
  using v1::Routing::CallbackService::ListPolars;
  using v1::Routing::CallbackService::ListRuns;
  using v1::Routing::CallbackService::ListStudies;
  using v1::Routing::CallbackService::ListStudyResults;
  using v1::Routing::CallbackService::PutPolar;
  using v1::Routing::CallbackService::RunStudy;
  using v1::Routing::CallbackService::SolveEnsemble;
  using v1::Routing::CallbackService::SolveRoute;

  // A server stream fed by a producer thread: one write in flight, the rest queued (the
  // producer waits while 256 are queued), Finish after the last write.
  class StudyStream final : public grpc::ServerWriteReactor<v1::StudyEvent> {
   public:
    StudyStream(std::shared_ptr<CancelToken> token, const std::atomic<bool>* stopping)
        : token_(std::move(token)), stopping_(stopping) {}
    // False when the stream is broken, or when the server stops while the client reads too
    // slowly for the queue to drain (the producer then ends instead of waiting forever).
    bool Push(const v1::StudyEvent& e) {
      std::unique_lock lock(mu_);
      while (!broken_ && queue_.size() >= 256) {
        if (stopping_->load()) return false;
        cv_.wait_for(lock, std::chrono::milliseconds(100));
      }
      if (broken_) return false;
      if (writing_) {
        queue_.push_back(e);
        return true;
      }
      writing_ = true;
      current_ = e;
      lock.unlock();
      StartWrite(&current_);
      return true;
    }
    void Done(const grpc::Status& status) {
      std::unique_lock lock(mu_);
      if (writing_) {
        finish_pending_ = true;
        finish_ = status;
        return;
      }
      lock.unlock();
      Finish(status);
    }
    void OnWriteDone(bool ok) override {
      std::unique_lock lock(mu_);
      if (!ok) {
        broken_ = true;
        queue_.clear();
      }
      if (ok && !queue_.empty()) {
        current_ = std::move(queue_.front());
        queue_.pop_front();
        cv_.notify_all();
        lock.unlock();
        StartWrite(&current_);
        return;
      }
      writing_ = false;
      cv_.notify_all();
      if (finish_pending_) {
        finish_pending_ = false;
        const grpc::Status status = finish_;
        lock.unlock();
        Finish(status);
      }
    }
    void OnCancel() override {
      token_->Cancel();
      std::lock_guard lock(mu_);
      broken_ = true;
      cv_.notify_all();
    }
    void OnDone() override { delete this; }

   private:
    std::shared_ptr<CancelToken> token_;
    const std::atomic<bool>* stopping_;
    std::mutex mu_;
    std::condition_variable cv_;
    std::deque<v1::StudyEvent> queue_;
    v1::StudyEvent current_;
    bool writing_ = false, broken_ = false, finish_pending_ = false;
    grpc::Status finish_;
  };

  grpc::ServerWriteReactor<v1::StudyEvent>* RunStudy(grpc::CallbackServerContext* ctx,
                                                     const v1::RunStudyRequest* request) override {
    auto token = TokenFor(ctx);
    auto* stream = new StudyStream(token, &s_->stopping);
    WxrouteServer::Impl::Call call{"RunStudy", "grpc", ctx->peer(), api::ProtoToJson(*request),
                                   NowUnixMs()};
    absl::Status auth = s_->Authorize(Authorization(ctx));
    if (auth.ok() && s_->stopping.load())
      auth = absl::UnavailableError("the server is shutting down");
    if (auth.ok()) auth = CheckTimestamps(*request);
    if (!auth.ok()) {
      s_->RecordRejected(call, auth);
      stream->Done(ToGrpc(auth));
      return stream;
    }
    auto copy = std::make_shared<v1::RunStudyRequest>(*request);
    WxrouteServer::Impl* s = s_;
    s_->studies->Spawn([s, stream, token, copy, call] {
      RunRecord record = StudyRunRecord(copy->spec());
      record.started_unix_ms = NowUnixMs();
      auto sink = [stream](const v1::StudyEvent& e) { return stream->Push(e); };
      absl::Status st = copy->departures_size() > 0 ? s->studies->RunShard(*copy, token.get(), sink)
                                                    : s->studies->Follow(*copy, token.get(), sink);
      record.finished_unix_ms = NowUnixMs();
      s->Record(call, std::move(record), st);
      stream->Done(ToGrpc(st));
    });
    return stream;
  }

  grpc::ServerUnaryReactor* GetWindField(grpc::CallbackServerContext* ctx,
                                         const v1::GetWindFieldRequest* request,
                                         v1::WindField* response) override {
    return Inline(ctx, "GetWindField", *request,
                  [&] { return s_->service->GetWindField(*request, response); });
  }
  grpc::ServerUnaryReactor* GetStudy(grpc::CallbackServerContext* ctx,
                                     const v1::GetStudyRequest* request,
                                     v1::Study* response) override {
    return Inline(ctx, "GetStudy", *request, [&]() -> absl::Status {
      return Assign(s_->studies->Get(request->id(), request->view()), response);
    });
  }
  grpc::ServerUnaryReactor* ListStudies(grpc::CallbackServerContext* ctx,
                                        const v1::ListStudiesRequest* request,
                                        v1::ListStudiesResponse* response) override {
    return Inline(ctx, "ListStudies", *request, [&] { return s_->studies->List(response); });
  }
  grpc::ServerUnaryReactor* ListStudyResults(grpc::CallbackServerContext* ctx,
                                             const v1::ListStudyResultsRequest* request,
                                             v1::ListStudyResultsResponse* response) override {
    return Inline(ctx, "ListStudyResults", *request,
                  [&] { return s_->studies->ListResults(*request, response); });
  }
  grpc::ServerUnaryReactor* CancelStudy(grpc::CallbackServerContext* ctx,
                                        const v1::CancelStudyRequest* request,
                                        v1::Study* response) override {
    return Inline(ctx, "CancelStudy", *request, [&]() -> absl::Status {
      return Assign(s_->studies->Cancel(request->id()), response);
    });
  }

  // A unary reactor that cancels its solve when the client goes away or the deadline passes.
  class SolveReactor final : public grpc::ServerUnaryReactor {
   public:
    explicit SolveReactor(std::shared_ptr<CancelToken> token) : token_(std::move(token)) {}
    void OnCancel() override { token_->Cancel(); }
    void OnDone() override { delete this; }

   private:
    std::shared_ptr<CancelToken> token_;
  };

  // A long call (a solve) on the pool through `submit`: the token carries the deadline, the
  // request is authorised and its timestamps checked first (a refusal is logged and answered).
  template <typename Request, typename Response, typename Submit>
  grpc::ServerUnaryReactor* Solve(grpc::CallbackServerContext* ctx, const char* method,
                                  const Request* request, Response* response, Submit submit) {
    auto token = TokenFor(ctx);
    auto* reactor = new SolveReactor(token);
    WxrouteServer::Impl::Call call{method, "grpc", ctx->peer(), api::ProtoToJson(*request),
                                   NowUnixMs()};
    absl::Status auth = s_->Authorize(Authorization(ctx));
    if (auth.ok()) auth = CheckTimestamps(*request);
    if (!auth.ok()) {
      s_->RecordRejected(call, auth);
      reactor->Finish(ToGrpc(auth));
      return reactor;
    }
    auto copy = std::make_shared<Request>(*request);
    submit(std::move(call), copy, token, [reactor, response](absl::Status st, Response& r) {
      if (st.ok()) response->Swap(&r);  // the answer is not used after this
      reactor->Finish(ToGrpc(st));
    });
    return reactor;
  }

  grpc::ServerUnaryReactor* SolveRoute(grpc::CallbackServerContext* ctx,
                                       const v1::SolveRouteRequest* request,
                                       v1::SolveRouteResponse* response) override {
    return Solve(ctx, "SolveRoute", request, response, [this](auto&&... args) {
      s_->SubmitSolve(std::forward<decltype(args)>(args)...);
    });
  }

  grpc::ServerUnaryReactor* SolveEnsemble(grpc::CallbackServerContext* ctx,
                                          const v1::SolveEnsembleRequest* request,
                                          v1::SolveEnsembleResponse* response) override {
    return Solve(ctx, "SolveEnsemble", request, response, [this](auto&&... args) {
      s_->SubmitEnsemble(std::forward<decltype(args)>(args)...);
    });
  }

  grpc::ServerUnaryReactor* ListDatasets(grpc::CallbackServerContext* ctx,
                                         const v1::ListDatasetsRequest* request,
                                         v1::ListDatasetsResponse* response) override {
    return Inline(ctx, "ListDatasets", *request,
                  [&] { return s_->service->ListDatasets(response); });
  }
  grpc::ServerUnaryReactor* ListPolars(grpc::CallbackServerContext* ctx,
                                       const v1::ListPolarsRequest* request,
                                       v1::ListPolarsResponse* response) override {
    return Inline(ctx, "ListPolars", *request, [&] { return s_->service->ListPolars(response); });
  }
  grpc::ServerUnaryReactor* PutPolar(grpc::CallbackServerContext* ctx,
                                     const v1::PutPolarRequest* request,
                                     v1::PutPolarResponse* response) override {
    return Inline(ctx, "PutPolar", *request,
                  [&] { return s_->service->PutPolar(*request, response); });
  }
  grpc::ServerUnaryReactor* GetRun(grpc::CallbackServerContext* ctx,
                                   const v1::GetRunRequest* request, v1::Run* response) override {
    return Inline(ctx, "GetRun", *request, [&] { return s_->GetRun(*request, response); });
  }
  grpc::ServerUnaryReactor* ListRuns(grpc::CallbackServerContext* ctx,
                                     const v1::ListRunsRequest* request,
                                     v1::ListRunsResponse* response) override {
    return Inline(ctx, "ListRuns", *request, [&] { return s_->ListRuns(*request, response); });
  }

 private:
  static std::string Authorization(grpc::CallbackServerContext* ctx) {
    const auto& md = ctx->client_metadata();
    auto it = md.find("authorization");
    return it == md.end() ? "" : std::string(it->second.data(), it->second.size());
  }

  template <typename Fn>
  grpc::ServerUnaryReactor* Inline(grpc::CallbackServerContext* ctx, const char* method,
                                   const google::protobuf::Message& request, Fn fn) {
    auto* reactor = ctx->DefaultReactor();
    WxrouteServer::Impl::Call call{method, "grpc", ctx->peer(), api::ProtoToJson(request),
                                   NowUnixMs()};
    absl::Status s;
    try {
      s = s_->Quick(call, [&]() -> absl::Status {
        if (absl::Status auth = s_->Authorize(Authorization(ctx)); !auth.ok()) return auth;
        if (absl::Status t = CheckTimestamps(request); !t.ok()) return t;
        return fn();
      });
    } catch (const std::exception& e) {
      spdlog::error("{}: {}", method, e.what());
      s = absl::InternalError("internal error");
    }
    reactor->Finish(ToGrpc(s));
    return reactor;
  }

  WxrouteServer::Impl* s_;
};

}  // namespace

std::unique_ptr<v1::Routing::CallbackService> NewGrpcRouting(WxrouteServer::Impl* server) {
  return std::make_unique<GrpcRouting>(server);
}

}  // namespace wxroute::server
