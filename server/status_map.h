// One table for every status the server returns: absl (core) code -> gRPC status, HTTP status
// and the stable string clients see ({"code": "INVALID_ARGUMENT", "message": "..."}).
#pragma once

#include <string>

#include "absl/status/status.h"

namespace wxroute::server {

// "OK", "INVALID_ARGUMENT", ... (the gRPC code names).
std::string StatusCodeName(absl::StatusCode code);

// 200, 400, 404, 429, 499, 504, 500, ...
int HttpStatusFor(absl::StatusCode code);

}  // namespace wxroute::server
