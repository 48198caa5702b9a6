// HTTP GETs for forecast downloads (libcurl): whole files or one byte range, with retries and
// exponential backoff, a stall timeout, and one clear error per failure
// (docs/forecast-download.md).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "core/common/status.h"

namespace wxroute::fetch {

struct HttpOptions {
  int retries = 4;               // further attempts after the first (0-20)
  double backoff_seconds = 1.0;  // wait before the first retry; doubles each time, at most 60 s
  double stall_seconds = 30;     // no byte received for this long: the server stopped answering
  double connect_seconds = 20;
};

// Checks the options' bounds (named in the error).
Status ValidateHttpOptions(const HttpOptions& options);

// Called with the bytes received so far of the current request.
using ProgressFn = std::function<void(int64_t received)>;

// GETs `url` (bytes [offset, offset + length) when `offset` is given; length -1: to the end).
// Errors, after the retries for the transient ones:
//   NotFound            HTTP 404 (not retried: the file is not published)
//   DeadlineExceeded    the server stopped sending for stall_seconds
//   DataLoss            the body was cut short of its Content-Length, or its length differs
//                       from the range asked for
//   Unavailable         no connection, HTTP 5xx or 429
//   FailedPrecondition  any other HTTP status
StatusOr<std::string> HttpGet(const std::string& url, std::optional<int64_t> offset, int64_t length,
                              const HttpOptions& options, const ProgressFn& progress = nullptr);

}  // namespace wxroute::fetch
