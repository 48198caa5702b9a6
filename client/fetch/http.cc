#include "client/fetch/http.h"

#include <curl/curl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

namespace wxroute::fetch {
namespace {

struct Transfer {
  std::string body;
  const ProgressFn* progress = nullptr;
  double stall_seconds = 30;
  std::chrono::steady_clock::time_point last_data = std::chrono::steady_clock::now();
  size_t last_size = 0;
  bool stalled = false;
};

// libcurl calls this at least once a second, data or not: the stall clock (curl's own low-speed
// limit averages over several seconds, so a burst before a stall would hide it for a while).
int OnProgress(void* user, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
  auto* t = static_cast<Transfer*>(user);
  const auto now = std::chrono::steady_clock::now();
  if (t->body.size() != t->last_size) {
    t->last_size = t->body.size();
    t->last_data = now;
    return 0;
  }
  if (std::chrono::duration<double>(now - t->last_data).count() >= t->stall_seconds) {
    t->stalled = true;
    return 1;  // abort the transfer
  }
  return 0;
}

size_t OnData(char* data, size_t size, size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  t->body.append(data, size * count);
  if (t->progress != nullptr && *t->progress) (*t->progress)(int64_t(t->body.size()));
  return size * count;
}

struct Attempt {
  Status status;
  bool retry = false;
  std::string body;
};

std::string RangeText(std::optional<int64_t> offset, int64_t length) {
  if (!offset) return "the whole file";
  if (length < 0) return absl::StrFormat("bytes %d to the end", *offset);
  return absl::StrFormat("bytes %d-%d (%d bytes)", *offset, *offset + length - 1, length);
}

Attempt Once(const std::string& url, std::optional<int64_t> offset, int64_t length,
             const HttpOptions& o, const ProgressFn& progress) {
  Attempt a;
  CURL* curl = curl_easy_init();
  if (curl == nullptr) {
    a.status = absl::InternalError("libcurl could not start a transfer");
    return a;
  }
  Transfer t;
  t.progress = &progress;
  t.stall_seconds = o.stall_seconds;
  char error[CURL_ERROR_SIZE] = {};
  const std::string range =
      offset ? (length < 0 ? absl::StrFormat("%d-", *offset)
                           : absl::StrFormat("%d-%d", *offset, *offset + length - 1))
             : std::string();
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
  curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 1L);
  curl_easy_setopt(curl, CURLOPT_MAXREDIRS, 5L);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_USERAGENT, "wxroute/" WXROUTE_VERSION);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, long(o.connect_seconds * 1000));
  curl_easy_setopt(curl, CURLOPT_NOPROGRESS, 0L);
  curl_easy_setopt(curl, CURLOPT_XFERINFOFUNCTION, OnProgress);
  curl_easy_setopt(curl, CURLOPT_XFERINFODATA, &t);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, OnData);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &t);
  if (offset) curl_easy_setopt(curl, CURLOPT_RANGE, range.c_str());
  const CURLcode rc = curl_easy_perform(curl);
  long http = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &http);
  curl_off_t declared = -1;
  curl_easy_getinfo(curl, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &declared);
  curl_easy_cleanup(curl);
  const std::string what = absl::StrFormat("%s of %s", RangeText(offset, length), url);
  const int64_t got = int64_t(t.body.size());
  if (t.stalled || rc == CURLE_OPERATION_TIMEDOUT) {
    a.status = absl::DeadlineExceededError(absl::StrFormat(
        "the server stopped answering: no data for %g s while fetching %s (%d bytes received)",
        o.stall_seconds, what, got));
    a.retry = true;
    return a;
  }
  if (rc == CURLE_PARTIAL_FILE || (rc == CURLE_RECV_ERROR && got > 0)) {
    a.status = absl::DataLossError(
        absl::StrFormat("the body was cut short: %d of the %d bytes announced arrived for %s", got,
                        int64_t(declared), what));
    a.retry = true;
    return a;
  }
  if (rc != CURLE_OK) {
    a.status = absl::UnavailableError(absl::StrFormat(
        "cannot fetch %s: %s", what, error[0] != 0 ? error : curl_easy_strerror(rc)));
    a.retry = true;
    return a;
  }
  if (http == 404) {
    a.status = absl::NotFoundError(absl::StrFormat("HTTP 404 (not found) for %s", url));
    return a;
  }
  if (http >= 500 || http == 429) {
    a.status = absl::UnavailableError(absl::StrFormat("HTTP %d for %s", http, url));
    a.retry = true;
    return a;
  }
  if (http != 200 && http != 206) {
    a.status = absl::FailedPreconditionError(absl::StrFormat("HTTP %d for %s", http, url));
    return a;
  }
  if (offset && http == 200) {
    // The server ignored the Range header and sent the whole file: keep the bytes asked for.
    const int64_t want = length < 0 ? got - *offset : length;
    if (*offset <= got && want >= 0 && *offset + want <= got) {
      t.body = t.body.substr(size_t(*offset), size_t(want));
    } else {
      a.status = absl::DataLossError(absl::StrFormat(
          "wrong length: the server sent the whole file (%d bytes) without %s of %s", got,
          RangeText(offset, length), url));
      a.retry = true;
      return a;
    }
  } else if (offset && length >= 0 && got != length) {
    a.status =
        absl::DataLossError(absl::StrFormat("wrong length: asked for %s, got %d bytes", what, got));
    a.retry = true;
    return a;
  }
  a.body = std::move(t.body);
  return a;
}

}  // namespace

Status ValidateHttpOptions(const HttpOptions& o) {
  if (o.retries < 0 || o.retries > 20) {
    return InvalidArgument("--retries %d is not allowed; use 0 to 20", o.retries);
  }
  if (!(o.backoff_seconds >= 0 && o.backoff_seconds <= 60)) {
    return InvalidArgument("--backoff %g s is not allowed; use 0 to 60 s", o.backoff_seconds);
  }
  if (!(o.stall_seconds >= 1 && o.stall_seconds <= 3600)) {
    return InvalidArgument("--stall-timeout %g s is not allowed; use 1 to 3600 s", o.stall_seconds);
  }
  if (!(o.connect_seconds >= 1 && o.connect_seconds <= 600)) {
    return InvalidArgument("connect timeout %g s is not allowed; use 1 to 600 s",
                           o.connect_seconds);
  }
  return absl::OkStatus();
}

StatusOr<std::string> HttpGet(const std::string& url, std::optional<int64_t> offset, int64_t length,
                              const HttpOptions& options, const ProgressFn& progress) {
  static std::once_flag init;
  std::call_once(init, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
  double wait = options.backoff_seconds;
  for (int attempt = 0;; ++attempt) {
    Attempt a = Once(url, offset, length, options, progress);
    if (a.status.ok()) return std::move(a.body);
    if (!a.retry || attempt >= options.retries) {
      if (attempt == 0) return a.status;
      return Status(a.status.code(),
                    absl::StrFormat("%s (after %d attempts)", a.status.message(), attempt + 1));
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    wait = std::min(60.0, wait * 2);
  }
}

}  // namespace wxroute::fetch
