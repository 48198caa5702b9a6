#include "server/openapi.h"

#include <google/protobuf/descriptor.h>

#include <nlohmann/json.hpp>
#include <set>

#include "wxroute/v1/routing.pb.h"

namespace wxroute::server {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using nlohmann::json;

std::string Ref(const Descriptor* d) { return "#/components/schemas/" + d->full_name(); }

// The JSON Schema of one value of a field (not the repetition), by protobuf's JSON mapping;
// message types it refers to are added to `pending`.
json ValueSchema(const FieldDescriptor* f, std::vector<const Descriptor*>* pending) {
  switch (f->type()) {
    case FieldDescriptor::TYPE_DOUBLE:
    case FieldDescriptor::TYPE_FLOAT:
      // Non-finite values print as strings; a number may also be sent as a string.
      return {{"oneOf",
               json::array({{{"type", "number"}},
                            {{"type", "string"}, {"enum", {"NaN", "Infinity", "-Infinity"}}}})}};
    case FieldDescriptor::TYPE_INT64:
    case FieldDescriptor::TYPE_SINT64:
    case FieldDescriptor::TYPE_SFIXED64:
    case FieldDescriptor::TYPE_UINT64:
    case FieldDescriptor::TYPE_FIXED64:
      // Printed as a decimal string; a request may send a number.
      return {{"type", json::array({"string", "integer"})}, {"pattern", "^-?[0-9]+$"}};
    case FieldDescriptor::TYPE_INT32:
    case FieldDescriptor::TYPE_SINT32:
    case FieldDescriptor::TYPE_SFIXED32:
    case FieldDescriptor::TYPE_UINT32:
    case FieldDescriptor::TYPE_FIXED32:
      return {{"type", "integer"}};
    case FieldDescriptor::TYPE_BOOL:
      return {{"type", "boolean"}};
    case FieldDescriptor::TYPE_STRING:
      return {{"type", "string"}};
    case FieldDescriptor::TYPE_BYTES:
      return {{"type", "string"}, {"contentEncoding", "base64"}};
    case FieldDescriptor::TYPE_ENUM: {
      json names = json::array();
      for (int i = 0; i < f->enum_type()->value_count(); ++i) {
        names.push_back(f->enum_type()->value(i)->name());
      }
      return {
          {"oneOf", json::array({{{"type", "string"}, {"enum", names}}, {{"type", "integer"}}})}};
    }
    case FieldDescriptor::TYPE_MESSAGE:
    case FieldDescriptor::TYPE_GROUP: {
      const Descriptor* d = f->message_type();
      if (d->full_name() == "google.protobuf.Timestamp") {
        return {{"type", "string"}, {"format", "date-time"}};
      }
      if (d->full_name() == "google.protobuf.Duration") {
        return {{"type", "string"}, {"pattern", "^-?[0-9]+(\\.[0-9]+)?s$"}};
      }
      pending->push_back(d);
      return {{"$ref", Ref(d)}};
    }
  }
  return json::object();
}

json MessageSchema(const Descriptor* d, std::vector<const Descriptor*>* pending) {
  json properties = json::object();
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    json value;
    if (f->is_map()) {
      value = {{"type", "object"},
               {"additionalProperties", ValueSchema(f->message_type()->map_value(), pending)}};
    } else if (f->is_repeated()) {
      value = {{"type", "array"}, {"items", ValueSchema(f, pending)}};
    } else {
      value = ValueSchema(f, pending);
    }
    properties[f->json_name()] = value;
  }
  // The server prints only the message's fields: anything else is drift.
  return {{"type", "object"}, {"properties", properties}, {"additionalProperties", false}};
}

json Content(const std::string& type, const json& schema) { return {{type, {{"schema", schema}}}}; }

const char* kErrorSchema = R"({"type": "object", "required": ["code", "message"],
  "properties": {"code": {"type": "string", "description": "the gRPC status name, e.g. INVALID_ARGUMENT"},
                 "message": {"type": "string", "description": "what was wrong and what is allowed"}},
  "additionalProperties": false})";

}  // namespace

const std::vector<RestRoute>& RestApi() {
  static const std::vector<RestRoute> routes = [] {
    const RestParameter id{"id", "path", true, "string", ""};
    const RestParameter page_size{"pageSize", "query", false, "integer", "results per page"};
    const RestParameter page_token{"pageToken", "query", false, "string",
                                   "from the previous page's nextPageToken"};
    const RestParameter bbox{"bbox", "query", true, "string",
                             "WEST,SOUTH,EAST,NORTH in degrees, e.g. -152,-19,-148,-16"};
    std::vector<RestRoute> r;
    // A route answering a proto message in JSON.
    auto proto = [&](std::string method, std::string path, std::string op, std::string summary,
                     std::vector<RestParameter> params, const Descriptor* response,
                     const Descriptor* body = nullptr, int status = 200) -> RestRoute& {
      RestRoute route;
      route.method = std::move(method);
      route.path = std::move(path);
      route.operation_id = std::move(op);
      route.summary = std::move(summary);
      route.parameters = std::move(params);
      route.response = response;
      route.body = body;
      route.success_status = status;
      return r.emplace_back(std::move(route));
    };
    // A route answering another media type, or JSON described by `schema`.
    auto raw = [&](std::string method, std::string path, std::string op, std::string summary,
                   std::vector<RestParameter> params, std::string type, std::string schema) {
      RestRoute& route = proto(std::move(method), std::move(path), std::move(op),
                               std::move(summary), std::move(params), nullptr);
      route.raw_response_type = std::move(type);
      route.raw_schema_json = std::move(schema);
    };
    proto("post", "/v1/routes:solve", "SolveRoute", "Solve a route with its error bar", {},
          v1::SolveRouteResponse::descriptor(), v1::SolveRouteRequest::descriptor());
    proto("post", "/v1/routes:solveEnsemble", "SolveEnsemble",
          "Solve a route on every member of an ensemble: arrival times, corridor and the "
          "uncertainty budget",
          {}, v1::SolveEnsembleResponse::descriptor(), v1::SolveEnsembleRequest::descriptor());
    proto("get", "/v1/datasets", "ListDatasets", "The weather datasets the server offers", {},
          v1::ListDatasetsResponse::descriptor());
    proto("get", "/v1/datasets/{id}/wind", "GetWindField",
          "A dataset's wind on a coarse grid at one time, for maps",
          {{"id", "path", true, "string", "the dataset id"},
           {"time", "query", true, "string", "RFC 3339 UTC time"},
           bbox,
           {"step", "query", false, "number", "grid step in degrees"}},
          v1::WindField::descriptor());
    proto("get", "/v1/polars", "ListPolars", "The shipped and uploaded polars", {},
          v1::ListPolarsResponse::descriptor());
    proto("put", "/v1/polars/{id}", "PutPolar", "Upload a polar file (the body is the file's text)",
          {{"id", "path", true, "string", "1-64 of [A-Za-z0-9_-]; not a shipped id"}},
          v1::PutPolarResponse::descriptor())
        .raw_body_type = "text/plain";
    proto("get", "/v1/runs", "ListRuns", "The run log, newest first",
          {{"receivedFrom", "query", false, "string", "RFC 3339"},
           {"receivedTo", "query", false, "string", "RFC 3339"},
           {"routeKey", "query", false, "string", "START_LAT,START_LON>FINISH_LAT,FINISH_LON"},
           {"statusCode", "query", false, "string", "OK, INVALID_ARGUMENT, ..."},
           page_size,
           page_token},
          v1::ListRunsResponse::descriptor());
    proto("get", "/v1/runs/{id}", "GetRun", "One run of the log", {id}, v1::Run::descriptor());
    raw("get", "/v1/land", "GetLand", "Coastlines in a box as GeoJSON",
        {bbox, {"resolution", "query", false, "string", "c, l, i (default), h or f"}},
        "application/geo+json",
        R"({"type": "object", "required": ["type", "features"],
            "properties": {"type": {"const": "FeatureCollection"}, "features": {"type": "array"}}})");
    proto("post", "/v1/studies", "StartStudy", "Start a study in the background", {},
          v1::Study::descriptor(), v1::StudySpec::descriptor(), 202);
    proto("get", "/v1/studies", "ListStudies", "Studies, newest first", {},
          v1::ListStudiesResponse::descriptor());
    proto("get", "/v1/studies/{id}", "GetStudy", "A study with its progress and statistics",
          {id, {"view", "query", false, "string", "\"full\" adds the statistics per departure"}},
          v1::Study::descriptor());
    proto("post", "/v1/studies/{id}:cancel", "CancelStudy", "Cancel a study", {id},
          v1::Study::descriptor());
    proto("get", "/v1/studies/{id}/results", "ListStudyResults", "A study's samples by page",
          {id, page_size, page_token}, v1::ListStudyResultsResponse::descriptor());
    raw("get", "/v1/studies/{id}/figures/{name}.{format}", "GetStudyFigure",
        "A study's figure (SVG) or table (CSV)",
        {id,
         {"name", "path", true, "string", "e.g. vt_vs_dn, statistics"},
         {"format", "path", true, "string", "svg or csv"}},
        "image/svg+xml", "");
    raw("get", "/healthz", "Health", "SERVING or NOT_SERVING", {}, "",
        R"({"type": "object", "required": ["status"], "additionalProperties": false,
            "properties": {"status": {"enum": ["SERVING", "NOT_SERVING"]}}})");
    raw("get", "/readyz", "Ready", "Ready to serve: not stopping, and gRPC answering", {}, "",
        R"({"type": "object", "required": ["status"], "properties": {"status": {"type": "string"}}})");
    raw("get", "/metrics", "Metrics", "Prometheus metrics", {}, "text/plain", "");
    raw("get", "/v1/openapi.json", "OpenApi", "This document", {}, "",
        R"({"type": "object", "required": ["openapi", "paths", "components"]})");
    return r;
  }();
  return routes;
}

std::string OpenApiDocument() {
  std::vector<const Descriptor*> pending;
  json paths = json::object();
  for (const RestRoute& r : RestApi()) {
    json op = {{"operationId", r.operation_id}, {"summary", r.summary}};
    json params = json::array();
    for (const RestParameter& p : r.parameters) {
      json param = {
          {"name", p.name}, {"in", p.in}, {"required", p.required}, {"schema", {{"type", p.type}}}};
      if (!p.description.empty()) param["description"] = p.description;
      params.push_back(param);
    }
    if (!params.empty()) op["parameters"] = params;
    if (r.body) {
      pending.push_back(r.body);
      op["requestBody"] = {{"required", true},
                           {"content", Content("application/json", {{"$ref", Ref(r.body)}})}};
    } else if (!r.raw_body_type.empty()) {
      op["requestBody"] = {{"required", true},
                           {"content", Content(r.raw_body_type, {{"type", "string"}})}};
    }
    json ok = {{"description", "success"}};
    if (r.response) {
      pending.push_back(r.response);
      ok["content"] = Content("application/json", {{"$ref", Ref(r.response)}});
    } else if (!r.raw_schema_json.empty()) {
      ok["content"] =
          Content(r.raw_response_type.empty() ? "application/json" : r.raw_response_type,
                  json::parse(r.raw_schema_json));
    } else {
      ok["content"] = Content(r.raw_response_type, {{"type", "string"}});
    }
    op["responses"] = {
        {std::to_string(r.success_status), ok},
        {"default",
         {{"description",
           "an error: the HTTP status follows the gRPC code (400, 401, 404, 408, 409, 413, "
           "415, 429, 431, 499, 500, 503, 504)"},
          {"content", Content("application/json", {{"$ref", "#/components/schemas/Error"}})}}}};
    paths[r.path][r.method] = op;
  }
  json schemas = json::object();
  schemas["Error"] = json::parse(kErrorSchema);
  std::set<std::string> done;
  while (!pending.empty()) {
    const Descriptor* d = pending.back();
    pending.pop_back();
    if (!done.insert(d->full_name()).second) continue;
    schemas[d->full_name()] = MessageSchema(d, &pending);
  }
  const json doc = {
      {"openapi", "3.1.0"},
      {"info",
       {{"title", "wxroute REST API"},
        {"version", WXROUTE_VERSION},
        {"description",
         "Weather routing with error bars. The JSON of each message is protobuf's JSON mapping of "
         "proto/wxroute/v1/routing.proto (docs/api.md); the gRPC API has the same messages."}}},
      {"paths", paths},
      {"components",
       {{"schemas", schemas},
        {"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}},
      {"security", json::array({json::object({{"bearer", json::array()}}), json::object()})}};
  return doc.dump(2);
}

}  // namespace wxroute::server
