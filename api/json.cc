#include "api/json.h"

#include "absl/strings/str_format.h"
#include "google/protobuf/util/json_util.h"
#include "nlohmann/json.hpp"

namespace wxroute::api {

std::string ProtoToJson(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = false;  // lowerCamelCase
  const auto printed = google::protobuf::util::MessageToJsonString(m, &out, options);
  if (!printed.ok()) {
    return nlohmann::json{{"unprintable", std::string(printed.message())}}.dump(
        -1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  return out;
}

Status JsonToProto(const std::string& json, google::protobuf::Message* m) {
  google::protobuf::util::JsonParseOptions options;
  auto parsed = google::protobuf::util::JsonStringToMessage(json, m, options);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "the body is not a valid %s in JSON: %s", m->GetTypeName(), std::string(parsed.message())));
  }
  return absl::OkStatus();
}

}  // namespace wxroute::api
