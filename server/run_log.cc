#include "server/run_log.h"

#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <system_error>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/text_bytes.h"

namespace wxroute::server {
namespace {

// ---- Schema ---------------------------------------------------------------------------------
//
// The schema version is PRAGMA user_version. kMigrations[v] takes a database from version v to
// v + 1 and ends by setting user_version; Open applies the missing steps in one IMMEDIATE
// transaction, so a fresh file (version 0) runs every step and a migrated file ends up with
// exactly the schema of a fresh one. Steps are never edited once released: a change is a new step.

// 0 -> 1: the first release (gRPC only): the runs table and the index for the newest-first list.
constexpr const char* kMigrationTo1 = R"sql(
CREATE TABLE runs (
  id               TEXT PRIMARY KEY NOT NULL,
  method           TEXT NOT NULL,
  received_unix_ms INTEGER NOT NULL,
  started_unix_ms  INTEGER NOT NULL,
  finished_unix_ms INTEGER NOT NULL,
  peer             TEXT NOT NULL,
  request_json     TEXT NOT NULL,
  status_code      TEXT NOT NULL,
  status_message   TEXT NOT NULL,
  route_key        TEXT NOT NULL,
  voyage_hours     REAL,
  gci_fine         REAL,
  convergence      TEXT NOT NULL,
  grids            INTEGER NOT NULL,
  arcs             INTEGER NOT NULL,
  solve_ms         REAL NOT NULL,
  dataset_id       TEXT NOT NULL,
  dataset_sha256   TEXT NOT NULL,
  polar_id         TEXT NOT NULL,
  polar_sha256     TEXT NOT NULL,
  server_version   TEXT NOT NULL
);
CREATE INDEX runs_by_received ON runs (received_unix_ms DESC, id DESC);
PRAGMA user_version = 1;
)sql";

// 1 -> 2: the REST transport, the GCI half-width and request truncation bookkeeping, plus the
// indexes for the filtered lists. Version 1 servers only spoke gRPC and never truncated.
constexpr const char* kMigrationTo2 = R"sql(
ALTER TABLE runs ADD COLUMN transport TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN half_width_hours REAL;
ALTER TABLE runs ADD COLUMN request_json_truncated INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN request_json_bytes INTEGER NOT NULL DEFAULT 0;
UPDATE runs SET transport = 'grpc', request_json_bytes = length(CAST(request_json AS BLOB));
CREATE INDEX runs_by_route ON runs (route_key, received_unix_ms DESC, id DESC);
CREATE INDEX runs_by_status ON runs (status_code, received_unix_ms DESC, id DESC);
CREATE INDEX runs_by_method ON runs (method, received_unix_ms DESC, id DESC);
PRAGMA user_version = 2;
)sql";

// 2 -> 3: the digest of the request as received (rejected requests keep an excerpt or nothing).
constexpr const char* kMigrationTo3 = R"sql(
ALTER TABLE runs ADD COLUMN request_sha256 TEXT NOT NULL DEFAULT '';
PRAGMA user_version = 3;
)sql";

// 3 -> 4: the discretisation and estimator (the columns of kOptionalColumns). Older rows keep
// NULL: which lattice, arcs and estimator they used was not recorded.
constexpr const char* kMigrationTo4 = R"sql(
ALTER TABLE runs ADD COLUMN lattice TEXT;
ALTER TABLE runs ADD COLUMN arc_model TEXT;
ALTER TABLE runs ADD COLUMN estimator TEXT;
ALTER TABLE runs ADD COLUMN ladder_grids INTEGER;
PRAGMA user_version = 4;
)sql";

// 4 -> 5: where the arcs read the weather ("trapezoid": both ends, "start": the first node).
// Older rows keep NULL: not recorded.
constexpr const char* kMigrationTo5 = R"sql(
ALTER TABLE runs ADD COLUMN arc_weather TEXT;
PRAGMA user_version = 5;
)sql";

// 5 -> 6: the dataset version a run solved on (a refreshed forecast alias names one run).
// Older rows keep NULL: not recorded.
constexpr const char* kMigrationTo6 = R"sql(
ALTER TABLE runs ADD COLUMN dataset_version TEXT;
PRAGMA user_version = 6;
)sql";

constexpr const char* kMigrations[] = {kMigrationTo1, kMigrationTo2, kMigrationTo3,
                                       kMigrationTo4, kMigrationTo5, kMigrationTo6};
static_assert(std::size(kMigrations) == static_cast<size_t>(RunLog::kSchemaVersion));

// The columns every schema-3 row has, in the order shared by INSERT (parameters 1..26) and
// SELECT (result columns 0..25).
constexpr const char* kFixedColumns =
    "id, method, transport, received_unix_ms, started_unix_ms, finished_unix_ms, peer, "
    "request_json, request_json_truncated, request_json_bytes, status_code, status_message, "
    "route_key, voyage_hours, gci_fine, half_width_hours, convergence, grids, arcs, solve_ms, "
    "dataset_id, dataset_sha256, polar_id, polar_sha256, server_version, request_sha256";
constexpr int kFixedColumnCount = 26;

// Nullable columns added from schema 4 on, after the fixed ones, each bound from and read into
// one std::optional member of RunRecord (NULL <-> nullopt). Adding one is a migration step that
// ADDs the column, a RunRecord member and a row here.
struct OptionalColumn {
  const char* name;
  std::optional<std::string> RunRecord::*text = nullptr;  // a TEXT column, or
  std::optional<int64_t> RunRecord::*integer = nullptr;   // an INTEGER column
};
const OptionalColumn kOptionalColumns[] = {
    {"lattice", &RunRecord::lattice},         {"arc_model", &RunRecord::arc_model},
    {"estimator", &RunRecord::estimator},     {"ladder_grids", nullptr, &RunRecord::ladder_grids},
    {"arc_weather", &RunRecord::arc_weather}, {"dataset_version", &RunRecord::dataset_version},
};
constexpr int kColumnCount = kFixedColumnCount + int(std::size(kOptionalColumns));

// Every column in INSERT / SELECT order.
const std::string& Columns() {
  static const std::string* columns = [] {
    auto* c = new std::string(kFixedColumns);
    for (const OptionalColumn& o : kOptionalColumns) absl::StrAppend(c, ", ", o.name);
    return c;
  }();
  return *columns;
}

constexpr size_t kMaxIdBytes = 128;
constexpr int kBusyTimeoutMs = 5000;

// List filter bits: which optional clauses a cached List statement has.
enum ListFilter : unsigned {
  kFilterFrom = 1,
  kFilterTo = 2,
  kFilterRoute = 4,
  kFilterStatus = 8,
  kFilterMethod = 16,
  kFilterCursor = 32,
};

// ---- SQLite helpers -------------------------------------------------------------------------

absl::StatusCode CodeForSqlite(int rc) {
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return absl::StatusCode::kUnavailable;
    case SQLITE_CONSTRAINT:
      return rc == SQLITE_CONSTRAINT_PRIMARYKEY || rc == SQLITE_CONSTRAINT_UNIQUE
                 ? absl::StatusCode::kAlreadyExists
                 : absl::StatusCode::kInternal;
    case SQLITE_FULL:
    case SQLITE_TOOBIG:
      return absl::StatusCode::kResourceExhausted;
    case SQLITE_READONLY:
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return absl::StatusCode::kPermissionDenied;
    case SQLITE_CANTOPEN:
    case SQLITE_NOTADB:
      return absl::StatusCode::kFailedPrecondition;
    case SQLITE_CORRUPT:
      return absl::StatusCode::kDataLoss;
    default:
      return absl::StatusCode::kInternal;
  }
}

Status SqliteStatus(int rc, const std::string& path, const std::string& what, const char* message) {
  return Status(CodeForSqlite(rc),
                absl::StrFormat("run log %s: %s: %s (sqlite error %d: %s)", path, what,
                                message != nullptr ? message : "", rc, sqlite3_errstr(rc)));
}

// Resets and unbinds a statement when it goes out of scope, so it is ready for the next call and
// holds no pointers into the caller's strings.
class StmtGuard {
 public:
  explicit StmtGuard(sqlite3_stmt* stmt) : stmt_(stmt) {}
  ~StmtGuard() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  StmtGuard(const StmtGuard&) = delete;
  StmtGuard& operator=(const StmtGuard&) = delete;

 private:
  sqlite3_stmt* stmt_;
};

// Binds text without copying (destructor nullptr = SQLITE_STATIC): the string must outlive the
// step, which StmtGuard guarantees by clearing bindings at scope exit.
int BindText(sqlite3_stmt* stmt, int index, const std::string& text) {
  return sqlite3_bind_text64(stmt, index, text.data(), text.size(), nullptr, SQLITE_UTF8);
}

int BindOptionalDouble(sqlite3_stmt* stmt, int index, const std::optional<double>& value) {
  if (!value.has_value() || std::isnan(*value)) return sqlite3_bind_null(stmt, index);
  return sqlite3_bind_double(stmt, index, *value);
}

std::string ColumnText(sqlite3_stmt* stmt, int column) {
  const unsigned char* text = sqlite3_column_text(stmt, column);
  if (text == nullptr) return std::string();
  return std::string(reinterpret_cast<const char*>(text),
                     static_cast<size_t>(sqlite3_column_bytes(stmt, column)));
}

std::optional<double> ColumnOptionalDouble(sqlite3_stmt* stmt, int column) {
  if (sqlite3_column_type(stmt, column) == SQLITE_NULL) return std::nullopt;
  return sqlite3_column_double(stmt, column);
}

RunRecord ReadRecord(sqlite3_stmt* stmt) {
  RunRecord r;
  int c = 0;
  r.id = ColumnText(stmt, c++);
  r.method = ColumnText(stmt, c++);
  r.transport = ColumnText(stmt, c++);
  r.received_unix_ms = sqlite3_column_int64(stmt, c++);
  r.started_unix_ms = sqlite3_column_int64(stmt, c++);
  r.finished_unix_ms = sqlite3_column_int64(stmt, c++);
  r.peer = ColumnText(stmt, c++);
  r.request_json = ColumnText(stmt, c++);
  r.request_json_truncated = sqlite3_column_int(stmt, c++) != 0;
  r.request_json_bytes = sqlite3_column_int64(stmt, c++);
  r.status_code = ColumnText(stmt, c++);
  r.status_message = ColumnText(stmt, c++);
  r.route_key = ColumnText(stmt, c++);
  r.voyage_hours = ColumnOptionalDouble(stmt, c++);
  r.gci_fine = ColumnOptionalDouble(stmt, c++);
  r.half_width_hours = ColumnOptionalDouble(stmt, c++);
  r.convergence = ColumnText(stmt, c++);
  r.grids = sqlite3_column_int(stmt, c++);
  r.arcs = sqlite3_column_int64(stmt, c++);
  r.solve_ms = sqlite3_column_double(stmt, c++);
  r.dataset_id = ColumnText(stmt, c++);
  r.dataset_sha256 = ColumnText(stmt, c++);
  r.polar_id = ColumnText(stmt, c++);
  r.polar_sha256 = ColumnText(stmt, c++);
  r.server_version = ColumnText(stmt, c++);
  r.request_sha256 = ColumnText(stmt, c++);
  for (const OptionalColumn& o : kOptionalColumns) {
    const int column = c++;
    if (sqlite3_column_type(stmt, column) == SQLITE_NULL) continue;
    if (o.text != nullptr) r.*o.text = ColumnText(stmt, column);
    if (o.integer != nullptr) r.*o.integer = sqlite3_column_int64(stmt, column);
  }
  return r;
}

// Binds every column of `r` in Columns() order; returns the first failing SQLite code.
int BindRecord(sqlite3_stmt* stmt, const RunRecord& r) {
  int i = 1;
  int rc = SQLITE_OK;
  auto check = [&rc](int result) {
    if (rc == SQLITE_OK) rc = result;
  };
  check(BindText(stmt, i++, r.id));
  check(BindText(stmt, i++, r.method));
  check(BindText(stmt, i++, r.transport));
  check(sqlite3_bind_int64(stmt, i++, r.received_unix_ms));
  check(sqlite3_bind_int64(stmt, i++, r.started_unix_ms));
  check(sqlite3_bind_int64(stmt, i++, r.finished_unix_ms));
  check(BindText(stmt, i++, r.peer));
  check(BindText(stmt, i++, r.request_json));
  check(sqlite3_bind_int(stmt, i++, r.request_json_truncated ? 1 : 0));
  check(sqlite3_bind_int64(stmt, i++, r.request_json_bytes));
  check(BindText(stmt, i++, r.status_code));
  check(BindText(stmt, i++, r.status_message));
  check(BindText(stmt, i++, r.route_key));
  check(BindOptionalDouble(stmt, i++, r.voyage_hours));
  check(BindOptionalDouble(stmt, i++, r.gci_fine));
  check(BindOptionalDouble(stmt, i++, r.half_width_hours));
  check(BindText(stmt, i++, r.convergence));
  check(sqlite3_bind_int(stmt, i++, r.grids));
  check(sqlite3_bind_int64(stmt, i++, r.arcs));
  check(sqlite3_bind_double(stmt, i++, r.solve_ms));
  check(BindText(stmt, i++, r.dataset_id));
  check(BindText(stmt, i++, r.dataset_sha256));
  check(BindText(stmt, i++, r.polar_id));
  check(BindText(stmt, i++, r.polar_sha256));
  check(BindText(stmt, i++, r.server_version));
  check(BindText(stmt, i++, r.request_sha256));
  for (const OptionalColumn& o : kOptionalColumns) {
    const int index = i++;
    if (o.text != nullptr && (r.*o.text).has_value()) {
      check(BindText(stmt, index, *(r.*o.text)));
    } else if (o.integer != nullptr && (r.*o.integer).has_value()) {
      check(sqlite3_bind_int64(stmt, index, *(r.*o.integer)));
    } else {
      check(sqlite3_bind_null(stmt, index));
    }
  }
  return rc;
}

// ---- Page tokens ----------------------------------------------------------------------------
//
// A token is web-safe base64 of "r1.<filters>.<received_unix_ms>.<id>.<check>" for the last row
// of the previous page: <filters> (16 hex) is a fingerprint of the filters it was issued for and
// <check> (16 hex) a checksum of everything before it, so a truncated or edited token is refused
// rather than silently listing from some other position. (Not a MAC: a forged cursor can only
// select a starting point within rows the filters already allow.)

constexpr uint64_t kFnvOffset = 14695981039346656037ull;

uint64_t Fnv1a(uint64_t hash, const std::string& bytes) {
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

std::string Hex16(uint64_t value) { return absl::StrFormat("%016x", value); }

uint64_t FilterFingerprint(const RunQuery& q) {
  auto optional_int = [](const std::optional<int64_t>& v) {
    return v.has_value() ? absl::StrCat("=", *v) : std::string("-");
  };
  auto optional_string = [](const std::optional<std::string>& v) {
    return v.has_value() ? absl::StrCat("=", v->size(), ":", *v) : std::string("-");
  };
  const std::string canonical =
      absl::StrCat("from", optional_int(q.received_from_unix_ms), ";to",
                   optional_int(q.received_to_unix_ms), ";route", optional_string(q.route_key),
                   ";status", optional_string(q.status_code), ";method", optional_string(q.method));
  return Fnv1a(kFnvOffset, canonical);
}

std::string EncodePageToken(uint64_t fingerprint, int64_t received_unix_ms, const std::string& id) {
  const std::string body = absl::StrCat("r1.", Hex16(fingerprint), ".", received_unix_ms, ".", id);
  return absl::WebSafeBase64Escape(absl::StrCat(body, ".", Hex16(Fnv1a(kFnvOffset, body))));
}

struct Cursor {
  int64_t received_unix_ms = 0;
  std::string id;
};

StatusOr<Cursor> DecodePageToken(const std::string& token, uint64_t fingerprint) {
  const Status malformed = absl::InvalidArgumentError(
      "page_token is malformed: pass the next_page_token of a previous List unchanged");
  if (token.size() > 1024) return malformed;
  std::string plain;
  if (!absl::WebSafeBase64Unescape(token, &plain)) return malformed;
  // "r1." + 16 hex + "." + received + "." + id + "." + 16 hex
  if (plain.size() < 3 + 16 + 1 + 1 + 1 + 1 + 1 + 16 || plain.rfind("r1.", 0) != 0) {
    return malformed;
  }
  const size_t check_dot = plain.size() - 17;
  if (plain[check_dot] != '.') return malformed;
  const std::string body = plain.substr(0, check_dot);
  uint64_t check = 0;
  if (!absl::SimpleHexAtoi(plain.substr(check_dot + 1), &check) ||
      check != Fnv1a(kFnvOffset, body)) {
    return malformed;
  }
  const size_t fp_begin = 3;
  const size_t fp_end = body.find('.', fp_begin);
  if (fp_end == std::string::npos || fp_end - fp_begin != 16) return malformed;
  const size_t received_end = body.find('.', fp_end + 1);
  if (received_end == std::string::npos) return malformed;
  Cursor cursor;
  cursor.id = body.substr(received_end + 1);
  uint64_t token_fp = 0;
  if (!absl::SimpleHexAtoi(body.substr(fp_begin, 16), &token_fp) ||
      !absl::SimpleAtoi(body.substr(fp_end + 1, received_end - fp_end - 1),
                        &cursor.received_unix_ms) ||
      cursor.id.empty() || cursor.id.size() > kMaxIdBytes) {
    return malformed;
  }
  if (token_fp != fingerprint) {
    return absl::InvalidArgumentError(
        "page_token was issued for a List with other filters: keep received_from_unix_ms, "
        "received_to_unix_ms, route_key, status_code and method unchanged while paging");
  }
  return cursor;
}

// The List statement for a filter mask: fixed clauses with named parameters, never values.
std::string ListSql(unsigned mask) {
  std::string sql = absl::StrCat("SELECT ", Columns(), " FROM runs WHERE 1");
  if (mask & kFilterFrom) absl::StrAppend(&sql, " AND received_unix_ms >= :from");
  if (mask & kFilterTo) absl::StrAppend(&sql, " AND received_unix_ms <= :to");
  if (mask & kFilterRoute) absl::StrAppend(&sql, " AND route_key = :route");
  if (mask & kFilterStatus) absl::StrAppend(&sql, " AND status_code = :status");
  if (mask & kFilterMethod) absl::StrAppend(&sql, " AND method = :method");
  if (mask & kFilterCursor) {
    absl::StrAppend(&sql, " AND (received_unix_ms, id) < (:cursor_received, :cursor_id)");
  }
  absl::StrAppend(&sql, " ORDER BY received_unix_ms DESC, id DESC LIMIT :limit");
  return sql;
}

}  // namespace

std::string MakeRouteKey(double start_lat, double start_lon, double finish_lat, double finish_lon) {
  // Round first and add +0.0 so that values rounding to zero print "0.000", never "-0.000".
  auto r = [](double v) { return std::round(v * 1000.0) / 1000.0 + 0.0; };
  return absl::StrFormat("%.3f,%.3f>%.3f,%.3f", r(start_lat), r(start_lon), r(finish_lat),
                         r(finish_lon));
}

// ---- RunLog ---------------------------------------------------------------------------------

RunLog::RunLog(std::string path, sqlite3* db) : path_(std::move(path)), db_(db) {}

RunLog::~RunLog() {
  sqlite3_finalize(insert_stmt_);
  sqlite3_finalize(get_stmt_);
  sqlite3_finalize(count_stmt_);
  for (auto& [mask, stmt] : list_stmts_) sqlite3_finalize(stmt);
  sqlite3_close_v2(db_);
}

Status RunLog::Error(const std::string& what) const {
  return SqliteStatus(sqlite3_extended_errcode(db_), path_, what, sqlite3_errmsg(db_));
}

Status RunLog::Prepare(const char* sql, sqlite3_stmt** stmt) const {
  if (sqlite3_prepare_v2(db_, sql, -1, stmt, nullptr) != SQLITE_OK) {
    return Error(absl::StrCat("preparing \"", sql, "\""));
  }
  return absl::OkStatus();
}

std::string RunLog::NewId() {
  // 128 random bits as 32 lower-case hex digits.
  std::string id;
  id.reserve(32);
  for (int i = 0; i < 4; ++i) {
    absl::StrAppend(&id, absl::StrFormat("%08x", static_cast<uint32_t>(random_())));
  }
  return id;
}

StatusOr<std::unique_ptr<RunLog>> RunLog::Open(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) return absl::InvalidArgumentError("run log path is empty");
  if (path != ":memory:") {
    std::error_code ec;
    const fs::path file(path);
    if (fs::is_directory(file, ec)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "run log path %s is a directory; give a database file path such as %s/runs.db", path,
          path));
    }
    const fs::path parent = file.has_parent_path() ? file.parent_path() : fs::path(".");
    if (!fs::exists(parent, ec)) {
      return absl::NotFoundError(absl::StrFormat(
          "cannot open run log %s: directory %s does not exist", path, parent.string()));
    }
    if (!fs::is_directory(parent, ec)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("cannot open run log %s: %s is not a directory", path, parent.string()));
    }
  }

  sqlite3* db = nullptr;
  const int open_rc = sqlite3_open_v2(
      path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (open_rc != SQLITE_OK) {
    Status status = SqliteStatus(open_rc, path, "cannot open",
                                 db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(open_rc));
    sqlite3_close_v2(db);
    return status;
  }
  std::unique_ptr<RunLog> log(new RunLog(path, db));
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, kBusyTimeoutMs);

  auto exec = [&log](const char* sql, const std::string& what) -> Status {
    if (sqlite3_exec(log->db_, sql, nullptr, nullptr, nullptr) != SQLITE_OK) {
      return log->Error(what);
    }
    return absl::OkStatus();
  };
  // The schema version, read without writing anything (a refused file is left untouched).
  auto read_version = [&log](int* version) -> Status {
    sqlite3_stmt* stmt = nullptr;
    if (Status s = log->Prepare("PRAGMA user_version", &stmt); !s.ok()) return s;
    const int rc = sqlite3_step(stmt);
    if (rc == SQLITE_ROW) *version = sqlite3_column_int(stmt, 0);
    Status status = rc == SQLITE_ROW ? absl::OkStatus() : log->Error("reading user_version");
    sqlite3_finalize(stmt);
    return status;
  };
  // Newer versions are refused; version 0 must be an empty file (never take over somebody
  // else's SQLite database).
  auto check_usable = [&log](int version) -> Status {
    if (version > kSchemaVersion) {
      return absl::FailedPreconditionError(absl::StrFormat(
          "run log %s has schema version %d, newer than version %d that this wxroute-server "
          "knows; refusing to open it (upgrade the server or use another file)",
          log->path_, version, kSchemaVersion));
    }
    if (version != 0) return absl::OkStatus();
    sqlite3_stmt* stmt = nullptr;
    if (Status s = log->Prepare("SELECT count(*) FROM sqlite_schema", &stmt); !s.ok()) return s;
    const int rc = sqlite3_step(stmt);
    const int64_t objects = rc == SQLITE_ROW ? sqlite3_column_int64(stmt, 0) : -1;
    Status status = rc == SQLITE_ROW ? absl::OkStatus() : log->Error("reading the schema");
    sqlite3_finalize(stmt);
    if (status.ok() && objects > 0) {
      status = absl::FailedPreconditionError(absl::StrFormat(
          "%s is a SQLite database with %d schema objects but no schema version: not a wxroute "
          "run log; refusing to modify it",
          log->path_, objects));
    }
    return status;
  };

  int version = 0;
  if (Status s = read_version(&version); !s.ok()) return s;
  if (Status s = check_usable(version); !s.ok()) return s;

  // WAL + synchronous=FULL: every commit fsyncs the WAL before Insert returns.
  {
    sqlite3_stmt* stmt = nullptr;
    if (Status s = log->Prepare("PRAGMA journal_mode = WAL", &stmt); !s.ok()) return s;
    const int rc = sqlite3_step(stmt);
    const std::string mode = rc == SQLITE_ROW ? ColumnText(stmt, 0) : std::string();
    Status status = rc == SQLITE_ROW ? absl::OkStatus() : log->Error("setting journal_mode=WAL");
    sqlite3_finalize(stmt);
    if (!status.ok()) return status;
    if (mode != "wal") {
      // Still durable with synchronous=FULL (rollback journal); only readers block writers.
      spdlog::warn("run log {}: journal_mode is '{}', WAL unavailable here", log->path_, mode);
    }
  }
  if (Status s = exec("PRAGMA synchronous = FULL", "setting synchronous=FULL"); !s.ok()) return s;

  if (version < kSchemaVersion) {
    // IMMEDIATE takes the write lock up front; re-read the version under it in case another
    // process migrated the file in the meantime.
    if (Status s = exec("BEGIN IMMEDIATE", "starting the schema migration"); !s.ok()) return s;
    Status status = read_version(&version);
    if (status.ok()) status = check_usable(version);
    const int from_version = version;
    for (; status.ok() && version < kSchemaVersion; ++version) {
      status = exec(kMigrations[version], absl::StrFormat("migrating the schema from version %d "
                                                          "to %d",
                                                          version, version + 1));
    }
    if (status.ok()) status = exec("COMMIT", "committing the schema migration");
    if (!status.ok()) {
      sqlite3_exec(log->db_, "ROLLBACK", nullptr, nullptr, nullptr);
      return status;
    }
    if (from_version == 0) {
      spdlog::info("run log {}: created (schema version {})", log->path_, version);
    } else if (from_version != version) {
      spdlog::info("run log {}: migrated schema version {} -> {}", log->path_, from_version,
                   version);
    }
  }
  if (Status s = read_version(&version); !s.ok()) return s;
  if (version != kSchemaVersion) {
    return absl::InternalError(
        absl::StrFormat("run log %s: schema version is %d after migration, expected %d", path,
                        version, kSchemaVersion));
  }
  log->schema_version_ = version;

  std::string placeholders = "?";
  for (int i = 1; i < kColumnCount; ++i) placeholders += ", ?";
  const std::string insert_sql =
      absl::StrCat("INSERT INTO runs (", Columns(), ") VALUES (", placeholders, ")");
  const std::string get_sql = absl::StrCat("SELECT ", Columns(), " FROM runs WHERE id = ?");
  if (Status s = log->Prepare(insert_sql.c_str(), &log->insert_stmt_); !s.ok()) return s;
  if (sqlite3_bind_parameter_count(log->insert_stmt_) != kColumnCount) {
    return absl::InternalError("run log: INSERT parameter count does not match the columns");
  }
  if (Status s = log->Prepare(get_sql.c_str(), &log->get_stmt_); !s.ok()) return s;
  if (Status s = log->Prepare("SELECT count(*) FROM runs", &log->count_stmt_); !s.ok()) return s;
  return log;
}

int64_t RunLog::StoredRequestLimit(const RunRecord& record) {
  if (record.status_code == "UNAUTHENTICATED" || record.status_code == "PERMISSION_DENIED") {
    return 0;
  }
  if (record.status_code != "OK" && record.started_unix_ms == 0) return kMaxStoredRejectedBytes;
  return kMaxStoredRequestJsonBytes;
}

StatusOr<std::string> RunLog::Insert(RunRecord record) {
  if (record.id.size() > kMaxIdBytes) {
    return InvalidArgument("run id is %d bytes, at most %d allowed", record.id.size(), kMaxIdBytes);
  }
  if (std::isnan(record.solve_ms)) return InvalidArgument("solve_ms is NaN");
  record.request_json_bytes = static_cast<int64_t>(record.request_json.size());
  record.request_sha256 = Sha256Hex(record.request_json);
  // Only an excerpt is repaired and kept: a 1 MiB body rejected at the door costs a hash, no copy.
  const size_t limit = static_cast<size_t>(
      std::clamp<int64_t>(StoredRequestLimit(record), 0, kMaxStoredRequestJsonBytes));
  const std::string excerpt =
      ToValidUtf8(std::string_view(record.request_json).substr(0, limit + 3));
  const size_t keep = Utf8PrefixLength(excerpt, limit);
  record.request_json_truncated =
      excerpt.size() != record.request_json.size() || keep < excerpt.size();
  record.request_json = excerpt.substr(0, keep);
  // Text fields may carry request bytes (ids from a path, messages quoting input): valid UTF-8.
  for (std::string* text :
       {&record.method, &record.transport, &record.peer, &record.status_code,
        &record.status_message, &record.route_key, &record.convergence, &record.dataset_id,
        &record.dataset_sha256, &record.polar_id, &record.polar_sha256, &record.server_version}) {
    if (!IsValidUtf8(*text)) *text = ToValidUtf8(*text);
  }
  for (const OptionalColumn& o : kOptionalColumns) {
    if (o.text != nullptr && (record.*o.text).has_value() && !IsValidUtf8(*(record.*o.text))) {
      record.*o.text = ToValidUtf8(*(record.*o.text));
    }
  }

  std::lock_guard<std::mutex> lock(mutex_);
  if (record.id.empty()) record.id = NewId();
  StmtGuard guard(insert_stmt_);
  if (BindRecord(insert_stmt_, record) != SQLITE_OK) return Error("binding the insert");
  if (sqlite3_step(insert_stmt_) != SQLITE_DONE) {
    return Error(absl::StrCat("inserting run ", record.id));
  }
  return record.id;
}

StatusOr<RunRecord> RunLog::Get(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  StmtGuard guard(get_stmt_);
  if (BindText(get_stmt_, 1, id) != SQLITE_OK) return Error("binding the id");
  const int rc = sqlite3_step(get_stmt_);
  if (rc == SQLITE_ROW) return ReadRecord(get_stmt_);
  if (rc == SQLITE_DONE) {
    return absl::NotFoundError(absl::StrFormat("run %s not found in the run log", id));
  }
  return Error(absl::StrCat("reading run ", id));
}

StatusOr<RunPage> RunLog::List(const RunQuery& query) const {
  if (query.page_size < 1 || query.page_size > kMaxPageSize) {
    return InvalidArgument("page_size is %d, must be between 1 and %d", query.page_size,
                           kMaxPageSize);
  }
  if (query.received_from_unix_ms && query.received_to_unix_ms &&
      *query.received_from_unix_ms > *query.received_to_unix_ms) {
    return InvalidArgument("received_from_unix_ms (%d) is after received_to_unix_ms (%d)",
                           *query.received_from_unix_ms, *query.received_to_unix_ms);
  }
  const uint64_t fingerprint = FilterFingerprint(query);
  std::optional<Cursor> cursor;
  if (!query.page_token.empty()) {
    StatusOr<Cursor> decoded = DecodePageToken(query.page_token, fingerprint);
    if (!decoded.ok()) return decoded.status();
    cursor = *std::move(decoded);
  }
  unsigned mask = 0;
  if (query.received_from_unix_ms) mask |= kFilterFrom;
  if (query.received_to_unix_ms) mask |= kFilterTo;
  if (query.route_key) mask |= kFilterRoute;
  if (query.status_code) mask |= kFilterStatus;
  if (query.method) mask |= kFilterMethod;
  if (cursor) mask |= kFilterCursor;

  std::lock_guard<std::mutex> lock(mutex_);
  sqlite3_stmt*& stmt = list_stmts_[mask];
  if (stmt == nullptr) {
    if (Status s = Prepare(ListSql(mask).c_str(), &stmt); !s.ok()) {
      list_stmts_.erase(mask);
      return s;
    }
  }
  StmtGuard guard(stmt);
  int rc = SQLITE_OK;
  auto index = [stmt](const char* name) { return sqlite3_bind_parameter_index(stmt, name); };
  auto check = [&rc](int result) {
    if (rc == SQLITE_OK) rc = result;
  };
  if (query.received_from_unix_ms) {
    check(sqlite3_bind_int64(stmt, index(":from"), *query.received_from_unix_ms));
  }
  if (query.received_to_unix_ms) {
    check(sqlite3_bind_int64(stmt, index(":to"), *query.received_to_unix_ms));
  }
  if (query.route_key) check(BindText(stmt, index(":route"), *query.route_key));
  if (query.status_code) check(BindText(stmt, index(":status"), *query.status_code));
  if (query.method) check(BindText(stmt, index(":method"), *query.method));
  if (cursor) {
    check(sqlite3_bind_int64(stmt, index(":cursor_received"), cursor->received_unix_ms));
    check(BindText(stmt, index(":cursor_id"), cursor->id));
  }
  // One row more than the page tells whether another page follows.
  check(sqlite3_bind_int(stmt, index(":limit"), query.page_size + 1));
  if (rc != SQLITE_OK) return Error("binding the list query");

  RunPage page;
  page.runs.reserve(static_cast<size_t>(query.page_size));
  bool more = false;
  while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
    if (static_cast<int>(page.runs.size()) == query.page_size) {
      more = true;
      break;
    }
    page.runs.push_back(ReadRecord(stmt));
  }
  if (rc != SQLITE_ROW && rc != SQLITE_DONE) return Error("listing runs");
  if (more) {
    const RunRecord& last = page.runs.back();
    page.next_page_token = EncodePageToken(fingerprint, last.received_unix_ms, last.id);
  }
  return page;
}

StatusOr<int64_t> RunLog::Count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  StmtGuard guard(count_stmt_);
  if (sqlite3_step(count_stmt_) != SQLITE_ROW) return Error("counting runs");
  return static_cast<int64_t>(sqlite3_column_int64(count_stmt_, 0));
}

}  // namespace wxroute::server
