#include "server/rest_routes.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <future>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "api/json.h"
#include "api/study_convert.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"
#include "server/openapi.h"
#include "server/request_checks.h"
#include "server/server_calls.h"
#include "server/status_map.h"
#include "server/text_bytes.h"

namespace wxroute::server {
namespace {

using google::protobuf::util::TimeUtil;
using Impl = WxrouteServer::Impl;

// Messages may quote request bytes: invalid UTF-8 is replaced, never thrown on.
std::string ErrorJson(const absl::Status& s) {
  return nlohmann::json{{"code", StatusCodeName(s.code())}, {"message", std::string(s.message())}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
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
void ReplyError(httplib::Response& res, const absl::Status& s) {
  res.status = HttpStatusFor(s.code());
  res.set_content(ErrorJson(s), "application/json");
}

std::string Peer(const httplib::Request& req) {
  return absl::StrFormat("http:%s:%d", req.remote_addr, req.remote_port);
}

// A quick endpoint: authorised, its URL (and a POST's media type) checked, run inline through
// `fn` (which may point the message to answer at its argument), logged, answered JSON.
template <typename Fn>
void RunQuick(Impl& s, const char* method, const httplib::Request& req, httplib::Response& res,
              Fn fn, RunRecord* record = nullptr) {
  Impl::Call call{method, "http", Peer(req), req.body, NowUnixMs()};
  const google::protobuf::Message* message = nullptr;
  bool media_type_ok = true;
  absl::Status st = s.Quick(
      call,
      [&]() -> absl::Status {
        const absl::Status auth = s.Authorize(req.get_header_value("Authorization"));
        if (!auth.ok()) return auth;
        if (Status u = CheckUtf8Url(req); !u.ok()) return u;
        if (req.method == "POST" && !IsJsonOrUnset(req)) {
          media_type_ok = false;
          return UnsupportedMediaType(req);
        }
        return fn(&message);
      },
      record);
  if (!st.ok()) {
    ReplyError(res, st);
    if (!media_type_ok) res.status = 415;
    return;
  }
  res.set_content(message ? api::ProtoToJson(*message) : "{}", "application/json");
}

// A solve over REST: checked (authorisation, media type, UTF-8, JSON), run on the pool
// through `submit` with the HTTP deadline, answered when it is done.
template <typename Response, typename Request, typename Submit>
void RunSolve(Impl& s, const char* method, const char* body_name, const httplib::Request& req,
              httplib::Response& res, std::shared_ptr<Request> request, Submit submit) {
  Impl::Call call{method, "http", Peer(req), req.body, NowUnixMs()};
  absl::Status checked = s.Authorize(req.get_header_value("Authorization"));
  const bool media_type_ok = IsJsonOrUnset(req);
  if (checked.ok() && !media_type_ok) checked = UnsupportedMediaType(req);
  if (checked.ok()) {
    checked = CheckUtf8(req.body, absl::StrFormat("the body (a %s in JSON)", body_name));
  }
  if (!checked.ok()) {
    s.RecordRejected(call, checked);
    ReplyError(res, checked);
    if (!media_type_ok && checked.code() == absl::StatusCode::kInvalidArgument) res.status = 415;
    return;
  }
  const auto parsed = google::protobuf::util::JsonStringToMessage(req.body, request.get());
  if (!parsed.ok()) {
    const absl::Status st = absl::InvalidArgumentError(absl::StrFormat(
        "the body is not a %s in JSON: %s", body_name, std::string(parsed.message())));
    s.Record(call, {}, st);
    return ReplyError(res, st);
  }
  auto token = std::make_shared<CancelToken>();
  token->SetDeadline(std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(s.config.http_timeout_ms));
  // The answer is moved here and serialised on this thread, not on the run log's writer.
  std::promise<std::pair<absl::Status, Response>> promise;
  auto future = promise.get_future();
  submit(std::move(call), request, token, [&promise](absl::Status st, Response& r) {
    std::pair<absl::Status, Response> out{st, Response()};
    if (st.ok()) out.second.Swap(&r);
    promise.set_value(std::move(out));
  });
  auto [status, answer] = future.get();
  if (!status.ok()) return ReplyError(res, status);
  res.set_content(api::ProtoToJson(answer), "application/json");
}

// pageSize=N, when given, into `set_page_size` of `in`; `allowed` says the range in the error.
template <typename Request>
absl::Status SetPageSize(const httplib::Request& req, const char* allowed, Request* in) {
  if (!req.has_param("pageSize")) return absl::OkStatus();
  int size = 0;
  if (!absl::SimpleAtoi(req.get_param_value("pageSize"), &size)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("pageSize must be a whole number from %s", allowed));
  }
  in->set_page_size(size);
  return absl::OkStatus();
}

// The web front end (client/web, built into dist/) at /, or a JSON 404 naming what to build.
void AddWebFrontEnd(Impl& s) {
  const std::string web_dir =
      s.config.web_dir.empty() ? WXROUTE_BUILT_IN_WEB_DIR : s.config.web_dir;
  std::error_code ec;
  if (std::filesystem::is_regular_file(std::filesystem::path(web_dir) / "index.html", ec)) {
    s.http.set_mount_point("/", web_dir);
    spdlog::info("serving the web front end from {}", web_dir);
  } else {
    spdlog::warn("no web front end at {} (run `make web`); / answers 404", web_dir);
    s.http.Get("/", [web_dir](const httplib::Request&, httplib::Response& res) {
      res.status = 404;
      res.set_content(
          ErrorJson(absl::NotFoundError(
              "the web front end is not built: run `make web` (looked in " + web_dir + ")")),
          "application/json");
    });
  }
}

// POST /v1/routes:solve and /v1/routes:solveEnsemble, on the worker pool.
void AddRouteSolves(Impl& s, RouteRecorder& routes) {
  Impl* p = &s;
  routes.Post("/v1/routes:solve", [p](const httplib::Request& req, httplib::Response& res) {
    RunSolve<v1::SolveRouteResponse>(
        *p, "SolveRoute", "SolveRouteRequest", req, res, std::make_shared<v1::SolveRouteRequest>(),
        [p](auto&&... args) { p->SubmitSolve(std::forward<decltype(args)>(args)...); });
  });
  routes.Post("/v1/routes:solveEnsemble", [p](const httplib::Request& req, httplib::Response& res) {
    RunSolve<v1::SolveEnsembleResponse>(
        *p, "SolveEnsemble", "SolveEnsembleRequest", req, res,
        std::make_shared<v1::SolveEnsembleRequest>(),
        [p](auto&&... args) { p->SubmitEnsemble(std::forward<decltype(args)>(args)...); });
  });
}

// The data a route is solved over: datasets and their wind, polars (PUT adds one), land.
void AddDataRoutes(Impl& s, RouteRecorder& routes) {
  Impl* p = &s;
  routes.Get("/v1/datasets", [p](const httplib::Request& req, httplib::Response& res) {
    v1::ListDatasetsResponse out;
    RunQuick(*p, "ListDatasets", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      return p->service->ListDatasets(&out);
    });
  });
  routes.Get("/v1/polars", [p](const httplib::Request& req, httplib::Response& res) {
    v1::ListPolarsResponse out;
    RunQuick(*p, "ListPolars", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      return p->service->ListPolars(&out);
    });
  });
  routes.Put(R"(/v1/polars/([^/]+))", [p](const httplib::Request& req, httplib::Response& res) {
    v1::PutPolarResponse out;
    RunQuick(*p, "PutPolar", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      v1::PutPolarRequest in;
      in.set_id(req.matches[1]);
      if (Status u = CheckUtf8(req.body, "the polar text"); !u.ok()) return u;
      in.set_text(req.body);
      return p->service->PutPolar(in, &out);
    });
  });
  routes.Get("/v1/land", [p](const httplib::Request& req, httplib::Response& res) {
    std::string body;
    RunQuick(*p, "GetLand", req, res, [&](const google::protobuf::Message**) -> absl::Status {
      auto bbox = ParseBbox(req);
      if (!bbox.ok()) return bbox.status();
      const std::vector<double>& v = *bbox;
      const BoundingBox box{v[1], v[3], v[0], v[2]};
      auto json = p->service->LandGeoJson(box, req.get_param_value("resolution"));
      if (!json.ok()) return json.status();
      body = std::move(*json);
      return absl::OkStatus();
    });
    if (res.status == -1 || res.status == 200) res.set_content(body, "application/geo+json");
  });
  routes.Get(R"(/v1/datasets/([^/]+)/wind)",
             [p](const httplib::Request& req, httplib::Response& res) {
               v1::WindField out;
               RunQuick(*p, "GetWindField", req, res,
                        [&](const google::protobuf::Message** m) -> absl::Status {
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
                          return p->service->GetWindField(in, &out);
                        });
             });
}

// The run log: GET /v1/runs (filtered, paged) and /v1/runs/{id}.
void AddRunRoutes(Impl& s, RouteRecorder& routes) {
  Impl* p = &s;
  routes.Get("/v1/runs", [p](const httplib::Request& req, httplib::Response& res) {
    v1::ListRunsResponse out;
    RunQuick(*p, "ListRuns", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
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
      if (Status st = SetPageSize(req, "1 to 1000", &in); !st.ok()) return st;
      return p->ListRuns(in, &out);
    });
  });
  routes.Get(R"(/v1/runs/([^/]+))", [p](const httplib::Request& req, httplib::Response& res) {
    v1::Run out;
    RunQuick(*p, "GetRun", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      v1::GetRunRequest in;
      in.set_id(req.matches[1]);
      return p->GetRun(in, &out);
    });
  });
}

// Studies: start (202), list, get, cancel, their results (paged) and figures (SVG or CSV).
void AddStudyRoutes(Impl& s, RouteRecorder& routes) {
  Impl* p = &s;
  routes.Post("/v1/studies", [p](const httplib::Request& req, httplib::Response& res) {
    v1::Study out;
    RunRecord record;
    RunQuick(
        *p, "StartStudy", req, res,
        [&](const google::protobuf::Message** m) -> absl::Status {
          *m = &out;
          v1::StudySpec spec;
          if (Status u = CheckUtf8(req.body, "the body (a StudySpec in JSON)"); !u.ok()) return u;
          if (Status st = api::JsonToProto(req.body, &spec); !st.ok()) return st;
          record = StudyRunRecord(spec);
          return Assign(p->studies->Start(spec), &out);
        },
        &record);
    if (res.status == -1 || res.status == 200) res.status = 202;
  });
  routes.Get("/v1/studies", [p](const httplib::Request& req, httplib::Response& res) {
    v1::ListStudiesResponse out;
    RunQuick(*p, "ListStudies", req, res, [&](const google::protobuf::Message** m) {
      *m = &out;
      return p->studies->List(&out);
    });
  });
  routes.Get(R"(/v1/studies/([^/:]+))", [p](const httplib::Request& req, httplib::Response& res) {
    v1::Study out;
    RunQuick(*p, "GetStudy", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      return Assign(p->studies->Get(req.matches[1], req.get_param_value("view")), &out);
    });
  });
  routes.Post(R"(/v1/studies/([^/:]+):cancel)", [p](const httplib::Request& req,
                                                    httplib::Response& res) {
    v1::Study out;
    RunQuick(*p, "CancelStudy", req, res, [&](const google::protobuf::Message** m) -> absl::Status {
      *m = &out;
      return Assign(p->studies->Cancel(req.matches[1]), &out);
    });
  });
  routes.Get(R"(/v1/studies/([^/:]+)/results)",
             [p](const httplib::Request& req, httplib::Response& res) {
               v1::ListStudyResultsResponse out;
               RunQuick(*p, "ListStudyResults", req, res,
                        [&](const google::protobuf::Message** m) -> absl::Status {
                          *m = &out;
                          v1::ListStudyResultsRequest in;
                          in.set_id(req.matches[1]);
                          in.set_page_token(req.get_param_value("pageToken"));
                          if (Status st = SetPageSize(req, "1 to 500", &in); !st.ok()) return st;
                          return p->studies->ListResults(in, &out);
                        });
             });
  routes.Get(R"(/v1/studies/([^/:]+)/figures/([A-Za-z0-9_]+)\.([a-z]+))",
             [p](const httplib::Request& req, httplib::Response& res) {
               std::string body;
               const std::string ext = req.matches[3];
               RunQuick(*p, "GetStudyFigure", req, res,
                        [&](const google::protobuf::Message**) -> absl::Status {
                          auto f = p->studies->Figure(req.matches[1], req.matches[2], ext);
                          if (!f.ok()) return f.status();
                          body = std::move(*f);
                          return absl::OkStatus();
                        });
               if (res.status == -1 || res.status == 200) {
                 res.set_content(body, ext == "svg" ? "image/svg+xml" : "text/csv");
               }
             });
}

// Operations: liveness, readiness, the Prometheus metrics and the OpenAPI document.
void AddOperationsRoutes(Impl& s, RouteRecorder& routes) {
  Impl* p = &s;
  routes.Get("/healthz", [p](const httplib::Request&, httplib::Response& res) {
    const bool serving = !p->stopping.load();
    res.status = serving ? 200 : 503;
    res.set_content(serving ? R"({"status":"SERVING"})" : R"({"status":"NOT_SERVING"})",
                    "application/json");
  });
  // Readiness: 200 only while both transports accept (this answers over HTTP and asks the gRPC
  // listener); 503 with the reason otherwise. Liveness stays /healthz (or the gRPC health check).
  routes.Get("/readyz", [p](const httplib::Request&, httplib::Response& res) {
    const absl::Status st = p->CheckGrpcServing();
    res.status = st.ok() ? 200 : 503;
    res.set_content(
        st.ok() ? R"({"status":"SERVING","grpc":"SERVING","http":"SERVING"})"
                : nlohmann::json{{"status", "NOT_SERVING"}, {"message", std::string(st.message())}}
                      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
        "application/json");
  });
  routes.Get("/metrics", [p](const httplib::Request& req, httplib::Response& res) {
    const absl::Status auth = p->Authorize(req.get_header_value("Authorization"));
    if (!auth.ok()) return ReplyError(res, auth);
    res.set_content(p->registry.Render(), "text/plain; version=0.0.4");
  });
  // The OpenAPI document of the routes above (public, like /healthz).
  routes.Get("/v1/openapi.json", [](const httplib::Request&, httplib::Response& res) {
    static const std::string document = OpenApiDocument();
    res.set_content(document, "application/json");
  });
}

// What a handler throws answers 500 with a JSON error; what cpp-httplib answers itself (404,
// 400 and the like) gets one too.
void SetErrorHandlers(Impl& s) {
  s.http.set_exception_handler(
      [](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown";
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        spdlog::error("HTTP {} {}: {}", req.method, req.path, what);
        ReplyError(res, absl::InternalError("internal error"));
      });
  s.http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    const absl::Status st =
        res.status == 404 ? absl::NotFoundError("no such endpoint: " + req.method + " " + req.path)
                          : absl::Status(absl::StatusCode::kInvalidArgument,
                                         absl::StrFormat("HTTP %d", res.status));
    res.set_content(ErrorJson(st), "application/json");
  });
}

}  // namespace

void RegisterRestRoutes(WxrouteServer::Impl& s) {
  AddWebFrontEnd(s);
  s.http.set_payload_max_length(size_t(s.config.max_request_bytes));
  WxrouteServer::Impl* p = &s;
  s.http.set_socket_options([p](socket_t sock) {
    httplib::default_socket_options(sock);
    p->http_listen_fd = sock;
  });
  RouteRecorder routes(s.http, &s.rest_routes);
  AddRouteSolves(s, routes);
  AddDataRoutes(s, routes);
  AddRunRoutes(s, routes);
  AddStudyRoutes(s, routes);
  AddOperationsRoutes(s, routes);
  SetErrorHandlers(s);
}

}  // namespace wxroute::server
