// Checks every request gets whatever its transport (gRPC or REST): the bytes the binary
// transport or the JSON body let through that the handlers must not see.
#pragma once

#include <string>

#include "core/common/status.h"
#include "google/protobuf/message.h"

namespace wxroute::server {

// Every google.protobuf.Timestamp in `m` (nested and repeated included) within its range: the
// binary transport does not check what the JSON mapping refuses. The error names the field.
absl::Status CheckTimestamps(const google::protobuf::Message& m, const std::string& prefix = "");

// A REST body that a handler parses as JSON or stores as text: valid UTF-8, or an error naming
// `what` and the first bad byte.
absl::Status CheckUtf8(const std::string& bytes, const std::string& what);

}  // namespace wxroute::server
