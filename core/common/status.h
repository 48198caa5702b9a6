// Errors are values inside the core: functions that can fail on user input return
// absl::Status / absl::StatusOr<T> whose message says what was wrong and what is allowed.
// The adapters (CLI, server) map the codes to exit codes, gRPC and HTTP statuses.
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_format.h"

namespace wxroute {

using absl::Status;
using absl::StatusOr;

// Shorthand for a user-input error with a printf-style message.
template <typename... Args>
Status InvalidArgument(const absl::FormatSpec<Args...>& format, const Args&... args) {
  return absl::InvalidArgumentError(absl::StrFormat(format, args...));
}

}  // namespace wxroute
