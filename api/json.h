// The one protobuf JSON mapping of the wire messages (lowerCamelCase field names, protobuf's
// default print options), used by the REST adapter, the run log and the CLI's `--format json`,
// so that they print the same document for the same message.
#pragma once

#include <string>

#include "core/common/status.h"
#include "google/protobuf/message.h"

namespace wxroute::api {

// The message in JSON. A message protobuf cannot print (e.g. a Timestamp out of range from the
// binary transport) is {"unprintable": "<protobuf's reason>"}.
std::string ProtoToJson(const google::protobuf::Message& m);

// Parses `json` into `m`; InvalidArgument "the body is not a valid <type> in JSON: ..." when it
// does not parse.
Status JsonToProto(const std::string& json, google::protobuf::Message* m);

}  // namespace wxroute::api
