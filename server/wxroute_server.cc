#include "server/wxroute_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/impl/server_builder_plugin.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <future>
#include <limits>
#include <set>
#include <thread>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "api/study_convert.h"
#include "core/common/data_dir.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"
#include "server/data_cache.h"
#include "server/http_front.h"
#include "server/metrics.h"
#include "server/openapi.h"
#include "server/routing_service.h"
#include "server/run_log.h"
#include "server/status_map.h"
#include "server/study_service.h"
#include "server/text_bytes.h"
#include "server/worker_pool.h"
#include "store/store_url.h"
#include "store/study_store.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {
namespace {

using google::protobuf::util::JsonPrintOptions;
using google::protobuf::util::TimeUtil;

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string ToJson(const google::protobuf::Message& m) {
  std::string out;
  JsonPrintOptions options;
  options.preserve_proto_field_names = false;  // lowerCamelCase, as the CLI prints
  const auto printed = google::protobuf::util::MessageToJsonString(m, &out, options);
  if (!printed.ok()) {  // e.g. a Timestamp out of range from the binary transport
    return nlohmann::json{{"unprintable", std::string(printed.message())}}.dump(
        -1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  return out;
}

// A study's run-log row before it runs: its route, dataset and polar, and its discretisation
// (the lattice, arc model and estimator its samples use and the grids of its ladder; left unset
// when the spec is refused). RunStudy and POST /v1/studies both start from it.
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

grpc::Status ToGrpc(const absl::Status& s) {
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

// Messages may quote request bytes: invalid UTF-8 is replaced, never thrown on.
std::string ErrorJson(const absl::Status& s) {
  return nlohmann::json{{"code", StatusCodeName(s.code())}, {"message", std::string(s.message())}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// google.protobuf.Timestamp's range (RFC 3339 years 0001 to 9999), as TimeUtil has it.
constexpr int64_t kMinTimestampSeconds = -62135596800;  // 0001-01-01T00:00:00Z
constexpr int64_t kMaxTimestampSeconds = 253402300799;  // 9999-12-31T23:59:59Z

// Every google.protobuf.Timestamp in `m` (nested and repeated included) within its range: the
// binary transport does not check what the JSON mapping refuses. The error names the field.
absl::Status CheckTimestamps(const google::protobuf::Message& m, const std::string& prefix = "") {
  const google::protobuf::Reflection* r = m.GetReflection();
  std::vector<const google::protobuf::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const google::protobuf::FieldDescriptor* f : fields) {
    if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) continue;
    const int n = f->is_repeated() ? r->FieldSize(m, f) : 1;
    for (int i = 0; i < n; ++i) {
      const google::protobuf::Message& sub =
          f->is_repeated() ? r->GetRepeatedMessage(m, f, i) : r->GetMessage(m, f);
      const std::string name =
          prefix + f->name() + (f->is_repeated() ? absl::StrFormat("[%d]", i) : "");
      if (f->message_type()->full_name() == "google.protobuf.Timestamp") {
        const auto& t = static_cast<const google::protobuf::Timestamp&>(sub);
        if (t.seconds() < kMinTimestampSeconds || t.seconds() > kMaxTimestampSeconds) {
          return absl::InvalidArgumentError(absl::StrFormat(
              "%s.seconds = %d is outside the allowed range %d to %d (0001-01-01T00:00:00Z to "
              "9999-12-31T23:59:59Z)",
              name, t.seconds(), kMinTimestampSeconds, kMaxTimestampSeconds));
        }
        if (t.nanos() < 0 || t.nanos() > 999'999'999) {
          return absl::InvalidArgumentError(absl::StrFormat(
              "%s.nanos = %d is outside the allowed range 0 to 999999999", name, t.nanos()));
        }
        continue;
      }
      if (absl::Status s = CheckTimestamps(sub, name + "."); !s.ok()) return s;
    }
  }
  return absl::OkStatus();
}

// A REST body that a handler parses as JSON or stores as text: valid UTF-8, or an error naming
// `what` and the first bad byte.
absl::Status CheckUtf8(const std::string& bytes, const std::string& what) {
  size_t bad = 0;
  if (IsValidUtf8(bytes, &bad)) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat(
      "%s is not valid UTF-8 text (byte 0x%02x at offset %d); send UTF-8 (or ASCII) text", what,
      static_cast<unsigned char>(bytes[bad]), bad));
}

// The path and query of a REST request: valid UTF-8 once percent-decoded (ids and filters end
// up in messages and in the run log).
absl::Status CheckUtf8Url(const httplib::Request& req) {
  if (Status s = CheckUtf8(req.path, "the URL path"); !s.ok()) return s;
  for (const auto& [key, value] : req.params) {
    if (Status s = CheckUtf8(key, "a query parameter name"); !s.ok()) return s;
    if (Status s = CheckUtf8(value, "query parameter " + ToValidUtf8(key)); !s.ok()) return s;
  }
  return absl::OkStatus();
}

// A POST body with a Content-Type must say application/json (parameters such as charset
// allowed); no Content-Type, or an empty body, is taken as JSON.
bool IsJsonOrUnset(const httplib::Request& req) {
  if (req.body.empty() || !req.has_header("Content-Type")) return true;
  const std::string type = absl::AsciiStrToLower(absl::StripAsciiWhitespace(
      std::string(absl::string_view(req.get_header_value("Content-Type"))
                      .substr(0, req.get_header_value("Content-Type").find(';')))));
  return type == "application/json";
}

absl::Status UnsupportedMediaType(const httplib::Request& req) {
  return absl::InvalidArgumentError(
      absl::StrFormat("Content-Type \"%s\" is not supported: send the body as application/json",
                      ToValidUtf8(req.get_header_value("Content-Type"))));
}

// Leaves gRPC reflection out of a server that needs a token (the reflection service cannot check
// it, and would hand the schema to anyone), and in otherwise. The plugin is process-wide once
// initialised, so each builder removes or adds it for itself.
class ReflectionOption final : public grpc::ServerBuilderOption {
 public:
  explicit ReflectionOption(bool enable) : enable_(enable) {}
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const std::unique_ptr<grpc::ServerBuilderPlugin>& p) {
      return p->name() == "proto_server_reflection";
    });
    if (enable_)
      plugins->push_back(std::make_unique<grpc::reflection::ProtoServerReflectionPlugin>());
  }

 private:
  bool enable_;
};

// Splits "HOST:PORT" (an IPv6 host may be in brackets).
// The bbox=WEST,SOUTH,EAST,NORTH query parameter, in degrees.
StatusOr<std::vector<double>> ParseBbox(const httplib::Request& req) {
  std::vector<double> v;
  for (absl::string_view part : absl::StrSplit(req.get_param_value("bbox"), ',')) {
    double x = 0;
    if (!absl::SimpleAtod(std::string(part), &x)) break;
    v.push_back(x);
  }
  if (v.size() != 4) {
    return absl::InvalidArgumentError(
        "bbox is required as WEST,SOUTH,EAST,NORTH in degrees, e.g. bbox=-152,-19,-148,-16");
  }
  return v;
}

// Moves a value out of `result` into `out`, or returns its error.
template <typename T>
absl::Status Assign(StatusOr<T> result, T* out) {
  if (!result.ok()) return result.status();
  *out = std::move(*result);
  return absl::OkStatus();
}

bool SplitListen(const std::string& listen, std::string* host, int* port) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos) return false;
  *host = listen.substr(0, colon);
  if (host->size() > 2 && host->front() == '[' && host->back() == ']') {
    *host = host->substr(1, host->size() - 2);
  }
  return absl::SimpleAtoi(listen.substr(colon + 1), port);
}

// Registers REST routes on the HTTP server and records each method and pattern, so that the
// OpenAPI document (server/openapi.h) can be checked against what is really served.
class RouteRecorder {
 public:
  RouteRecorder(httplib::Server& http, std::vector<RegisteredRoute>* out)
      : http_(http), out_(out) {}
  template <typename Handler>
  void Get(const std::string& pattern, Handler handler) {
    out_->push_back({"get", pattern});
    http_.Get(pattern, std::move(handler));
  }
  template <typename Handler>
  void Post(const std::string& pattern, Handler handler) {
    out_->push_back({"post", pattern});
    http_.Post(pattern, std::move(handler));
  }
  template <typename Handler>
  void Put(const std::string& pattern, Handler handler) {
    out_->push_back({"put", pattern});
    http_.Put(pattern, std::move(handler));
  }

 private:
  httplib::Server& http_;
  std::vector<RegisteredRoute>* out_;
};

}  // namespace

class WxrouteServer::Impl {
 public:
  explicit Impl(ServerConfig c) : config(std::move(c)) {}

  // What every request leaves in the run log, whatever its outcome.
  struct Call {
    std::string method, transport, peer, request_json;
    int64_t received_ms = 0;
  };

  // "Bearer TOKEN"; the scheme is case-insensitive (RFC 7235), the token compared in constant
  // time.
  absl::Status Authorize(const std::string& authorization) const {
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

  // Rows for requests that failed authentication: at most kUnauthenticatedRowsBurst at once and
  // kUnauthenticatedRowsPerSecond on average (the run log keeps no body for them either); the
  // rest are counted in wxroute_unlogged_requests_total only.
  static constexpr double kUnauthenticatedRowsPerSecond = 10;
  static constexpr double kUnauthenticatedRowsBurst = 100;
  void RecordRejected(const Call& call, const absl::Status& s, RunRecord record = {}) {
    if (s.code() == absl::StatusCode::kUnauthenticated) {
      std::lock_guard lock(unauthenticated_mu);
      const double now = double(NowUnixMs()) / 1000.0;
      unauthenticated_tokens = std::min(
          kUnauthenticatedRowsBurst,
          unauthenticated_tokens + (now - unauthenticated_at) * kUnauthenticatedRowsPerSecond);
      unauthenticated_at = now;
      if (unauthenticated_tokens < 1) {
        unlogged.fetch_add(1);
        metrics->requests.Labels({call.method, StatusCodeName(s.code()), call.transport})
            .Increment();
        return;
      }
      unauthenticated_tokens -= 1;
    }
    Record(call, std::move(record), s);
  }

  // Writes the run-log row (before the client is answered: nothing acknowledged is lost) and
  // counts the request. Returns the run id ("" if the log failed, which is logged).
  // When `log_error` is given, it receives the run log's failure (then the request must not be
  // acknowledged as done: its row is not stored).
  std::string Record(const Call& call, RunRecord record, const absl::Status& status,
                     absl::Status* log_error = nullptr) {
    auto id = log->Insert(RowFor(call, std::move(record), status));
    if (!id.ok()) {
      spdlog::error("run log: {}", std::string(id.status().message()));
      if (log_error != nullptr) *log_error = id.status();
      return "";
    }
    return *id;
  }

  // Record's row for a request, and its count, without writing it.
  RunRecord RowFor(const Call& call, RunRecord record, const absl::Status& status) {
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

  // The one way a pooled request is answered: whatever happens (a solve that throws, a drop at
  // shutdown, a full queue), the run is logged and `reply` called exactly once, with the run id
  // in the response (cleared on failure). The row is handed to the run log's writer
  // (InsertAsync) and `reply` called by it once the row is durable, so the worker goes on to
  // the next solve while the batch syncs (docs/storage.md).
  template <typename Response>
  std::function<void(absl::Status, RunRecord)> Answerer(
      const Call& call, std::function<void(absl::Status, Response&)> reply,
      std::shared_ptr<Response> response) {
    auto answered = std::make_shared<std::atomic<bool>>(false);
    return [this, call, reply = std::move(reply), response, answered](absl::Status s,
                                                                      RunRecord record) {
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

  // Runs a solve on the worker pool; `reply` is called exactly once with the outcome (on a
  // worker, or at once when the queue is full or the server is stopping).
  void SubmitSolve(Call call, std::shared_ptr<v1::SolveRouteRequest> request,
                   std::shared_ptr<CancelToken> token,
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
      if (s.code() == absl::StatusCode::kCancelled && token->DeadlinePassed()) {
        s = absl::DeadlineExceededError("the deadline passed during the solve; it was stopped");
      } else if (s.code() == absl::StatusCode::kCancelled && drain_expired.load()) {
        s = absl::UnavailableError(
            "the server shut down before this solve finished (drain bound reached); it was "
            "stopped");
      }
      record.finished_unix_ms = NowUnixMs();
      metrics->solve_seconds.Get().Observe(
          double(record.finished_unix_ms - record.started_unix_ms) / 1000.0);
      if (!s.ok()) response->Clear();
      answer(s, std::move(record));
    };
    job.on_drop = [answer]() {
      answer(absl::UnavailableError("the server shut down before this request could be solved"),
             {});
    };
    if (!pool->TrySubmit(std::move(job))) {
      answer(absl::ResourceExhaustedError(
                 absl::StrFormat("all %d workers are busy and the queue of %d is full; retry later",
                                 config.workers, config.queue_capacity)),
             {});
    }
  }

  // Runs a SolveEnsemble on the worker pool: one job prepares (checks, loads, plans), then
  // every member (and each performance solve) is a job of its own. A member job queues the
  // next one when it ends, so an ensemble takes turns with the other requests in the FIFO
  // queue; at most `workers` of its jobs are in the pool at once. No thread waits for the
  // others: the job that finishes last answers. Cancellation and deadlines reach every member
  // through the shared token; every job answers whatever it throws. `reply` is called exactly
  // once (on a worker, or at once when the queue is full or the server is stopping).
  struct EnsembleState {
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

  void SubmitEnsemble(Call call, std::shared_ptr<v1::SolveEnsembleRequest> request,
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
    job.on_drop = [answer]() {
      answer(absl::UnavailableError("the server shut down before this request could be solved"),
             {});
    };
    if (!pool->TrySubmit(std::move(job))) {
      answer(absl::ResourceExhaustedError(
                 absl::StrFormat("all %d workers are busy and the queue of %d is full; retry later",
                                 config.workers, config.queue_capacity)),
             {});
    }
  }

  WorkerPool::Job EnsembleJob(std::shared_ptr<EnsembleState> state) {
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
  void EnsembleStep(const std::shared_ptr<EnsembleState>& state) {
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
  void EndChain(const std::shared_ptr<EnsembleState>& state) {
    if (state->live.fetch_sub(1) != 1) return;
    UnregisterRunning(state->token.get());
    absl::Status s;
    {
      std::lock_guard lock(state->mu);
      s = state->stopped;
    }
    if (s.code() == absl::StatusCode::kCancelled && state->token->DeadlinePassed()) {
      s = absl::DeadlineExceededError("the deadline passed during the ensemble; it was stopped");
    } else if (s.code() == absl::StatusCode::kCancelled && drain_expired.load()) {
      s = absl::UnavailableError(
          "the server shut down before this ensemble finished (drain bound reached); it was "
          "stopped");
    }
    if (s.ok()) {
      s = Guarded("SolveEnsemble", [&] {
        RoutingService::FinishEnsemble(state->plan.run->Finish(), state->plan,
                                       state->response.get(), &state->record);
        return absl::OkStatus();
      });
    }
    state->record.finished_unix_ms = NowUnixMs();
    metrics->solve_seconds.Get().Observe(
        double(state->record.finished_unix_ms - state->started_ms) / 1000.0);
    state->answer(s, std::move(state->record));
  }

  // `fn` with anything it throws turned into a status, so that a job always answers.
  template <typename Fn>
  absl::Status Guarded(const char* what, Fn fn) {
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

  // RoutingService::SolveRoute with anything it throws turned into a status, so that a job
  // always answers (the pool would swallow the exception and leave the caller waiting).
  absl::Status SolveGuarded(const v1::SolveRouteRequest& request, CancelToken* token,
                            v1::SolveRouteResponse* response, RunRecord* record) {
    return Guarded("SolveRoute",
                   [&] { return service->SolveRoute(request, token, response, record); });
  }

  // The tokens of the running solves, so that Shutdown can stop them at the drain bound. A
  // solve that starts after that is stopped at once.
  void RegisterRunning(CancelToken* token) {
    std::lock_guard lock(running_mu);
    running.insert(token);
    if (drain_expired.load()) token->Cancel();
  }
  void UnregisterRunning(CancelToken* token) {
    std::lock_guard lock(running_mu);
    running.erase(token);
  }
  // Waits for the drain bound (or until `drained`), then cancels the running solves.
  void CancelAtDrainBound() {
    const auto bound =
        std::clamp(std::chrono::milliseconds(config.drain_ms), std::chrono::milliseconds(0),
                   std::chrono::milliseconds(std::chrono::hours(24 * 365)));
    std::unique_lock lock(running_mu);
    if (drained_cv.wait_for(lock, bound, [this] { return drained; })) return;
    drain_expired.store(true);
    for (CancelToken* t : running) t->Cancel();
  }

  // Runs a quick request inline and logs it, with what `fn` put in `record` when given.
  template <typename Fn>
  absl::Status Quick(Call call, Fn fn, RunRecord* record = nullptr) {
    absl::Status s = stopping.load() ? absl::UnavailableError("the server is shutting down") : fn();
    RecordRejected(call, s, record ? std::move(*record) : RunRecord{});
    return s;
  }

  // Ready: not stopping, and the gRPC listener answers a health check over loopback (this is
  // asked over HTTP, so both transports are accepting when it answers SERVING).
  absl::Status CheckGrpcServing();

  absl::Status ListRuns(const v1::ListRunsRequest& in, v1::ListRunsResponse* out) {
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

  absl::Status GetRun(const v1::GetRunRequest& in, v1::Run* out) {
    if (in.id().empty()) return absl::InvalidArgumentError("id is required");
    auto r = log->Get(in.id());
    if (!r.ok()) return r.status();
    RunToProto(*r, out);
    return absl::OkStatus();
  }

  void StartHttp();

  ServerConfig config;
  std::unique_ptr<RunLog> log;
  std::unique_ptr<DataCache> cache;
  MetricsRegistry registry;
  std::unique_ptr<ServerMetrics> metrics;
  std::unique_ptr<WorkerPool> pool;
  std::unique_ptr<RoutingService> service;
  std::unique_ptr<StudyStore> studies_store;
  std::unique_ptr<StudyService> studies;
  std::unique_ptr<v1::Routing::CallbackService> grpc_service;
  std::unique_ptr<grpc::Server> grpc_server;
  int grpc_port = 0;
  HttpFront http;
  std::vector<RegisteredRoute> rest_routes;  // as StartHttp registered them
  std::thread http_thread;
  std::shared_ptr<grpc::Channel> self_channel;  // to our own gRPC port, for /readyz
  std::mutex unauthenticated_mu;
  double unauthenticated_tokens = kUnauthenticatedRowsBurst;  // guarded by unauthenticated_mu
  double unauthenticated_at = 0;                              // guarded by unauthenticated_mu
  std::atomic<int64_t> unlogged{0};
  int http_port = 0;
  int http_listen_fd = -1;  // the listening socket, seen through the socket-options hook
  std::atomic<bool> stopping{false};
  std::mutex running_mu;
  std::set<CancelToken*> running;  // guarded by running_mu
  std::condition_variable drained_cv;
  bool drained = false;  // guarded by running_mu: the pool has drained
  std::atomic<bool> drain_expired{false};
  std::mutex done_mu;
  std::condition_variable done_cv;
  bool done = false;
  std::once_flag shutdown_once;
};

namespace {

// The gRPC side: solves go to the pool through a reactor that cancels the solve when the client
// goes away or the deadline passes; the quick calls answer inline.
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
    auto token = std::make_shared<CancelToken>();
    const auto deadline = ctx->deadline();
    if (deadline != std::chrono::system_clock::time_point::max()) {
      token->SetDeadline(std::chrono::steady_clock::now() +
                         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             deadline - std::chrono::system_clock::now()));
    }
    auto* stream = new StudyStream(token, &s_->stopping);
    WxrouteServer::Impl::Call call{"RunStudy", "grpc", ctx->peer(), ToJson(*request), NowUnixMs()};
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
    auto token = std::make_shared<CancelToken>();
    const auto deadline = ctx->deadline();
    if (deadline != std::chrono::system_clock::time_point::max()) {
      token->SetDeadline(std::chrono::steady_clock::now() +
                         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             deadline - std::chrono::system_clock::now()));
    }
    auto* reactor = new SolveReactor(token);
    WxrouteServer::Impl::Call call{method, "grpc", ctx->peer(), ToJson(*request), NowUnixMs()};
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
    WxrouteServer::Impl::Call call{method, "grpc", ctx->peer(), ToJson(request), NowUnixMs()};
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

absl::Status WxrouteServer::Impl::CheckGrpcServing() {
  if (stopping.load()) return absl::UnavailableError("the server is shutting down");
  // grpc.health.v1.Health/Check with an empty HealthCheckRequest; the answer
  // HealthCheckResponse{status = SERVING (1)} is the two bytes 08 01.
  grpc::Slice empty;
  grpc::ByteBuffer request(&empty, 1), response;  // a valid, empty message (not a null buffer)
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  grpc::GenericStub stub(self_channel);
  std::promise<grpc::Status> result;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&result](grpc::Status st) { result.set_value(std::move(st)); });
  const grpc::Status st = result.get_future().get();
  if (!st.ok()) {
    return absl::UnavailableError(absl::StrFormat("the gRPC listener (port %d) does not answer: %s",
                                                  grpc_port, st.error_message()));
  }
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response.Dump(&slices).ok()) {
    for (const grpc::Slice& sl : slices) {
      bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
    }
  }
  if (bytes != std::string("\x08\x01", 2)) {
    return absl::UnavailableError("the gRPC health service does not report SERVING");
  }
  return absl::OkStatus();
}

void WxrouteServer::Impl::StartHttp() {
  // The web front end (client/web, built into dist/) at /.
  const std::string web_dir = config.web_dir.empty() ? WXROUTE_BUILT_IN_WEB_DIR : config.web_dir;
  std::error_code ec;
  if (std::filesystem::is_regular_file(std::filesystem::path(web_dir) / "index.html", ec)) {
    http.set_mount_point("/", web_dir);
    spdlog::info("serving the web front end from {}", web_dir);
  } else {
    spdlog::warn("no web front end at {} (run `make web`); / answers 404", web_dir);
    http.Get("/", [web_dir](const httplib::Request&, httplib::Response& res) {
      res.status = 404;
      res.set_content(
          ErrorJson(absl::NotFoundError(
              "the web front end is not built: run `make web` (looked in " + web_dir + ")")),
          "application/json");
    });
  }
  http.set_payload_max_length(size_t(config.max_request_bytes));
  http.set_socket_options([this](socket_t sock) {
    httplib::default_socket_options(sock);
    http_listen_fd = sock;
  });
  auto reply_error = [](httplib::Response& res, const absl::Status& s) {
    res.status = HttpStatusFor(s.code());
    res.set_content(ErrorJson(s), "application/json");
  };
  auto peer = [](const httplib::Request& req) {
    return absl::StrFormat("http:%s:%d", req.remote_addr, req.remote_port);
  };
  // The quick endpoints: run inline, log, answer JSON.
  auto quick = [this, reply_error, peer](const char* method, const httplib::Request& req,
                                         httplib::Response& res, auto fn,
                                         RunRecord* record = nullptr) {
    Call call{method, "http", peer(req), req.body, NowUnixMs()};
    const google::protobuf::Message* message = nullptr;
    bool media_type_ok = true;
    absl::Status s = Quick(
        call,
        [&]() -> absl::Status {
          const absl::Status auth = Authorize(req.get_header_value("Authorization"));
          if (!auth.ok()) return auth;
          if (Status u = CheckUtf8Url(req); !u.ok()) return u;
          if (req.method == "POST" && !IsJsonOrUnset(req)) {
            media_type_ok = false;
            return UnsupportedMediaType(req);
          }
          return fn(&message);
        },
        record);
    if (!s.ok()) {
      reply_error(res, s);
      if (!media_type_ok) res.status = 415;
      return;
    }
    res.set_content(message ? ToJson(*message) : "{}", "application/json");
  };

  // A solve over REST: checked (authorisation, media type, UTF-8, JSON), run on the pool
  // through `submit` with the HTTP deadline, answered when it is done.
  auto solve = [this, reply_error, peer](const char* method, const char* body_name,
                                         const httplib::Request& req, httplib::Response& res,
                                         auto request, auto* response_tag, auto submit) {
    using Response = std::remove_pointer_t<decltype(response_tag)>;
    Call call{method, "http", peer(req), req.body, NowUnixMs()};
    absl::Status checked = Authorize(req.get_header_value("Authorization"));
    const bool media_type_ok = IsJsonOrUnset(req);
    if (checked.ok() && !media_type_ok) checked = UnsupportedMediaType(req);
    if (checked.ok()) {
      checked = CheckUtf8(req.body, absl::StrFormat("the body (a %s in JSON)", body_name));
    }
    if (!checked.ok()) {
      RecordRejected(call, checked);
      reply_error(res, checked);
      if (!media_type_ok && checked.code() == absl::StatusCode::kInvalidArgument) res.status = 415;
      return;
    }
    const auto parsed = google::protobuf::util::JsonStringToMessage(req.body, request.get());
    if (!parsed.ok()) {
      const absl::Status s = absl::InvalidArgumentError(absl::StrFormat(
          "the body is not a %s in JSON: %s", body_name, std::string(parsed.message())));
      Record(call, {}, s);
      return reply_error(res, s);
    }
    auto token = std::make_shared<CancelToken>();
    token->SetDeadline(std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(config.http_timeout_ms));
    // The answer is moved here and serialised on this thread, not on the run log's writer.
    std::promise<std::pair<absl::Status, Response>> promise;
    auto future = promise.get_future();
    submit(std::move(call), request, token, [&promise](absl::Status s, Response& r) {
      std::pair<absl::Status, Response> out{s, Response()};
      if (s.ok()) out.second.Swap(&r);
      promise.set_value(std::move(out));
    });
    auto [status, answer] = future.get();
    if (!status.ok()) return reply_error(res, status);
    res.set_content(ToJson(answer), "application/json");
  };
  RouteRecorder routes(http, &rest_routes);
  routes.Post("/v1/routes:solve", [this, solve](const httplib::Request& req,
                                                httplib::Response& res) {
    solve("SolveRoute", "SolveRouteRequest", req, res, std::make_shared<v1::SolveRouteRequest>(),
          static_cast<v1::SolveRouteResponse*>(nullptr),
          [this](auto&&... args) { SubmitSolve(std::forward<decltype(args)>(args)...); });
  });
  routes.Post("/v1/routes:solveEnsemble", [this, solve](const httplib::Request& req,
                                                        httplib::Response& res) {
    solve("SolveEnsemble", "SolveEnsembleRequest", req, res,
          std::make_shared<v1::SolveEnsembleRequest>(),
          static_cast<v1::SolveEnsembleResponse*>(nullptr),
          [this](auto&&... args) { SubmitEnsemble(std::forward<decltype(args)>(args)...); });
  });
  routes.Get("/v1/datasets", [quick, this](const httplib::Request& req, httplib::Response& res) {
    v1::ListDatasetsResponse out;
    quick("ListDatasets", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      return service->ListDatasets(&out);
    });
  });
  routes.Get("/v1/polars", [quick, this](const httplib::Request& req, httplib::Response& res) {
    v1::ListPolarsResponse out;
    quick("ListPolars", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      return service->ListPolars(&out);
    });
  });
  routes.Put(R"(/v1/polars/([^/]+))",
             [quick, this](const httplib::Request& req, httplib::Response& res) {
               v1::PutPolarResponse out;
               quick("PutPolar", req, res, [&](const google::protobuf::Message** m) {
                 *m = &out;
                 v1::PutPolarRequest in;
                 in.set_id(req.matches[1]);
                 if (Status u = CheckUtf8(req.body, "the polar text"); !u.ok()) return u;
                 in.set_text(req.body);
                 return service->PutPolar(in, &out);
               });
             });
  routes.Get("/v1/runs", [quick, this](const httplib::Request& req, httplib::Response& res) {
    v1::ListRunsResponse out;
    quick("ListRuns", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      v1::ListRunsRequest in;
      for (const char* key : {"receivedFrom", "receivedTo"}) {
        if (!req.has_param(key)) continue;
        google::protobuf::Timestamp t;
        if (!TimeUtil::FromString(req.get_param_value(key), &t)) {
          return absl::InvalidArgumentError(
              absl::StrFormat("%s must be an RFC 3339 time such as 2000-07-01T00:00:00Z", key));
        }
        *(std::string(key) == "receivedFrom" ? in.mutable_received_from()
                                             : in.mutable_received_to()) = t;
      }
      in.set_route_key(req.get_param_value("routeKey"));
      in.set_status_code(req.get_param_value("statusCode"));
      in.set_page_token(req.get_param_value("pageToken"));
      if (req.has_param("pageSize")) {
        int size = 0;
        if (!absl::SimpleAtoi(req.get_param_value("pageSize"), &size)) {
          return absl::InvalidArgumentError("pageSize must be a whole number from 1 to 1000");
        }
        in.set_page_size(size);
      }
      return ListRuns(in, &out);
    });
  });
  routes.Get(R"(/v1/runs/([^/]+))",
             [quick, this](const httplib::Request& req, httplib::Response& res) {
               v1::Run out;
               quick("GetRun", req, res, [&](const google::protobuf::Message** m) {
                 *m = &out;
                 v1::GetRunRequest in;
                 in.set_id(req.matches[1]);
                 return GetRun(in, &out);
               });
             });
  routes.Get("/v1/land", [quick, this](const httplib::Request& req, httplib::Response& res) {
    std::string body;
    quick("GetLand", req, res, [&](const google::protobuf::Message**) -> absl::Status {
      auto bbox = ParseBbox(req);
      if (!bbox.ok()) return bbox.status();
      const std::vector<double>& v = *bbox;
      const BoundingBox box{v[1], v[3], v[0], v[2]};
      auto json = service->LandGeoJson(box, req.get_param_value("resolution"));
      if (!json.ok()) return json.status();
      body = std::move(*json);
      return absl::OkStatus();
    });
    if (res.status == -1 || res.status == 200) res.set_content(body, "application/geo+json");
  });
  routes.Get(R"(/v1/datasets/([^/]+)/wind)", [quick, this](const httplib::Request& req,
                                                           httplib::Response& res) {
    v1::WindField out;
    quick("GetWindField", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      v1::GetWindFieldRequest in;
      in.set_dataset_id(req.matches[1]);
      google::protobuf::Timestamp t;
      if (!TimeUtil::FromString(req.get_param_value("time"), &t)) {
        return absl::InvalidArgumentError(
            "time is required: an RFC 3339 UTC time such as "
            "2000-07-01T00:00:00Z");
      }
      *in.mutable_time() = t;
      auto bbox = ParseBbox(req);
      if (!bbox.ok()) return bbox.status();
      const std::vector<double>& v = *bbox;
      in.set_lon_min(v[0]);
      in.set_lat_min(v[1]);
      in.set_lon_max(v[2]);
      in.set_lat_max(v[3]);
      if (req.has_param("step")) {
        double step = 0;
        if (!absl::SimpleAtod(req.get_param_value("step"), &step)) {
          return absl::InvalidArgumentError("step must be a number of degrees");
        }
        in.set_step_deg(step);
      }
      return service->GetWindField(in, &out);
    });
  });
  routes.Post("/v1/studies", [quick, this](const httplib::Request& req, httplib::Response& res) {
    v1::Study out;
    RunRecord record;
    quick(
        "StartStudy", req, res,
        [&](const google::protobuf::Message** m) -> absl::Status {
          *m = &out;
          v1::StudySpec spec;
          if (Status u = CheckUtf8(req.body, "the body (a StudySpec in JSON)"); !u.ok()) return u;
          if (Status s = api::JsonToProto(req.body, &spec); !s.ok()) return s;
          record = StudyRunRecord(spec);
          return Assign(studies->Start(spec), &out);
        },
        &record);
    if (res.status == -1 || res.status == 200) res.status = 202;
  });
  routes.Get("/v1/studies", [quick, this](const httplib::Request& req, httplib::Response& res) {
    v1::ListStudiesResponse out;
    quick("ListStudies", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      return studies->List(&out);
    });
  });
  routes.Get(R"(/v1/studies/([^/:]+))", [quick, this](const httplib::Request& req,
                                                      httplib::Response& res) {
    v1::Study out;
    quick("GetStudy", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      return Assign(studies->Get(req.matches[1], req.get_param_value("view")), &out);
    });
  });
  routes.Post(R"(/v1/studies/([^/:]+):cancel)", [quick, this](const httplib::Request& req,
                                                              httplib::Response& res) {
    v1::Study out;
    quick("CancelStudy", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      return Assign(studies->Cancel(req.matches[1]), &out);
    });
  });
  routes.Get(R"(/v1/studies/([^/:]+)/results)", [quick, this](const httplib::Request& req,
                                                              httplib::Response& res) {
    v1::ListStudyResultsResponse out;
    quick("ListStudyResults", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      v1::ListStudyResultsRequest in;
      in.set_id(req.matches[1]);
      in.set_page_token(req.get_param_value("pageToken"));
      if (req.has_param("pageSize")) {
        int size = 0;
        if (!absl::SimpleAtoi(req.get_param_value("pageSize"), &size)) {
          return absl::InvalidArgumentError("pageSize must be a whole number from 1 to 500");
        }
        in.set_page_size(size);
      }
      return studies->ListResults(in, &out);
    });
  });
  routes.Get(R"(/v1/studies/([^/:]+)/figures/([A-Za-z0-9_]+)\.([a-z]+))",
             [quick, this](const httplib::Request& req, httplib::Response& res) {
               std::string body;
               const std::string ext = req.matches[3];
               quick("GetStudyFigure", req, res,
                     [&](const google::protobuf::Message**) -> absl::Status {
                       auto f = studies->Figure(req.matches[1], req.matches[2], ext);
                       if (!f.ok()) return f.status();
                       body = std::move(*f);
                       return absl::OkStatus();
                     });
               if (res.status == -1 || res.status == 200) {
                 res.set_content(body, ext == "svg" ? "image/svg+xml" : "text/csv");
               }
             });
  routes.Get("/healthz", [this](const httplib::Request&, httplib::Response& res) {
    const bool serving = !stopping.load();
    res.status = serving ? 200 : 503;
    res.set_content(serving ? R"({"status":"SERVING"})" : R"({"status":"NOT_SERVING"})",
                    "application/json");
  });
  // Readiness: 200 only while both transports accept (this answers over HTTP and asks the gRPC
  // listener); 503 with the reason otherwise. Liveness stays /healthz (or the gRPC health check).
  routes.Get("/readyz", [this](const httplib::Request&, httplib::Response& res) {
    const absl::Status s = CheckGrpcServing();
    res.status = s.ok() ? 200 : 503;
    res.set_content(
        s.ok()
            ? R"({"status":"SERVING","grpc":"SERVING","http":"SERVING"})"
            : nlohmann::json{{"status", "NOT_SERVING"}, {"message", std::string(s.message())}}.dump(
                  -1, ' ', false, nlohmann::json::error_handler_t::replace),
        "application/json");
  });
  routes.Get("/metrics", [this, reply_error](const httplib::Request& req, httplib::Response& res) {
    const absl::Status auth = Authorize(req.get_header_value("Authorization"));
    if (!auth.ok()) return reply_error(res, auth);
    res.set_content(registry.Render(), "text/plain; version=0.0.4");
  });
  // The OpenAPI document of the routes above (public, like /healthz).
  routes.Get("/v1/openapi.json", [](const httplib::Request&, httplib::Response& res) {
    static const std::string document = OpenApiDocument();
    res.set_content(document, "application/json");
  });
  http.set_exception_handler(
      [reply_error](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown";
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        spdlog::error("HTTP {} {}: {}", req.method, req.path, what);
        reply_error(res, absl::InternalError("internal error"));
      });
  http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    const absl::Status s =
        res.status == 404 ? absl::NotFoundError("no such endpoint: " + req.method + " " + req.path)
                          : absl::Status(absl::StatusCode::kInvalidArgument,
                                         absl::StrFormat("HTTP %d", res.status));
    res.set_content(ErrorJson(s), "application/json");
  });
}

StatusOr<std::unique_ptr<WxrouteServer>> WxrouteServer::Start(const ServerConfig& config) {
  if (Status s = ValidateServerConfig(config); !s.ok()) return s;
  auto impl = std::make_unique<Impl>(config);
  spdlog::info("wxroute-server {} starting: {}", WXROUTE_VERSION, DescribeServerConfig(config));
  std::string db_password;
  if (!config.db_password_file.empty()) {
    auto password = store::ReadPasswordFile(config.db_password_file);
    if (!password.ok()) return password.status();
    db_password = *std::move(password);
  }
  auto log = RunLog::Open(config.db_path, db_password);
  if (!log.ok()) return log.status();
  impl->log = std::move(*log);
  spdlog::info("run log: {} ({})", impl->log->path(), impl->log->backend());
  // Local files (user polars, the default SQLite study store) sit next to a SQLite run log, or in
  // the working directory when the run log is a PostgreSQL database.
  const std::filesystem::path local_dir =
      store::IsPostgresUrl(config.db_path)
          ? std::filesystem::current_path()
          : std::filesystem::absolute(store::ParseStoreLocation(config.db_path)->target).parent_path();
  const std::string data_dir = config.data_dir.empty() ? DefaultDataDir() : config.data_dir;
  std::string polar_dir = config.user_polar_dir;
  if (polar_dir.empty()) polar_dir = (local_dir / "polars").string();
  impl->cache = std::make_unique<DataCache>(data_dir, polar_dir, config.cache_bytes);
  impl->metrics = std::make_unique<ServerMetrics>(impl->registry);
  impl->pool = std::make_unique<WorkerPool>(config.workers, size_t(config.queue_capacity));
  {
    WorkerPool* pool = impl->pool.get();
    DataCache* cache = impl->cache.get();
    impl->metrics->queue_depth.Bind({}, [pool] { return double(pool->queue_depth()); });
    impl->metrics->busy_workers.Bind({}, [pool] { return double(pool->busy_workers()); });
    for (const char* kind : {"dataset", "polar"}) {
      const bool ds = std::string(kind) == "dataset";
      auto stats = [cache, ds] { return ds ? cache->DatasetStats() : cache->PolarStats(); };
      impl->metrics->cache_hits.Bind({kind}, [stats] { return double(stats().hits); });
      impl->metrics->cache_misses.Bind({kind}, [stats] { return double(stats().misses); });
      impl->metrics->cache_evictions.Bind({kind}, [stats] { return double(stats().evictions); });
      impl->metrics->cache_bytes.Bind({kind}, [stats] { return double(stats().bytes); });
    }
  }
  ServiceLimits limits;
  limits.max_arcs_per_grid = config.max_arcs_per_grid;
  limits.max_request_bytes = size_t(config.max_request_bytes);
  impl->service = std::make_unique<RoutingService>(impl->cache.get(), limits);
  // The study store defaults to the run log's PostgreSQL database, or to studies.db next to a
  // SQLite run log.
  std::string study_db = config.study_db_path;
  if (study_db.empty()) {
    study_db = store::IsPostgresUrl(config.db_path) ? config.db_path : (local_dir / "studies.db").string();
  }
  auto store = StudyStore::Open(study_db, db_password);
  if (!store.ok()) return store.status();
  impl->studies_store = std::move(*store);
  StudyLimits study_limits;
  study_limits.max_solves = config.max_study_solves;
  // A study's grids are solved with the router's default budget (StudyRouteRequest), so the
  // check before storing may not allow more than that.
  study_limits.max_arcs_per_grid = std::min<int64_t>(config.max_arcs_per_grid, kDefaultMaxArcs);
  impl->studies = std::make_unique<StudyService>(impl->service.get(), impl->studies_store.get(),
                                                 impl->pool.get(), config.workers, study_limits,
                                                 config.study_lease_ms);

  grpc::EnableDefaultHealthCheckService(true);
  impl->grpc_service = std::make_unique<GrpcRouting>(impl.get());
  grpc::ServerBuilder builder;
  builder.SetOption(std::make_unique<ReflectionOption>(config.bearer_token.empty()));
  builder.AddListeningPort(config.grpc_listen, grpc::InsecureServerCredentials(), &impl->grpc_port);
  builder.RegisterService(impl->grpc_service.get());
  builder.SetMaxReceiveMessageSize(int(config.max_request_bytes));
  impl->grpc_server = builder.BuildAndStart();
  if (!impl->grpc_server || impl->grpc_port == 0) {
    return absl::UnavailableError(absl::StrFormat(
        "cannot listen for gRPC on %s (in use, or not a local address?)", config.grpc_listen));
  }
  impl->grpc_server->GetHealthCheckService()->SetServingStatus(true);
  {
    std::string host;
    int unused = 0;
    SplitListen(config.grpc_listen, &host, &unused);
    if (host.empty() || host == "0.0.0.0") host = "127.0.0.1";
    if (host == "::") host = "::1";
    if (host.find(':') != std::string::npos) host = "[" + host + "]";
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_ENABLE_HTTP_PROXY, 0);
    impl->self_channel = grpc::CreateCustomChannel(absl::StrFormat("%s:%d", host, impl->grpc_port),
                                                   grpc::InsecureChannelCredentials(), args);
  }

  impl->StartHttp();
  std::string host;
  int port = 0;
  if (!SplitListen(config.http_listen, &host, &port)) {
    return InvalidArgument("http_listen \"%s\" is not HOST:PORT", config.http_listen);
  }
  impl->http_port = port == 0 ? impl->http.bind_to_any_port(host)
                              : (impl->http.bind_to_port(host, port) ? port : -1);
  if (impl->http_port <= 0) {
    impl->grpc_server->Shutdown();
    return absl::UnavailableError(absl::StrFormat(
        "cannot listen for HTTP on %s (in use, or not a local address?)", config.http_listen));
  }
  // cpp-httplib 0.11 listens with a backlog of 5: a burst of new connections overflows it and
  // the kernel drops or resets some of them, unanswered and unlogged. Listening again on the
  // bound socket raises the backlog (Linux updates it in place).
  if (impl->http_listen_fd >= 0 && ::listen(impl->http_listen_fd, SOMAXCONN) != 0) {
    spdlog::warn("cannot raise the HTTP listen backlog: {}", std::strerror(errno));
  }
  {
    StudyService* st = impl->studies.get();
    impl->metrics->study_departures.Bind({"solved"},
                                         [st] { return double(st->departures_solved()); });
    impl->metrics->study_departures.Bind({"stored"},
                                         [st] { return double(st->departures_from_store()); });
    impl->metrics->study_solves.Bind({}, [st] { return double(st->solves()); });
  }
  impl->studies->ResumeAll();
  {
    HttpFront* front = &impl->http;
    Impl* raw = impl.get();
    impl->registry
        .AddGauge("wxroute_http_open_connections", "REST connections open, idle ones included")
        .Bind({}, [front] { return double(front->open_connections()); });
    impl->registry
        .AddCounter("wxroute_http_refused_connections_total",
                    "REST connections answered 503 because http_max_connections were open")
        .Bind({}, [front] { return double(front->refused_connections()); });
    impl->registry
        .AddCounter("wxroute_unlogged_requests_total",
                    "Requests that failed authentication beyond the run log's rate for them")
        .Bind({}, [raw] { return double(raw->unlogged.load()); });
  }
  HttpFrontOptions http_options;
  http_options.threads = config.http_threads;
  http_options.max_connections = config.http_max_connections;
  http_options.keep_alive_ms = config.http_keep_alive_ms;
  http_options.header_timeout_ms = config.http_header_timeout_ms;
  http_options.read_timeout_ms = config.http_read_timeout_ms;
  Impl* raw = impl.get();
  impl->http_thread = std::thread([raw, http_options] { raw->http.Serve(http_options); });
  spdlog::info("serving gRPC on port {} and REST on port {} with {} workers", impl->grpc_port,
               impl->http_port, config.workers);
  return std::unique_ptr<WxrouteServer>(new WxrouteServer(std::move(impl)));
}

WxrouteServer::WxrouteServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WxrouteServer::~WxrouteServer() { Shutdown(); }

int WxrouteServer::grpc_port() const { return impl_->grpc_port; }
int WxrouteServer::http_port() const { return impl_->http_port; }

const std::vector<RegisteredRoute>& WxrouteServer::rest_routes() const {
  return impl_->rest_routes;
}

void WxrouteServer::Shutdown() {
  std::call_once(impl_->shutdown_once, [this] {
    Impl& s = *impl_;
    spdlog::info("shutting down: NOT_SERVING, draining for up to {} ms", s.config.drain_ms);
    s.grpc_server->GetHealthCheckService()->SetServingStatus(false);
    s.stopping.store(true);
    // Running and queued solves finish (or are answered UNAVAILABLE) before the transports go.
    // At the drain bound the pool drops what is queued and the solves still running are
    // cancelled, so shutdown takes the bound plus one rank, not the rest of the longest solve.
    // Studies stop at once: what they solved is stored and they resume at the next start.
    s.studies->Shutdown();
    std::thread canceller([&s] { s.CancelAtDrainBound(); });
    s.pool->Shutdown(std::chrono::milliseconds(s.config.drain_ms));
    {
      std::lock_guard lock(s.running_mu);
      s.drained = true;
    }
    s.drained_cv.notify_all();
    canceller.join();
    s.grpc_server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    s.http.Stop();
    if (s.http_thread.joinable()) s.http_thread.join();
    spdlog::info("stopped");
    std::lock_guard lock(s.done_mu);
    s.done = true;
    s.done_cv.notify_all();
  });
}

void WxrouteServer::Wait() {
  std::unique_lock lock(impl_->done_mu);
  impl_->done_cv.wait(lock, [this] { return impl_->done; });
}

}  // namespace wxroute::server
