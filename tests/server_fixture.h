// The in-process wxroute-server of the server tests, one fixture instead of a copy in each test
// file: the test's own temporary directory (dir_), a config on loopback port 0 (Config()),
// Start(config) with the gRPC channel and stub and a REST client to it, and Stop(), also run at
// TearDown before the directory goes (so a test can stop and start again on the same files).
// Tests that need more (a run log of their own, a data directory) derive from it.
#pragma once

#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>
#include <string>

#include "gtest/gtest.h"
#include "server/server_config.h"
#include "server/wxroute_server.h"
#include "tests/http_client.h"
#include "tests/temp_dir.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {

class ServerFixture : public ::testing::Test {
 protected:
  void SetUp() override { spdlog::set_level(spdlog::level::warn); }
  void TearDown() override { Stop(); }

  // Both listeners on loopback port 0, the run log <dir_>/runs.db (so the study store is
  // <dir_>/studies.db), the repository's data, two workers, a 2 s drain.
  ServerConfig Config() const {
    ServerConfig c;
    c.grpc_listen = "127.0.0.1:0";
    c.http_listen = "127.0.0.1:0";
    c.db_path = Path("runs.db");
    c.data_dir = WXROUTE_DATA_DIR;
    c.workers = 2;
    c.drain_ms = 2000;
    return c;
  }

  // Starts the server (a failure fails the test) and connects stub_ (over channel_) and http_.
  void Start(const ServerConfig& config) {
    auto started = WxrouteServer::Start(config);
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = std::move(*started);
    ASSERT_GT(server_->grpc_port(), 0);
    ASSERT_GT(server_->http_port(), 0);
    channel_ = grpc::CreateChannel(GrpcAddress(), grpc::InsecureChannelCredentials());
    stub_ = v1::Routing::NewStub(channel_);
    http_ = HttpClient();
  }

  // Shuts the server down (drain included) and drops the clients; nothing when not running.
  void Stop() {
    if (server_) server_->Shutdown();
    server_.reset();
    stub_.reset();
    channel_.reset();
    http_.reset();
  }

  // A new REST client to the running server: every wait bounded (connect 10 s, read
  // `read_timeout_s`, write 10 s).
  std::unique_ptr<httplib::Client> HttpClient(int read_timeout_s = 120) const {
    return testing_support::LoopbackHttpClient(server_->http_port(), read_timeout_s);
  }

  std::string GrpcAddress() const { return "127.0.0.1:" + std::to_string(server_->grpc_port()); }
  // <dir_>/<name> (not created).
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  const testing_support::ScopedTempDir tmp_;
  const std::filesystem::path dir_{tmp_.path()};
  std::unique_ptr<WxrouteServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Routing::Stub> stub_;
  std::unique_ptr<httplib::Client> http_;
};

}  // namespace wxroute::server
