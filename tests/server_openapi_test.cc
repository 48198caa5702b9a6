// The OpenAPI document (server/openapi.h) against the routes the server really registers: every
// registered REST route is documented once and every documented route is registered, and the
// document the server serves at /v1/openapi.json is the one OpenApiDocument() builds. (The real
// answers of every route are validated against the document by tests/api/, with Ajv.)
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "server/openapi.h"
#include "server/wxroute_server.h"
#include "tests/server_fixture.h"

namespace wxroute::server {
namespace {

// A concrete path for a documented template: each {parameter} gets a sample value.
std::string SamplePath(std::string templ) {
  static const std::regex param(R"(\{([a-z]+)\})");
  std::string out;
  std::smatch m;
  while (std::regex_search(templ, m, param)) {
    const std::string name = m[1];
    out += m.prefix().str() + (name == "format" ? "svg" : name == "name" ? "vt_vs_dn" : "0123abcd");
    templ = m.suffix();
  }
  return out + templ;
}

using OpenApi = ServerFixture;

TEST_F(OpenApi, EveryRegisteredRouteIsDocumentedAndEveryDocumentedOneRegistered) {
  ServerConfig c = Config();
  c.workers = 1;
  ASSERT_NO_FATAL_FAILURE(Start(c));
  const std::vector<RegisteredRoute>& registered = server_->rest_routes();
  ASSERT_GE(registered.size(), 15u);

  std::vector<int> documented_matches(registered.size(), 0);
  for (const RestRoute& route : RestApi()) {
    const std::string sample = SamplePath(route.path);
    int matches = 0;
    for (size_t i = 0; i < registered.size(); ++i) {
      if (registered[i].method != route.method) continue;
      if (std::regex_match(sample, std::regex(registered[i].pattern))) {
        ++matches;
        ++documented_matches[i];
      }
    }
    EXPECT_EQ(matches, 1) << route.method << " " << route.path << " (as " << sample << ")";
  }
  for (size_t i = 0; i < registered.size(); ++i) {
    EXPECT_EQ(documented_matches[i], 1)
        << registered[i].method << " " << registered[i].pattern << " is registered but "
        << (documented_matches[i] ? "documented more than once" : "not documented");
  }

  auto res = http_->Get("/v1/openapi.json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->body, OpenApiDocument());
  const auto doc = nlohmann::json::parse(res->body);
  EXPECT_EQ(doc["openapi"], "3.1.0");
  EXPECT_EQ(doc["paths"].size(), 18u);
  // Generated from the proto: a field of the route request is there under its JSON name.
  const auto& request = doc["components"]["schemas"]["wxroute.v1.SolveRouteRequest"];
  EXPECT_TRUE(request["properties"].contains("dnNm")) << request.dump();
  EXPECT_EQ(request["additionalProperties"], false);
  // 64-bit integers as strings, Timestamps as date-time strings, enums by name.
  const auto& run = doc["components"]["schemas"]["wxroute.v1.Run"]["properties"];
  EXPECT_EQ(run["arcs"]["pattern"], "^-?[0-9]+$");
  EXPECT_EQ(run["received"]["format"], "date-time");
}

}  // namespace
}  // namespace wxroute::server
