#include "server/server_calls.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <new>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "api/study_convert.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"
#include "server/status_map.h"

namespace wxroute::server {

using google::protobuf::util::JsonPrintOptions;
using google::protobuf::util::TimeUtil;

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

RunRecord StudyRunRecord(const v1::StudySpec& proto) {
  RunRecord record;
  record.route_key = MakeRouteKey(proto.start().lat(), proto.start().lon(), proto.finish().lat(),
                                  proto.finish().lon());
  record.dataset_id = proto.dataset_id();
  record.polar_id = proto.polar_id();
  StudyLimits limits;
  limits.max_solves = std::numeric_limits<int64_t>::max();  // the study's own checks say more
  auto spec = api::StudySpecFromProto(proto, limits);
  if (!spec.ok()) return record;
  record.lattice = LatticeName(spec->lattice);
  record.arc_model = ArcModelName(StudyArcModel(*spec));
  record.estimator = std::string(ErrorEstimatorName(StudyEstimator(*spec)));
  record.ladder_grids = int64_t(spec->ladder_nm.size());
  record.arc_weather = ArcWeatherName(StudyArcWeather(*spec));
  return record;
}

absl::Status WxrouteServer::Impl::Authorize(const std::string& authorization) const {
  if (config.bearer_token.empty()) return absl::OkStatus();
  const absl::string_view header = absl::StripAsciiWhitespace(authorization);
  if (header.empty()) {
    return absl::UnauthenticatedError(
        "this server needs a bearer token: send the header \"authorization: Bearer <token>\"");
  }
  if (header.size() < 7 || !absl::EqualsIgnoreCase(header.substr(0, 6), "bearer") ||
      header[6] != ' ') {
    return absl::UnauthenticatedError(
        "the authorization header must be \"Bearer <token>\" (another scheme was sent)");
  }
  const absl::string_view token = absl::StripLeadingAsciiWhitespace(header.substr(7));
  const std::string& want = config.bearer_token;
  unsigned char diff = token.size() == want.size() ? 0 : 1;
  for (size_t i = 0; i < want.size(); ++i) {
    diff |= static_cast<unsigned char>(want[i] ^ (i < token.size() ? token[i] : 0));
  }
  if (diff == 0) return absl::OkStatus();
  return absl::UnauthenticatedError("the bearer token is wrong");
}

void WxrouteServer::Impl::RecordRejected(const Call& call, const absl::Status& s,
                                         RunRecord record) {
  if (s.code() == absl::StatusCode::kUnauthenticated) {
    std::lock_guard lock(unauthenticated_mu);
    const double now = double(NowUnixMs()) / 1000.0;
    unauthenticated_tokens = std::min(
        kUnauthenticatedRowsBurst,
        unauthenticated_tokens + (now - unauthenticated_at) * kUnauthenticatedRowsPerSecond);
    unauthenticated_at = now;
    if (unauthenticated_tokens < 1) {
      unlogged.fetch_add(1);
      metrics->requests.Labels({call.method, StatusCodeName(s.code()), call.transport}).Increment();
      return;
    }
    unauthenticated_tokens -= 1;
  }
  Record(call, std::move(record), s);
}

std::string WxrouteServer::Impl::Record(const Call& call, RunRecord record,
                                        const absl::Status& status, absl::Status* log_error) {
  auto id = log->Insert(RowFor(call, std::move(record), status));
  if (!id.ok()) {
    spdlog::error("run log: {}", std::string(id.status().message()));
    if (log_error != nullptr) *log_error = id.status();
    return "";
  }
  return *id;
}

RunRecord WxrouteServer::Impl::RowFor(const Call& call, RunRecord record,
                                      const absl::Status& status) {
  record.method = call.method;
  record.transport = call.transport;
  record.peer = call.peer;
  record.request_json = call.request_json;
  record.received_unix_ms = call.received_ms;
  if (record.finished_unix_ms == 0) record.finished_unix_ms = NowUnixMs();
  record.status_code = StatusCodeName(status.code());
  record.status_message = std::string(status.message());
  record.server_version = WXROUTE_VERSION;
  metrics->requests.Labels({call.method, record.status_code, call.transport}).Increment();
  return record;
}

template <typename Fn>
absl::Status WxrouteServer::Impl::Guarded(const char* what, Fn fn) {
  try {
    return fn();
  } catch (const std::bad_alloc&) {
    spdlog::error("{}: out of memory", what);
    return absl::ResourceExhaustedError(
        "the solve ran out of memory; use a coarser grid (larger d_n) or a narrower half-width");
  } catch (const std::exception& e) {
    spdlog::error("{} threw: {}", what, e.what());
    return absl::InternalError("internal error during the solve (logged on the server)");
  } catch (...) {
    spdlog::error("{} threw a non-standard exception", what);
    return absl::InternalError("internal error during the solve (logged on the server)");
  }
}

absl::Status WxrouteServer::Impl::SolveGuarded(const v1::SolveRouteRequest& request,
                                               CancelToken* token, v1::SolveRouteResponse* response,
                                               RunRecord* record) {
  return Guarded("SolveRoute",
                 [&] { return service->SolveRoute(request, token, response, record); });
}

// The one way a pooled request is answered: whatever happens (a solve that throws, a drop at
// shutdown, a full queue), the run is logged and `reply` called exactly once, with the run id
// in the response (cleared on failure). The row is handed to the run log's writer
// (InsertAsync) and `reply` called by it once the row is durable, so the worker goes on to
// the next solve while the batch syncs (docs/storage.md).
template <typename Response>
std::function<void(absl::Status, RunRecord)> WxrouteServer::Impl::Answerer(
    const Call& call, std::function<void(absl::Status, Response&)> reply,
    std::shared_ptr<Response> response) {
  auto answered = std::make_shared<std::atomic<bool>>(false);
  return
      [this, call, reply = std::move(reply), response, answered](absl::Status s, RunRecord record) {
        if (answered->exchange(true)) return;
        log->InsertAsync(RowFor(call, std::move(record), s),
                         [reply, response, s](StatusOr<std::string> id) mutable {
                           if (!id.ok()) {
                             spdlog::error("run log: {}", std::string(id.status().message()));
                             // Nothing acknowledged is lost: a solve whose row is not stored is
                             // not answered OK.
                             if (s.ok()) {
                               s = absl::UnavailableError(
                                   "the run log cannot record this request now (its database is "
                                   "unavailable), so it is not acknowledged: try again");
                             }
                           }
                           if (!s.ok()) response->Clear();
                           response->set_run_id(id.ok() ? *std::move(id) : std::string());
                           reply(s, *response);
                         });
      };
}

// The first job of a pooled request on the pool; dropped at shutdown, or refused when the queue
// is full, the request is answered so.
void WxrouteServer::Impl::SubmitOrRefuse(
    WorkerPool::Job job, const std::function<void(absl::Status, RunRecord)>& answer) {
  job.on_drop = [answer]() {
    answer(absl::UnavailableError("the server shut down before this request could be solved"), {});
  };
  if (!pool->TrySubmit(std::move(job))) {
    answer(absl::ResourceExhaustedError(
               absl::StrFormat("all %d workers are busy and the queue of %d is full; retry later",
                               config.workers, config.queue_capacity)),
           {});
  }
}

// A cancelled `what` ("solve", "ensemble") says why it was stopped: its deadline passed, or
// the drain bound at shutdown.
absl::Status WxrouteServer::Impl::WhyStopped(absl::Status s, const CancelToken& token,
                                             const char* what) const {
  if (s.code() == absl::StatusCode::kCancelled && token.DeadlinePassed()) {
    return absl::DeadlineExceededError(
        absl::StrFormat("the deadline passed during the %s; it was stopped", what));
  }
  if (s.code() == absl::StatusCode::kCancelled && drain_expired.load()) {
    return absl::UnavailableError(absl::StrFormat(
        "the server shut down before this %s finished (drain bound reached); it was stopped",
        what));
  }
  return s;
}

void WxrouteServer::Impl::SubmitSolve(
    Call call, std::shared_ptr<v1::SolveRouteRequest> request, std::shared_ptr<CancelToken> token,
    std::function<void(absl::Status, v1::SolveRouteResponse&)> reply) {
  auto response = std::make_shared<v1::SolveRouteResponse>();
  auto answer = Answerer(call, reply, response);
  if (stopping.load()) return answer(absl::UnavailableError("the server is shutting down"), {});
  WorkerPool::Job job;
  job.run = [this, request, token, response, answer]() {
    RunRecord record;
    record.started_unix_ms = NowUnixMs();
    RegisterRunning(token.get());
    absl::Status s = SolveGuarded(*request, token.get(), response.get(), &record);
    UnregisterRunning(token.get());
    s = WhyStopped(s, *token, "solve");
    record.finished_unix_ms = NowUnixMs();
    metrics->solve_seconds.Get().Observe(double(record.finished_unix_ms - record.started_unix_ms) /
                                         1000.0);
    if (!s.ok()) response->Clear();
    answer(s, std::move(record));
  };
  SubmitOrRefuse(std::move(job), answer);
}

struct WxrouteServer::Impl::EnsembleState {
  EnsemblePlan plan;
  RunRecord record;
  std::atomic<size_t> next{0};
  std::atomic<int> live{0};  // chains of jobs still going
  std::mutex mu;
  absl::Status stopped;  // guarded by mu: the first stop (cancel, deadline, shutdown)
  std::function<void(absl::Status, RunRecord)> answer;
  std::shared_ptr<CancelToken> token;
  std::shared_ptr<v1::SolveEnsembleResponse> response;
  int64_t started_ms = 0;
};

void WxrouteServer::Impl::SubmitEnsemble(
    Call call, std::shared_ptr<v1::SolveEnsembleRequest> request,
    std::shared_ptr<CancelToken> token,
    std::function<void(absl::Status, v1::SolveEnsembleResponse&)> reply) {
  auto response = std::make_shared<v1::SolveEnsembleResponse>();
  auto answer = Answerer(call, reply, response);
  if (stopping.load()) return answer(absl::UnavailableError("the server is shutting down"), {});
  WorkerPool::Job job;
  job.run = [this, request, token, response, answer]() {
    auto state = std::make_shared<EnsembleState>();
    state->answer = answer;
    state->token = token;
    state->response = response;
    state->started_ms = NowUnixMs();
    state->record.started_unix_ms = state->started_ms;
    RegisterRunning(token.get());
    absl::Status s = Guarded("SolveEnsemble", [&] {
      auto plan = service->PrepareEnsemble(*request, &state->record);
      if (!plan.ok()) return plan.status();
      state->plan = std::move(*plan);
      return absl::OkStatus();
    });
    if (!s.ok()) {
      UnregisterRunning(token.get());
      state->record.finished_unix_ms = NowUnixMs();
      return answer(s, std::move(state->record));
    }
    // At most `workers` chains of member jobs; this job is the first.
    const size_t chains =
        std::min<size_t>(state->plan.run->jobs(), size_t(std::max(1, config.workers)));
    state->live.store(int(chains));
    for (size_t i = 1; i < chains; ++i) {
      if (!pool->TrySubmit(EnsembleJob(state))) EndChain(state);
    }
    EnsembleStep(state);
  };
  SubmitOrRefuse(std::move(job), answer);
}

WorkerPool::Job WxrouteServer::Impl::EnsembleJob(std::shared_ptr<EnsembleState> state) {
  WorkerPool::Job job;
  job.run = [this, state] { EnsembleStep(state); };
  job.on_drop = [this, state] {
    {
      std::lock_guard lock(state->mu);
      if (state->stopped.ok()) {
        state->stopped =
            absl::UnavailableError("the server shut down before every member was solved");
      }
    }
    EndChain(state);
  };
  return job;
}

// Solves the next job of the ensemble, then queues the one after (or goes on inline when the
// queue has no room); ends the chain when none is left or the ensemble stopped.
void WxrouteServer::Impl::EnsembleStep(const std::shared_ptr<EnsembleState>& state) {
  while (true) {
    bool stop;
    {
      std::lock_guard lock(state->mu);
      stop = !state->stopped.ok();
    }
    const size_t job = stop ? state->plan.run->jobs() : state->next.fetch_add(1);
    if (job >= state->plan.run->jobs()) return EndChain(state);
    absl::Status s = Guarded("SolveEnsemble member",
                             [&] { return state->plan.run->Run(job, state->token.get()); });
    if (!s.ok()) {
      if (absl::IsCancelled(s) || absl::IsDeadlineExceeded(s)) {
        std::lock_guard lock(state->mu);
        if (state->stopped.ok()) state->stopped = s;
      } else {
        state->plan.run->Fail(job, std::string(s.message()));  // it threw: the member failed
      }
    }
    if (pool->TrySubmit(EnsembleJob(state))) return;
  }
}

// One chain of member jobs ended; the last one answers.
void WxrouteServer::Impl::EndChain(const std::shared_ptr<EnsembleState>& state) {
  if (state->live.fetch_sub(1) != 1) return;
  UnregisterRunning(state->token.get());
  absl::Status s;
  {
    std::lock_guard lock(state->mu);
    s = state->stopped;
  }
  s = WhyStopped(s, *state->token, "ensemble");
  if (s.ok()) {
    s = Guarded("SolveEnsemble", [&] {
      RoutingService::FinishEnsemble(state->plan.run->Finish(), state->plan, state->response.get(),
                                     &state->record);
      return absl::OkStatus();
    });
  }
  state->record.finished_unix_ms = NowUnixMs();
  metrics->solve_seconds.Get().Observe(double(state->record.finished_unix_ms - state->started_ms) /
                                       1000.0);
  state->answer(s, std::move(state->record));
}

void WxrouteServer::Impl::RegisterRunning(CancelToken* token) {
  std::lock_guard lock(running_mu);
  running.insert(token);
  if (drain_expired.load()) token->Cancel();
}

void WxrouteServer::Impl::UnregisterRunning(CancelToken* token) {
  std::lock_guard lock(running_mu);
  running.erase(token);
}

void WxrouteServer::Impl::CancelAtDrainBound() {
  const auto bound =
      std::clamp(std::chrono::milliseconds(config.drain_ms), std::chrono::milliseconds(0),
                 std::chrono::milliseconds(std::chrono::hours(24 * 365)));
  std::unique_lock lock(running_mu);
  if (drained_cv.wait_for(lock, bound, [this] { return drained; })) return;
  drain_expired.store(true);
  for (CancelToken* t : running) t->Cancel();
}

absl::Status WxrouteServer::Impl::ListRuns(const v1::ListRunsRequest& in,
                                           v1::ListRunsResponse* out) {
  RunQuery q;
  if (in.has_received_from())
    q.received_from_unix_ms = TimeUtil::TimestampToMilliseconds(in.received_from());
  if (in.has_received_to())
    q.received_to_unix_ms = TimeUtil::TimestampToMilliseconds(in.received_to());
  if (!in.route_key().empty()) q.route_key = in.route_key();
  if (!in.status_code().empty()) q.status_code = in.status_code();
  q.page_size = in.page_size() == 0 ? 50 : in.page_size();
  q.page_token = in.page_token();
  auto page = log->List(q);
  if (!page.ok()) return page.status();
  for (const RunRecord& r : page->runs) RunToProto(r, out->add_runs());
  out->set_next_page_token(page->next_page_token);
  return absl::OkStatus();
}

absl::Status WxrouteServer::Impl::GetRun(const v1::GetRunRequest& in, v1::Run* out) {
  if (in.id().empty()) return absl::InvalidArgumentError("id is required");
  auto r = log->Get(in.id());
  if (!r.ok()) return r.status();
  RunToProto(*r, out);
  return absl::OkStatus();
}

}  // namespace wxroute::server
