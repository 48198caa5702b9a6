// The REST API as an OpenAPI 3.1 document, served at GET /v1/openapi.json (docs/api.md).
//
// Every route is listed once in RestApi(), with the proto messages of its JSON body and answer;
// the schemas are generated from those messages' descriptors by protobuf's JSON mapping (field
// names in lowerCamelCase as the server prints them, 64-bit integers as strings, enums by name,
// Timestamps as RFC 3339 strings, non-finite doubles as "NaN"/"Infinity"/"-Infinity"), so a
// field added to the proto is in the document without an edit here. The server registers its
// REST routes through the same names (tests/server_openapi_test.cc checks that every registered
// route is documented and every documented one registered, and that real answers validate).
#pragma once

#include <string>
#include <vector>

namespace google::protobuf {
class Descriptor;
}

namespace wxroute::server {

struct RestParameter {
  std::string name;
  std::string in;  // "path" or "query"
  bool required = false;
  std::string type;  // JSON Schema type of the value: "string", "integer", "number"
  std::string description;
};

struct RestRoute {
  std::string method;  // "get", "post", "put"
  std::string path;    // the OpenAPI template, e.g. "/v1/runs/{id}"
  std::string operation_id;
  std::string summary;
  std::vector<RestParameter> parameters;
  // The request body: a proto message in JSON, or raw text of a media type (e.g. a polar file).
  const google::protobuf::Descriptor* body = nullptr;
  std::string raw_body_type;
  // The answer on success: a proto message in JSON, or another media type (GeoJSON, SVG, CSV,
  // Prometheus text); with neither, a JSON object described in `raw_schema_json`.
  int success_status = 200;
  const google::protobuf::Descriptor* response = nullptr;
  std::string raw_response_type;
  std::string raw_schema_json;
};

// The routes the server serves (besides the web front end's files at /).
const std::vector<RestRoute>& RestApi();

// The OpenAPI 3.1 document of RestApi(), as JSON text.
std::string OpenApiDocument();

}  // namespace wxroute::server
