// The run log's SQLite backend: one file, WAL with synchronous=FULL, one connection serialised by
// a mutex, the schema version in PRAGMA user_version.
#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <iterator>
#include <map>
#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/run_log.h"
#include "server/run_log_columns.h"

namespace wxroute::server::run_log_internal {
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

std::string ColumnText(sqlite3_stmt* stmt, int column) {
  const unsigned char* text = sqlite3_column_text(stmt, column);
  if (text == nullptr) return std::string();
  return std::string(reinterpret_cast<const char*>(text),
                     static_cast<size_t>(sqlite3_column_bytes(stmt, column)));
}

RunRecord ReadRecord(sqlite3_stmt* stmt) {
  RunRecord r;
  int i = 0;
  for (const Column& c : Columns()) {
    const int column = i++;
    if (sqlite3_column_type(stmt, column) == SQLITE_NULL) continue;
    switch (c.type) {
      case ColumnType::kText:
        c.set(r, ColumnText(stmt, column));
        break;
      case ColumnType::kInteger:
      case ColumnType::kBool:
        c.set(r, int64_t{sqlite3_column_int64(stmt, column)});
        break;
      case ColumnType::kReal:
        c.set(r, sqlite3_column_double(stmt, column));
        break;
    }
  }
  return r;
}

// Binds every column of `r` in Columns() order; returns the first failing SQLite code. Text is
// bound without copying: `values` must outlive the step.
int BindRecord(sqlite3_stmt* stmt, const RunRecord& r, std::vector<Value>* values) {
  int rc = SQLITE_OK;
  values->clear();
  for (const Column& c : Columns()) values->push_back(c.get(r));
  for (size_t i = 0; i < values->size() && rc == SQLITE_OK; ++i) {
    const int index = static_cast<int>(i) + 1;
    const Value& v = (*values)[i];
    if (const auto* s = std::get_if<std::string>(&v)) {
      rc = BindText(stmt, index, *s);
    } else if (const auto* n = std::get_if<int64_t>(&v)) {
      rc = sqlite3_bind_int64(stmt, index, *n);
    } else if (const auto* d = std::get_if<double>(&v)) {
      rc = sqlite3_bind_double(stmt, index, *d);
    } else {
      rc = sqlite3_bind_null(stmt, index);
    }
  }
  return rc;
}

// The List statement for a filter mask: fixed clauses with named parameters, never values.
std::string ListSql(unsigned mask) {
  std::string sql = absl::StrCat("SELECT ", ColumnList(), " FROM runs WHERE 1");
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

class SqliteRunLog final : public RunLog {
 public:
  SqliteRunLog(std::string path, sqlite3* db) : RunLog(std::move(path), true), db_(db) {}
  ~SqliteRunLog() override;

  static StatusOr<std::unique_ptr<RunLog>> Open(const std::string& path);
  StatusOr<RunRecord> Get(const std::string& id) const override;
  StatusOr<int64_t> Count() const override;
  const char* backend() const override { return "sqlite"; }

 protected:
  std::vector<Status> WriteBatch(int slot, const std::vector<const RunRecord*>& rows) override;
  StatusOr<std::vector<RunRecord>> ListRows(const RunQuery& query,
                                            const std::optional<ListCursor>& cursor,
                                            int limit) const override;

 private:
  Status Prepare(const char* sql, sqlite3_stmt** stmt) const;
  Status Error(const std::string& what) const;  // needs mutex_ held (reads sqlite3_errmsg)
  // Open's phases, before the log is shared: run `sql`; read the schema version without
  // writing anything (a refused file is left untouched); refuse a newer version, or a version
  // 0 file that is not empty (never take over somebody else's SQLite database); set WAL and
  // synchronous=FULL; migrate from `version` to kSchemaVersion; prepare the statements.
  Status Exec(const char* sql, const std::string& what);
  Status ReadVersion(int* version);
  Status CheckUsable(int version);
  Status SetDurability();
  Status Migrate(int version);
  Status PrepareStatements();

  mutable std::mutex mutex_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_stmt_ = nullptr;
  sqlite3_stmt* get_stmt_ = nullptr;
  sqlite3_stmt* count_stmt_ = nullptr;
  mutable std::map<unsigned, sqlite3_stmt*> list_stmts_;  // by filter mask
};

SqliteRunLog::~SqliteRunLog() {
  StopWriters();  // before the statements they use are finalised
  sqlite3_finalize(insert_stmt_);
  sqlite3_finalize(get_stmt_);
  sqlite3_finalize(count_stmt_);
  for (auto& [mask, stmt] : list_stmts_) sqlite3_finalize(stmt);
  sqlite3_close_v2(db_);
}

Status SqliteRunLog::Error(const std::string& what) const {
  return SqliteStatus(sqlite3_extended_errcode(db_), path(), what, sqlite3_errmsg(db_));
}

Status SqliteRunLog::Prepare(const char* sql, sqlite3_stmt** stmt) const {
  if (sqlite3_prepare_v2(db_, sql, -1, stmt, nullptr) != SQLITE_OK) {
    return Error(absl::StrCat("preparing \"", sql, "\""));
  }
  return absl::OkStatus();
}

// A run-log path that SQLite may create: not a folder, in a folder that exists.
Status CheckRunLogPath(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) return absl::InvalidArgumentError("run log path is empty");
  if (path == ":memory:") return absl::OkStatus();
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
  return absl::OkStatus();
}

Status SqliteRunLog::Exec(const char* sql, const std::string& what) {
  if (sqlite3_exec(db_, sql, nullptr, nullptr, nullptr) != SQLITE_OK) return Error(what);
  return absl::OkStatus();
}

Status SqliteRunLog::ReadVersion(int* version) {
  sqlite3_stmt* stmt = nullptr;
  if (Status s = Prepare("PRAGMA user_version", &stmt); !s.ok()) return s;
  const int rc = sqlite3_step(stmt);
  if (rc == SQLITE_ROW) *version = sqlite3_column_int(stmt, 0);
  Status status = rc == SQLITE_ROW ? absl::OkStatus() : Error("reading user_version");
  sqlite3_finalize(stmt);
  return status;
}

Status SqliteRunLog::CheckUsable(int version) {
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "run log %s has schema version %d, newer than version %d that this wxroute-server "
        "knows; refusing to open it (upgrade the server or use another file)",
        path(), version, kSchemaVersion));
  }
  if (version != 0) return absl::OkStatus();
  sqlite3_stmt* stmt = nullptr;
  if (Status s = Prepare("SELECT count(*) FROM sqlite_schema", &stmt); !s.ok()) return s;
  const int rc = sqlite3_step(stmt);
  const int64_t objects = rc == SQLITE_ROW ? sqlite3_column_int64(stmt, 0) : -1;
  Status status = rc == SQLITE_ROW ? absl::OkStatus() : Error("reading the schema");
  sqlite3_finalize(stmt);
  if (status.ok() && objects > 0) {
    status = absl::FailedPreconditionError(absl::StrFormat(
        "%s is a SQLite database with %d schema objects but no schema version: not a wxroute "
        "run log; refusing to modify it",
        path(), objects));
  }
  return status;
}

// WAL + synchronous=FULL: every commit fsyncs the WAL before Insert returns.
Status SqliteRunLog::SetDurability() {
  sqlite3_stmt* stmt = nullptr;
  if (Status s = Prepare("PRAGMA journal_mode = WAL", &stmt); !s.ok()) return s;
  const int rc = sqlite3_step(stmt);
  const std::string mode = rc == SQLITE_ROW ? ColumnText(stmt, 0) : std::string();
  Status status = rc == SQLITE_ROW ? absl::OkStatus() : Error("setting journal_mode=WAL");
  sqlite3_finalize(stmt);
  if (!status.ok()) return status;
  if (mode != "wal") {
    // Still durable with synchronous=FULL (rollback journal); only readers block writers.
    spdlog::warn("run log {}: journal_mode is '{}', WAL unavailable here", path(), mode);
  }
  return Exec("PRAGMA synchronous = FULL", "setting synchronous=FULL");
}

Status SqliteRunLog::Migrate(int version) {
  if (version < kSchemaVersion) {
    // IMMEDIATE takes the write lock up front; re-read the version under it in case another
    // process migrated the file in the meantime.
    if (Status s = Exec("BEGIN IMMEDIATE", "starting the schema migration"); !s.ok()) return s;
    Status status = ReadVersion(&version);
    if (status.ok()) status = CheckUsable(version);
    const int from_version = version;
    for (; status.ok() && version < kSchemaVersion; ++version) {
      status = Exec(kMigrations[version], absl::StrFormat("migrating the schema from version %d "
                                                          "to %d",
                                                          version, version + 1));
    }
    if (status.ok()) status = Exec("COMMIT", "committing the schema migration");
    if (!status.ok()) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
      return status;
    }
    if (from_version == 0) {
      spdlog::info("run log {}: created (schema version {})", path(), version);
    } else if (from_version != version) {
      spdlog::info("run log {}: migrated schema version {} -> {}", path(), from_version, version);
    }
  }
  if (Status s = ReadVersion(&version); !s.ok()) return s;
  if (version != kSchemaVersion) {
    return absl::InternalError(
        absl::StrFormat("run log %s: schema version is %d after migration, expected %d", path(),
                        version, kSchemaVersion));
  }
  schema_version_ = version;
  return absl::OkStatus();
}

Status SqliteRunLog::PrepareStatements() {
  std::string placeholders = "?";
  for (int i = 1; i < static_cast<int>(Columns().size()); ++i) placeholders += ", ?";
  const std::string insert_sql =
      absl::StrCat("INSERT INTO runs (", ColumnList(), ") VALUES (", placeholders, ")");
  const std::string get_sql = absl::StrCat("SELECT ", ColumnList(), " FROM runs WHERE id = ?");
  if (Status s = Prepare(insert_sql.c_str(), &insert_stmt_); !s.ok()) return s;
  if (sqlite3_bind_parameter_count(insert_stmt_) != static_cast<int>(Columns().size())) {
    return absl::InternalError("run log: INSERT parameter count does not match the columns");
  }
  if (Status s = Prepare(get_sql.c_str(), &get_stmt_); !s.ok()) return s;
  return Prepare("SELECT count(*) FROM runs", &count_stmt_);
}

StatusOr<std::unique_ptr<RunLog>> SqliteRunLog::Open(const std::string& path) {
  if (Status s = CheckRunLogPath(path); !s.ok()) return s;
  sqlite3* db = nullptr;
  const int open_rc = sqlite3_open_v2(
      path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (open_rc != SQLITE_OK) {
    Status status = SqliteStatus(open_rc, path, "cannot open",
                                 db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(open_rc));
    sqlite3_close_v2(db);
    return status;
  }
  std::unique_ptr<SqliteRunLog> log(new SqliteRunLog(path, db));
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, kBusyTimeoutMs);
  int version = 0;
  if (Status s = log->ReadVersion(&version); !s.ok()) return s;
  if (Status s = log->CheckUsable(version); !s.ok()) return s;
  if (Status s = log->SetDurability(); !s.ok()) return s;
  if (Status s = log->Migrate(version); !s.ok()) return s;
  if (Status s = log->PrepareStatements(); !s.ok()) return s;
  return std::unique_ptr<RunLog>(std::move(log));
}

std::vector<Status> SqliteRunLog::WriteBatch(int /*slot*/,
                                             const std::vector<const RunRecord*>& rows) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto fail_all = [&rows](const Status& s) { return std::vector<Status>(rows.size(), s); };
  if (sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
    return fail_all(Error("starting the insert transaction"));
  }
  std::vector<Status> statuses;
  statuses.reserve(rows.size());
  std::vector<Value> values;
  for (const RunRecord* record : rows) {
    StmtGuard guard(insert_stmt_);
    if (BindRecord(insert_stmt_, *record, &values) != SQLITE_OK) {
      statuses.push_back(Error("binding the insert"));
      continue;
    }
    if (sqlite3_step(insert_stmt_) == SQLITE_DONE) {
      statuses.push_back(absl::OkStatus());
      continue;
    }
    Status s = Error(absl::StrCat("inserting run ", record->id));
    // A taken id fails that row only (SQLite undoes just the statement); anything else fails
    // the transaction.
    if (s.code() != absl::StatusCode::kAlreadyExists) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
      return fail_all(s);
    }
    statuses.push_back(std::move(s));
  }
  if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    Status s = Error("committing the inserts");
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return fail_all(s);
  }
  return statuses;
}

StatusOr<RunRecord> SqliteRunLog::Get(const std::string& id) const {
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

StatusOr<std::vector<RunRecord>> SqliteRunLog::ListRows(const RunQuery& query,
                                                        const std::optional<ListCursor>& cursor,
                                                        int limit) const {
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
  check(sqlite3_bind_int(stmt, index(":limit"), limit));
  if (rc != SQLITE_OK) return Error("binding the list query");

  std::vector<RunRecord> rows;
  while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) rows.push_back(ReadRecord(stmt));
  if (rc != SQLITE_DONE) return Error("listing runs");
  return rows;
}

StatusOr<int64_t> SqliteRunLog::Count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  StmtGuard guard(count_stmt_);
  if (sqlite3_step(count_stmt_) != SQLITE_ROW) return Error("counting runs");
  return static_cast<int64_t>(sqlite3_column_int64(count_stmt_, 0));
}

}  // namespace

StatusOr<std::unique_ptr<RunLog>> OpenSqlite(const std::string& path) {
  return SqliteRunLog::Open(path);
}

}  // namespace wxroute::server::run_log_internal
