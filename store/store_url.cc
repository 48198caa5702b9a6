#include "store/store_url.h"

#include <cerrno>
#include <cstring>
#include <fstream>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"

namespace wxroute::store {

bool IsPostgresUrl(const std::string& text) {
  return absl::StartsWith(text, "postgresql://") || absl::StartsWith(text, "postgres://");
}

std::string RedactUrl(const std::string& url) {
  if (!IsPostgresUrl(url)) return url;
  std::string out = url;
  const size_t scheme_end = out.find("://") + 3;
  const size_t authority_end = out.find_first_of("/?", scheme_end);
  const size_t at = out.rfind('@', authority_end == std::string::npos ? out.size() : authority_end);
  if (at != std::string::npos && at >= scheme_end) {
    const size_t colon = out.find(':', scheme_end);
    if (colon != std::string::npos && colon < at) out.replace(colon + 1, at - colon - 1, "***");
  }
  // password=VALUE among the query parameters.
  const size_t query = out.find('?');
  if (query != std::string::npos) {
    size_t pos = query;
    while ((pos = out.find("password=", pos)) != std::string::npos) {
      if (out[pos - 1] != '?' && out[pos - 1] != '&') {
        pos += 9;
        continue;
      }
      const size_t value = pos + 9;
      const size_t end = out.find('&', value);
      out.replace(value, (end == std::string::npos ? out.size() : end) - value, "***");
      pos = value + 3;
    }
  }
  return out;
}

StatusOr<StoreLocation> ParseStoreLocation(const std::string& text) {
  StoreLocation location;
  if (text.empty()) return absl::InvalidArgumentError("the store location is empty");
  if (IsPostgresUrl(text)) {
    location.kind = StoreLocation::Kind::kPostgres;
    location.target = text;
    location.redacted = RedactUrl(text);
    const size_t scheme_end = text.find("://") + 3;
    if (scheme_end >= text.size() || text[scheme_end] == '/' || text[scheme_end] == '?') {
      return InvalidArgument(
          "PostgreSQL URL %s has no host: write postgresql://USER@HOST:PORT/DATABASE",
          location.redacted);
    }
    return location;
  }
  if (absl::StartsWith(text, "sqlite:")) {
    location.target = text.substr(7);
    if (location.target.empty()) {
      return absl::InvalidArgumentError("\"sqlite:\" needs a path: write sqlite:PATH");
    }
  } else if (text.find("://") != std::string::npos) {
    return InvalidArgument(
        "store location \"%s\" has an unknown scheme: allowed are a file path, sqlite:PATH and "
        "postgresql://USER@HOST:PORT/DATABASE",
        RedactUrl(text).substr(0, 200));
  } else {
    location.target = text;
  }
  location.redacted = location.target;
  return location;
}

StatusOr<std::string> ReadPasswordFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    const int err = errno;
    const std::string why = err != 0 ? std::strerror(err) : "cannot be opened";
    if (err == EACCES) {
      return absl::PermissionDeniedError(
          absl::StrFormat("password file %s cannot be read: %s", path, why));
    }
    return absl::NotFoundError(absl::StrFormat("password file %s cannot be opened: %s", path, why));
  }
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("password file %s is empty: its first line is the password", path));
  }
  return line;
}

}  // namespace wxroute::store
