// Hostile and careless clients against a real wxroute-server on loopback (issue 10): binary
// bodies, unauthenticated floods, idle and slow connections, out-of-range timestamps, wrong
// media types, bearer-scheme case, reflection without a token, and the readiness probe.
#include <arpa/inet.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/run_log.h"
#include "server/server_config.h"
#include "server/text_bytes.h"
#include "server/wxroute_server.h"
#include "tests/server_fixture.h"
#include "tests/server_test_support.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::google::protobuf::util::TimeUtil;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kToken[] = "h4rd3n";

// A REST error body: {"code": "...", "message": "..."}.
struct RestError {
  std::string code, message;
};
RestError ParseError(const std::string& body) {
  const auto j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return {"<not a JSON object>", body};
  return {j.value("code", "<no code>"), j.value("message", "<no message>")};
}

std::string RandomBytes(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (char& c : s) c = static_cast<char>(rng() & 0xff);
  return s;
}

// A plain TCP connection to the REST port, for clients that httplib would not be.
class RawConn {
 public:
  explicit RawConn(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = fd_ >= 0 && ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  }
  ~RawConn() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawConn(const RawConn&) = delete;
  RawConn& operator=(const RawConn&) = delete;
  bool ok() const { return ok_; }
  bool Send(const std::string& bytes) {
    return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == ssize_t(bytes.size());
  }
  // Everything until the server closes (or `timeout_ms` without a byte).
  std::string ReadAll(int timeout_ms = 30000) {
    std::string out;
    char buf[4096];
    for (;;) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, timeout_ms) <= 0) break;
      const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) break;
      out.append(buf, size_t(n));
    }
    return out;
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

int64_t FileBytes(const std::string& path) {
  int64_t total = 0;
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::error_code ec;
    const auto n = fs::file_size(path + suffix, ec);
    if (!ec) total += int64_t(n);
  }
  return total;
}

class ServerHardeningTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    db_path_ = Path("runs.db");
  }

  ServerConfig Config(const std::string& token = kToken) const {
    ServerConfig c = ServerFixture::Config();
    c.db_path = db_path_;
    c.user_polar_dir = Path("polars");
    c.workers = ServerConfig{}.workers;  // the server's default
    c.bearer_token = token;
    c.drain_ms = 5000;
    return c;
  }

  std::unique_ptr<httplib::Client> Http() const { return HttpClient(120); }
  static httplib::Headers Auth(const std::string& value = std::string("Bearer ") + kToken) {
    return value.empty() ? httplib::Headers{} : httplib::Headers{{"Authorization", value}};
  }

  std::vector<v1::Run> ListRunsGrpc() {
    std::vector<v1::Run> runs;
    v1::ListRunsRequest req;
    req.set_page_size(1000);
    for (int page = 0; page < 100; ++page) {
      grpc::ClientContext ctx;
      Prepare(&ctx, 20000, kToken);
      v1::ListRunsResponse res;
      const grpc::Status s = stub_->ListRuns(&ctx, req, &res);
      EXPECT_TRUE(s.ok()) << CodeName(s.error_code()) << ": " << s.error_message();
      if (!s.ok()) break;
      runs.insert(runs.end(), res.runs().begin(), res.runs().end());
      if (res.next_page_token().empty()) break;
      req.set_page_token(res.next_page_token());
    }
    return runs;
  }

  std::string db_path_;
};

// Defect 4: a binary polar body is a clear 400, and neither it nor its unauthenticated twin
// poisons the run log: gRPC ListRuns and REST /v1/runs still serialise every row.
TEST_F(ServerHardeningTest, BinaryBodiesAreRefusedAndTheRunLogStaysReadable) {
  Start(Config());
  auto http = Http();
  const std::string bytes = RandomBytes(2048, 7);
  ASSERT_FALSE(IsValidUtf8(bytes));

  auto res = http->Put("/v1/polars/bin", Auth(), bytes, "application/octet-stream");
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 400) << res->body;
  const RestError e = ParseError(res->body);
  EXPECT_EQ(e.code, "INVALID_ARGUMENT");
  EXPECT_THAT(e.message, HasSubstr("the polar text is not valid UTF-8 text"));

  res = http->Put("/v1/polars/bin", Auth(""), bytes, "application/octet-stream");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  res = http->Post("/v1/routes:solve", Auth(), bytes, "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("not valid UTF-8"));
  res = http->Post("/v1/studies", Auth(), bytes, "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  // A path that decodes to invalid UTF-8.
  res = http->Get("/v1/runs/%FF%FE", Auth());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("URL path is not valid UTF-8"));

  const std::vector<v1::Run> runs = ListRunsGrpc();
  ASSERT_GE(runs.size(), 5u);
  const std::string digest = Sha256Hex(bytes);
  int binary_rows = 0;
  for (const v1::Run& r : runs) {
    EXPECT_TRUE(IsValidUtf8(r.request_json())) << r.id();
    EXPECT_TRUE(IsValidUtf8(r.status_message())) << r.id();
    if (r.request_sha256() != digest) continue;
    ++binary_rows;
    EXPECT_EQ(r.request_bytes(), 2048);
    EXPECT_TRUE(r.request_truncated());
    if (r.status_code() == "UNAUTHENTICATED") {
      EXPECT_EQ(r.request_json(), "");
    }
  }
  EXPECT_EQ(binary_rows, 4);  // PutPolar twice, SolveRoute, StartStudy
  res = http->Get("/v1/runs?pageSize=1000", Auth());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body.substr(0, 500);
  const auto j = nlohmann::json::parse(res->body, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_EQ(j["runs"].size(), runs.size() + 1);  // and the gRPC ListRuns call itself
}

// Defect 5: requests that fail authentication leave size and digest, no body; 30 of 1 MB grow
// the database by far less than 30 MB. Other rejections keep a 4 KiB excerpt.
TEST_F(ServerHardeningTest, UnauthenticatedPostsDoNotFillTheDisk) {
  Start(Config());
  auto http = Http();
  const std::string body = "{\"x\":\"" + std::string(1'000'000 - 8, 'a') + "\"}";
  ASSERT_EQ(http->Get("/healthz")->status, 200);
  const int64_t before = FileBytes(db_path_);
  constexpr int kPosts = 30;
  for (int i = 0; i < kPosts; ++i) {
    auto res = http->Post("/v1/routes:solve", Auth(""), body, "application/json");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 401);
  }
  const int64_t grown = FileBytes(db_path_) - before;
  std::printf("[ figures ] %d unauthenticated 1 MB posts grew the run log by %lld bytes\n", kPosts,
              static_cast<long long>(grown));
  EXPECT_LT(grown, kPosts * 1'000'000 / 20);

  // An authenticated but invalid 1 MB body: an excerpt, its size and digest.
  auto res = http->Post("/v1/routes:solve", Auth(), body, "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  int unauthenticated = 0, excerpts = 0;
  for (const v1::Run& r : ListRunsGrpc()) {
    if (r.method() != "SolveRoute") continue;
    EXPECT_EQ(r.request_bytes(), int64_t(body.size()));
    EXPECT_EQ(r.request_sha256(), Sha256Hex(body));
    EXPECT_TRUE(r.request_truncated());
    if (r.status_code() == "UNAUTHENTICATED") {
      ++unauthenticated;
      EXPECT_EQ(r.request_json(), "");
    } else {
      ++excerpts;
      EXPECT_EQ(r.request_json(), body.substr(0, RunLog::kMaxStoredRejectedBytes));
    }
  }
  EXPECT_EQ(unauthenticated, kPosts);
  EXPECT_EQ(excerpts, 1);
}

// Defect 5, the rate: a burst of unauthenticated calls writes at most the burst allowance plus
// the refill over the time it took; the rest are counted, not written.
TEST_F(ServerHardeningTest, UnauthenticatedRowsAreRateLimited) {
  Start(Config());
  auto http = Http();
  constexpr int kCalls = 300;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kCalls; ++i) {
    auto res = http->Get("/v1/datasets", Auth("Bearer wrong"));
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 401);
  }
  const double seconds = MsSince(t0) / 1000.0;
  auto log = RunLog::Open(db_path_);
  ASSERT_TRUE(log.ok());
  const int64_t rows = *(*log)->Count();
  EXPECT_LE(rows, 100 + int64_t(10 * seconds) + 2) << seconds << " s";
  EXPECT_GE(rows, 100);
  auto metrics = http->Get("/metrics", Auth());
  ASSERT_TRUE(metrics);
  EXPECT_THAT(metrics->body,
              HasSubstr("wxroute_unlogged_requests_total " + std::to_string(kCalls - rows)));
  EXPECT_THAT(metrics->body,
              HasSubstr("wxroute_requests_total{method=\"ListDatasets\",code=\"UNAUTHENTICATED\","
                        "transport=\"http\"} " +
                        std::to_string(kCalls)));
}

// Defect 6: with 200 idle connections and 20 that send their headers a byte at a time, /healthz
// and a real solve still answer; a connection over the limit gets a JSON 503; headers that take
// too long get a 408.
TEST_F(ServerHardeningTest, RestServesUnderIdleAndSlowClients) {
  Start(Config(""));
  const int port = server_->http_port();
  std::vector<std::unique_ptr<RawConn>> idle;
  for (int i = 0; i < 200; ++i) {
    idle.push_back(std::make_unique<RawConn>(port));
    ASSERT_TRUE(idle.back()->ok()) << i;
  }
  std::vector<std::unique_ptr<RawConn>> slow;
  for (int i = 0; i < 20; ++i) slow.push_back(std::make_unique<RawConn>(port));
  std::atomic<bool> stop{false};
  std::thread drip([&] {
    const std::string head = "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: aaaaaaaaaaaaaaaaaaaa";
    for (size_t i = 0; i < head.size() && !stop.load(); ++i) {
      for (auto& c : slow) c->Send(head.substr(i, 1));
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  });
  auto http = Http();
  auto health = http->Get("/healthz");
  ASSERT_TRUE(health) << httplib::to_string(health.error());
  EXPECT_EQ(health->status, 200);
  const v1::SolveRouteRequest route =
      Route(-20.0, -150.0, -19.5, -149.4, 5, "uniform:tws=12,twd=90");
  auto solved = http->Post("/v1/routes:solve", ToJson(route), "application/json");
  ASSERT_TRUE(solved) << httplib::to_string(solved.error());
  EXPECT_EQ(solved->status, 200) << solved->body.substr(0, 300);
  EXPECT_THAT(solved->body, HasSubstr("voyageHours"));
  stop.store(true);
  drip.join();
}

TEST_F(ServerHardeningTest, ConnectionsOverTheLimitGetAJson503) {
  ServerConfig c = Config("");
  c.http_max_connections = 8;
  c.http_keep_alive_ms = 600'000;  // the idle ones stay for the whole test
  Start(c);
  const int port = server_->http_port();
  std::vector<std::unique_ptr<RawConn>> idle;
  for (int i = 0; i < 8; ++i) idle.push_back(std::make_unique<RawConn>(port));
  // The poller takes the 8 before the next: wait until the server counts them.
  auto count_open = [&] {
    RawConn probe(port);
    probe.Send("GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    return probe.ReadAll();
  };
  std::string answer = count_open();
  EXPECT_THAT(answer, HasSubstr("503 Service Unavailable"));
  EXPECT_THAT(answer, HasSubstr("Retry-After: 1"));
  const std::string body = answer.substr(answer.find("\r\n\r\n") + 4);
  const RestError e = ParseError(body);
  EXPECT_EQ(e.code, "UNAVAILABLE");
  EXPECT_THAT(e.message, HasSubstr("http_max_connections"));
  // Once an idle one goes, a new connection is served again.
  idle.pop_back();
  for (int attempt = 0; attempt < 200; ++attempt) {
    answer = count_open();
    if (answer.find("200 OK") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_THAT(answer, HasSubstr("200 OK"));
  EXPECT_THAT(answer, HasSubstr("wxroute_http_refused_connections_total "));
}

TEST_F(ServerHardeningTest, SlowHeadersGetA408AndIdleConnectionsAreClosed) {
  ServerConfig c = Config("");
  c.http_header_timeout_ms = 300;
  c.http_keep_alive_ms = 300;
  Start(c);
  RawConn slow(server_->http_port());
  ASSERT_TRUE(slow.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n"));  // never finished
  const std::string answer = slow.ReadAll();
  EXPECT_THAT(answer, HasSubstr("408 Request Timeout"));
  EXPECT_THAT(answer, HasSubstr("http_header_timeout_ms"));
  RawConn idle(server_->http_port());
  EXPECT_EQ(idle.ReadAll(), "");  // closed by the server, nothing sent
  // Keep-alive still works for a client that talks.
  RawConn talk(server_->http_port());
  ASSERT_TRUE(
      talk.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\nGET /healthz HTTP/1.1\r\nHost: "
                "x\r\nConnection: close\r\n\r\n"));
  const std::string two = talk.ReadAll();
  int answers = 0;
  for (size_t at = two.find("HTTP/1.1 200 OK"); at != std::string::npos;
       at = two.find("HTTP/1.1 200 OK", at + 1)) {
    ++answers;
  }
  EXPECT_EQ(answers, 2) << two;
}

// Defect 7: timestamps out of range on the binary transport, and one at the end of the range.
TEST_F(ServerHardeningTest, TimestampsOutOfRangeAreRefusedNamingTheField) {
  Start(Config());
  v1::SolveRouteRequest r = Route(-20.0, -150.0, -19.5, -149.4, 5, "uniform:tws=12,twd=90");
  struct Case {
    int64_t seconds;
    int32_t nanos;
    const char* field;
  };
  for (const Case& k :
       {Case{int64_t{1} << 62, 0, "departure.seconds"}, Case{-62135596801, 0, "departure.seconds"},
        Case{0, -5, "departure.nanos"}, Case{0, 1'999'999'999, "departure.nanos"}}) {
    r.mutable_departure()->set_seconds(k.seconds);
    r.mutable_departure()->set_nanos(k.nanos);
    grpc::ClientContext ctx;
    Prepare(&ctx, 20000, kToken);
    v1::SolveRouteResponse res;
    const grpc::Status s = stub_->SolveRoute(&ctx, r, &res);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << k.seconds << " " << k.nanos;
    EXPECT_THAT(s.error_message(), HasSubstr(k.field));
    EXPECT_THAT(s.error_message(), HasSubstr("allowed range"));
  }
  v1::ListRunsRequest list;
  list.mutable_received_from()->set_seconds(int64_t{1} << 62);
  grpc::ClientContext ctx;
  Prepare(&ctx, 20000, kToken);
  v1::ListRunsResponse runs;
  const grpc::Status s = stub_->ListRuns(&ctx, list, &runs);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("received_from.seconds"));

  // The last second of the range is accepted and printed as itself.
  auto res = Http()->Get(
      "/v1/datasets/tahiti-2000-07/wind?time=9999-12-31T23:59:59Z&bbox=-150,-18,-149,-17", Auth());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status / 100, 4) << res->body;
  EXPECT_THAT(res->body, HasSubstr("9999-12-31T23:59:59Z"));
  EXPECT_THAT(res->body, Not(HasSubstr("10000-")));
}

// Defect 7: POST bodies must be JSON when they say what they are; missing is taken as JSON.
TEST_F(ServerHardeningTest, PostBodiesOfAnotherMediaTypeAre415) {
  Start(Config());
  auto http = Http();
  const std::string body = ToJson(Route(-20.0, -150.0, -19.5, -149.4, 5, "uniform:tws=12,twd=90"));
  auto res = http->Post("/v1/routes:solve", Auth(), body, "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 415);
  EXPECT_EQ(ParseError(res->body).code, "INVALID_ARGUMENT");
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("application/json"));
  res = http->Post("/v1/studies", Auth(), "{}", "application/x-www-form-urlencoded");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 415);
  res = http->Post("/v1/routes:solve", Auth(), body, "Application/JSON; charset=utf-8");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body.substr(0, 300);
  // No Content-Type at all: taken as JSON.
  RawConn raw(server_->http_port());
  raw.Send(
      "POST /v1/routes:solve HTTP/1.1\r\nHost: x\r\nConnection: close\r\nAuthorization: "
      "Bearer " +
      std::string(kToken) + "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" +
      body);
  EXPECT_THAT(raw.ReadAll(), HasSubstr("200 OK"));
  // An empty body (curl -d '' sends a form type) is not judged by its type.
  res = http->Post("/v1/studies/0123456789abcdef0123456789abcdef:cancel", Auth(), "",
                   "application/x-www-form-urlencoded");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404) << res->body;
}

// Defect 7: the bearer scheme is case-insensitive on both transports; another scheme is named.
TEST_F(ServerHardeningTest, BearerSchemeIsCaseInsensitive) {
  Start(Config());
  auto http = Http();
  for (const std::string scheme : {"Bearer", "bearer", "BEARER", "bEaReR"}) {
    auto res = http->Get("/v1/datasets", Auth(scheme + " " + kToken));
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << scheme;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", scheme + " " + kToken);
    v1::ListDatasetsResponse out;
    EXPECT_TRUE(stub_->ListDatasets(&ctx, v1::ListDatasetsRequest(), &out).ok()) << scheme;
  }
  auto res = http->Get("/v1/datasets", Auth(std::string("Basic ") + kToken));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("Bearer <token>"));
  res = http->Get("/v1/datasets", Auth(std::string("Bearer ") + kToken + "x"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("wrong"));
}

// ServerReflectionInfo (a bidirectional stream) asked for the service list, by hand: the
// reflection protos are not installed. Returns the status and the raw answer.
grpc::Status ListServicesByReflection(const std::shared_ptr<grpc::Channel>& channel,
                                      std::string* answer) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  grpc::CompletionQueue cq;
  auto call =
      stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  void* tag = nullptr;
  bool ok = false;
  auto step = [&](void* t) {
    EXPECT_TRUE(cq.Next(&tag, &ok));
    EXPECT_EQ(tag, t);
    return ok;
  };
  call->StartCall(reinterpret_cast<void*>(1));
  step(reinterpret_cast<void*>(1));
  const std::string request("\x3a\x00", 2);  // list_services = "" (field 7)
  grpc::Slice slice(request);
  grpc::ByteBuffer out(&slice, 1);
  call->Write(out, reinterpret_cast<void*>(2));
  step(reinterpret_cast<void*>(2));
  grpc::ByteBuffer in;
  call->Read(&in, reinterpret_cast<void*>(3));
  if (step(reinterpret_cast<void*>(3))) {
    std::vector<grpc::Slice> slices;
    if (in.Dump(&slices).ok()) {
      for (const grpc::Slice& s : slices)
        answer->append(reinterpret_cast<const char*>(s.begin()), s.size());
    }
  }
  call->WritesDone(reinterpret_cast<void*>(4));
  step(reinterpret_cast<void*>(4));
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  step(reinterpret_cast<void*>(5));
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  return status;
}

TEST_F(ServerHardeningTest, ReflectionIsNotServedWhenATokenIsConfigured) {
  Start(Config());
  std::string answer;
  grpc::Status s = ListServicesByReflection(channel_, &answer);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNIMPLEMENTED) << s.error_message();
  EXPECT_THAT(answer, Not(HasSubstr("wxroute.v1.Routing")));
  server_->Shutdown();
  server_.reset();
  Start(Config(""));
  answer.clear();
  s = ListServicesByReflection(channel_, &answer);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_THAT(answer, HasSubstr("wxroute.v1.Routing"));
}

// Defect 4 on the binary transport: a PutPolarRequest whose text is not UTF-8 cannot be parsed
// (proto3 strings are UTF-8); it is refused before any handler runs and the server stays up.
TEST_F(ServerHardeningTest, GrpcBinaryPolarTextIsRefusedAtParse) {
  Start(Config());
  auto put = [this](const std::string& text) {
    std::string bytes =
        "\x0a\x03"
        "bin";        // id = "bin" (field 1)
    bytes += '\x12';  // text (field 2), length 2048 as a varint
    bytes += static_cast<char>(0x80 | (text.size() & 0x7f));
    bytes += static_cast<char>(text.size() >> 7);
    bytes += text;
    grpc::Slice slice(bytes);
    grpc::ByteBuffer request(&slice, 1), response;
    grpc::ClientContext ctx;
    Prepare(&ctx, 20000, kToken);
    grpc::GenericStub stub(channel_);
    std::promise<grpc::Status> result;
    stub.UnaryCall(&ctx, "/wxroute.v1.Routing/PutPolar", grpc::StubOptions(), &request, &response,
                   [&result](grpc::Status st) { result.set_value(std::move(st)); });
    return result.get_future().get();
  };
  // The same message with ASCII text reaches the handler (an INVALID_ARGUMENT about the table).
  const grpc::Status ascii = put(std::string(2048, 'x'));
  EXPECT_EQ(ascii.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << ascii.error_message();
  const grpc::Status s = put(RandomBytes(2048, 11));
  EXPECT_FALSE(s.ok());
  std::printf("[ figures ] gRPC PutPolar with binary text: %s: %s\n",
              CodeName(s.error_code()).c_str(), s.error_message().c_str());
  EXPECT_GE(ListRunsGrpc().size(), 0u);  // ListRuns still serialises
  int serving = -1;
  EXPECT_TRUE(HealthCheck(channel_, "", 5000, &serving).ok());
  EXPECT_EQ(serving, 1);
}

// Readiness: /readyz answers 200 only when the gRPC side answers its health check too, and 503
// once the server drains.
TEST_F(ServerHardeningTest, ReadyzChecksBothTransports) {
  Start(Config());
  auto http = Http();
  auto res = http->Get("/readyz");  // no token: probes carry none
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;
  EXPECT_THAT(res->body, HasSubstr("\"grpc\":\"SERVING\""));
  // A slow solve keeps the drain going while we ask.
  const v1::SolveRouteRequest slow =
      Route(-13.917, -171.75, -17.53, -149.83, 3, "synthetic:seed=1");
  std::thread solver([&] {
    grpc::ClientContext ctx;
    Prepare(&ctx, 60000, kToken);
    v1::SolveRouteResponse out;
    (void)stub_->SolveRoute(&ctx, slow, &out);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::thread stopper([&] { server_->Shutdown(); });
  bool saw_503 = false;
  for (int i = 0; i < 200 && !saw_503; ++i) {
    auto r = http->Get("/readyz");
    if (!r) break;  // the HTTP side has gone too
    saw_503 = r->status == 503;
    if (!saw_503) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (saw_503) {
      EXPECT_THAT(r->body, HasSubstr("NOT_SERVING"));
    }
  }
  EXPECT_TRUE(saw_503);
  stopper.join();
  solver.join();
}

}  // namespace
}  // namespace wxroute::server
