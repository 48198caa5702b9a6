#include "store/pg_conn.h"

#include <libpq-fe.h>
#include <poll.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace wxroute::store {
namespace {

// One advisory lock key for every wxroute migration (run log and study store alike).
constexpr int64_t kMigrationLockKey = 0x7778726f75746531;  // "wxroute1"

absl::StatusCode CodeForSqlState(const std::string& state) {
  if (state == "23505") return absl::StatusCode::kAlreadyExists;
  if (state == "40001" || state == "40P01") return absl::StatusCode::kAborted;
  if (state == "53100") return absl::StatusCode::kResourceExhausted;
  // connection exceptions, too many connections, shutdown / crash / cannot connect now
  if (absl::StartsWith(state, "08") || absl::StartsWith(state, "53") ||
      absl::StartsWith(state, "57P")) {
    return absl::StatusCode::kUnavailable;
  }
  if (state == "42501" || absl::StartsWith(state, "28")) {
    return absl::StatusCode::kPermissionDenied;
  }
  return absl::StatusCode::kInternal;
}

std::string Trimmed(const char* message) {
  std::string s = message != nullptr ? message : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::string PgDouble(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "Infinity" : "-Infinity";
  return absl::StrFormat("%.17g", value);
}

// ---- PgResult -------------------------------------------------------------------------------

PgResult::PgResult(pg_result* result) : result_(result) {}
PgResult::~PgResult() { PQclear(result_); }
PgResult::PgResult(PgResult&& other) noexcept : result_(other.result_) { other.result_ = nullptr; }
int PgResult::rows() const { return PQntuples(result_); }
bool PgResult::IsNull(int row, int column) const { return PQgetisnull(result_, row, column) != 0; }
std::string PgResult::Text(int row, int column) const {
  return std::string(PQgetvalue(result_, row, column),
                     static_cast<size_t>(PQgetlength(result_, row, column)));
}
int64_t PgResult::Int(int row, int column) const {
  int64_t v = 0;
  if (!absl::SimpleAtoi(PQgetvalue(result_, row, column), &v)) return 0;
  return v;
}
double PgResult::Double(int row, int column) const {
  const char* text = PQgetvalue(result_, row, column);
  if (std::strcmp(text, "Infinity") == 0) return HUGE_VAL;
  if (std::strcmp(text, "-Infinity") == 0) return -HUGE_VAL;
  if (std::strcmp(text, "NaN") == 0) return std::nan("");
  return std::strtod(text, nullptr);
}
int64_t PgResult::Affected() const {
  int64_t v = 0;
  if (!absl::SimpleAtoi(PQcmdTuples(result_), &v)) return 0;
  return v;
}

// ---- PgConnection ---------------------------------------------------------------------------

StatusOr<std::unique_ptr<PgConnection>> PgConnection::Connect(const std::string& url,
                                                              const std::string& password,
                                                              std::string label) {
  // Keywords before dbname are defaults the URL may override; those after it override the URL.
  std::vector<const char*> keys = {"connect_timeout", "application_name", "dbname",
                                   "client_encoding"};
  std::vector<const char*> values = {"5", "wxroute-server", url.c_str(), "UTF8"};
  if (!password.empty()) {
    keys.push_back("password");
    values.push_back(password.c_str());
  }
  keys.push_back(nullptr);
  values.push_back(nullptr);
  pg_conn* conn = PQconnectdbParams(keys.data(), values.data(), 1);
  if (conn == nullptr) return absl::ResourceExhaustedError(label + ": out of memory");
  if (PQstatus(conn) != CONNECTION_OK) {
    const std::string message = Trimmed(PQerrorMessage(conn));
    PQfinish(conn);
    const bool auth = absl::StrContains(message, "password") ||
                      absl::StrContains(message, "authentication") ||
                      absl::StrContains(message, "does not exist");
    return Status(auth ? absl::StatusCode::kFailedPrecondition : absl::StatusCode::kUnavailable,
                  absl::StrCat(label, ": cannot connect: ", message));
  }
  // Notices (e.g. "relation already exists, skipping") are not errors: keep them out of stderr.
  PQsetNoticeProcessor(
      conn, [](void*, const char*) {}, nullptr);
  return std::unique_ptr<PgConnection>(new PgConnection(conn, std::move(label)));
}

PgConnection::~PgConnection() { PQfinish(conn_); }

Status PgConnection::EnsureConnected() {
  if (PQstatus(conn_) == CONNECTION_OK && !in_transaction_) {
    // An idle connection the server closed (a restart, an administrator) looks fine until
    // used: anything readable while idle is its farewell, or EOF. Look before sending.
    pollfd p{PQsocket(conn_), POLLIN, 0};
    if (p.fd >= 0 && poll(&p, 1, 0) > 0) {
      if (PQconsumeInput(conn_) == 0 || PQstatus(conn_) != CONNECTION_OK) {
        spdlog::warn("{}: the database closed the connection; reconnecting", label_);
      }
      while (PGnotify* n = PQnotifies(conn_)) PQfreemem(n);
    }
  }
  if (PQstatus(conn_) == CONNECTION_OK) return absl::OkStatus();
  // Never reconnect inside a transaction: what follows would run outside it.
  if (in_transaction_) {
    return absl::UnavailableError(
        absl::StrCat(label_, ": the connection was lost during a transaction (rolled back)"));
  }
  PQreset(conn_);
  if (PQstatus(conn_) != CONNECTION_OK) {
    return absl::UnavailableError(
        absl::StrCat(label_, ": the database is unreachable: ", Trimmed(PQerrorMessage(conn_))));
  }
  ++reconnects_;
  spdlog::info("{}: reconnected to the database", label_);
  return absl::OkStatus();
}

Status PgConnection::ResultStatus(const std::string& what, pg_result* result) {
  const ExecStatusType st = result != nullptr ? PQresultStatus(result) : PGRES_FATAL_ERROR;
  if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return absl::OkStatus();
  const char* state = result != nullptr ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  const std::string message = Trimmed(result != nullptr && *PQresultErrorMessage(result) != '\0'
                                          ? PQresultErrorMessage(result)
                                          : PQerrorMessage(conn_));
  absl::StatusCode code = state != nullptr ? CodeForSqlState(state) : absl::StatusCode::kInternal;
  if (PQstatus(conn_) != CONNECTION_OK) code = absl::StatusCode::kUnavailable;
  return Status(code, absl::StrFormat("%s: %s: %s%s", label_, what, message,
                                      state != nullptr ? absl::StrCat(" (SQLSTATE ", state, ")")
                                                       : std::string()));
}

StatusOr<PgResult> PgConnection::Read(const std::string& what, const std::string& sql,
                                      const std::vector<PgParam>& params) {
  {
    StatusOr<PgResult> result = Exec(what, sql, params);
    if (result.ok() || result.status().code() != absl::StatusCode::kUnavailable ||
        in_transaction_ || PQstatus(conn_) == CONNECTION_OK) {
      return result;
    }
  }
  return Exec(what, sql, params);  // once more, on a new connection
}

StatusOr<PgResult> PgConnection::Exec(const std::string& what, const std::string& sql,
                                      const std::vector<PgParam>& params) {
  if (Status s = EnsureConnected(); !s.ok()) return s;
  std::vector<const char*> values;
  std::vector<int> lengths;
  values.reserve(params.size());
  lengths.reserve(params.size());
  for (const PgParam& p : params) {
    values.push_back(p.has_value() ? p->c_str() : nullptr);
    lengths.push_back(p.has_value() ? static_cast<int>(p->size()) : 0);
  }
  pg_result* result = PQexecParams(conn_, sql.c_str(), static_cast<int>(params.size()), nullptr,
                                   values.data(), lengths.data(), nullptr, 0);
  if (Status s = ResultStatus(what, result); !s.ok()) {
    PQclear(result);
    return s;
  }
  return PgResult(result);
}

Status PgConnection::Script(const std::string& what, const std::string& sql) {
  if (Status s = EnsureConnected(); !s.ok()) return s;
  pg_result* result = PQexec(conn_, sql.c_str());
  Status s = ResultStatus(what, result);
  PQclear(result);
  return s;
}

StatusOr<int> PgConnection::Migrate(const std::string& component,
                                    const std::vector<const char*>& steps,
                                    const std::string& marker_table) {
  auto lock = Lock();
  const int target = static_cast<int>(steps.size());
  auto body = [&]() -> StatusOr<int> {
    if (auto r = Exec("locking the schema", "SELECT pg_advisory_xact_lock($1)",
                      {absl::StrCat(kMigrationLockKey)});
        !r.ok()) {
      return r.status();
    }
    if (Status s = Script("creating schema_version",
                          "CREATE TABLE IF NOT EXISTS schema_version (component TEXT PRIMARY KEY, "
                          "version INTEGER NOT NULL, migrated_at TIMESTAMPTZ NOT NULL DEFAULT "
                          "now())");
        !s.ok()) {
      return s;
    }
    auto row = Exec("reading the schema version",
                    "SELECT version, to_regclass($2) IS NOT NULL FROM (SELECT 1) AS one LEFT "
                    "JOIN schema_version ON component = $1",
                    {component, marker_table});
    if (!row.ok()) return row.status();
    const bool recorded = !row->IsNull(0, 0);
    const int version = recorded ? static_cast<int>(row->Int(0, 0)) : 0;
    if (!recorded && row->Text(0, 1) == "t") {
      return absl::FailedPreconditionError(absl::StrFormat(
          "%s: the database has a table %s but no %s schema version: not a wxroute %s; "
          "refusing to modify it",
          label_, marker_table, component, component));
    }
    if (version > target) {
      return absl::FailedPreconditionError(absl::StrFormat(
          "%s: schema version %d of %s is newer than version %d that this wxroute-server knows; "
          "refusing to use it (upgrade the server)",
          label_, version, component, target));
    }
    for (int v = version; v < target; ++v) {
      if (Status s =
              Script(absl::StrFormat("migrating %s from version %d to %d", component, v, v + 1),
                     steps[static_cast<size_t>(v)]);
          !s.ok()) {
        return s;
      }
    }
    if (version < target) {
      auto up = Exec("recording the schema version",
                     "INSERT INTO schema_version (component, version) VALUES ($1, $2) ON CONFLICT "
                     "(component) DO UPDATE SET version = EXCLUDED.version, migrated_at = now()",
                     {component, absl::StrCat(target)});
      if (!up.ok()) return up.status();
      if (version == 0) {
        spdlog::info("{}: created (schema version {})", label_, target);
      } else {
        spdlog::info("{}: migrated schema version {} -> {}", label_, version, target);
      }
    }
    return target;
  };
  if (Status s = Begin("starting the schema migration"); !s.ok()) return s;
  StatusOr<int> result = body();
  if (result.ok()) {
    if (Status s = Commit("committing the schema migration"); !s.ok()) return s;
  } else {
    Rollback();
  }
  return result;
}

Status PgConnection::Begin(const std::string& what) {
  Status s = Script(what, "BEGIN");
  in_transaction_ = s.ok();
  return s;
}

Status PgConnection::Commit(const std::string& what) {
  Status s = Script(what, "COMMIT");
  in_transaction_ = false;
  return s;
}

void PgConnection::Rollback() {
  if (PQstatus(conn_) == CONNECTION_OK) {
    pg_result* result = PQexec(conn_, "ROLLBACK");
    PQclear(result);
  }
  in_transaction_ = false;
}

}  // namespace wxroute::store
