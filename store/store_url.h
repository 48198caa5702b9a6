// Where a store lives: a SQLite file ("sqlite:PATH" or a plain path) or a PostgreSQL database
// ("postgresql://user@host:port/db" or "postgres://..."). See docs/storage.md.
#pragma once

#include <string>

#include "core/common/status.h"

namespace wxroute::store {

struct StoreLocation {
  enum class Kind { kSqlite, kPostgres };
  Kind kind = Kind::kSqlite;
  std::string target;    // the SQLite path, or the PostgreSQL URL as given (libpq parses it)
  std::string redacted;  // for logs and errors: the URL with any password replaced by "***"
};

// Parses a --db / --study-db value. InvalidArgument for an empty value, "sqlite:" without a
// path, or a PostgreSQL URL with no host part.
StatusOr<StoreLocation> ParseStoreLocation(const std::string& text);

// True for "postgresql://..." and "postgres://...".
bool IsPostgresUrl(const std::string& text);

// The URL with the password of its user-info part (user:PASSWORD@) and any password=VALUE query
// parameter replaced by "***"; other text unchanged.
std::string RedactUrl(const std::string& url);

// The first line of a password file, without its line end. NotFound / PermissionDenied naming
// the file; InvalidArgument for an empty password.
StatusOr<std::string> ReadPasswordFile(const std::string& path);

}  // namespace wxroute::store
