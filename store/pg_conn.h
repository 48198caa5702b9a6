// A PostgreSQL connection through libpq for the stores (run log, study store): text parameters
// ($1..$n, never spliced), SQLSTATEs mapped to status codes, reconnection after a lost
// connection, and versioned migrations under an advisory lock (docs/storage.md).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"

struct pg_conn;
struct pg_result;

namespace wxroute::store {

// A result set; every value arrives as text.
class PgResult {
 public:
  explicit PgResult(pg_result* result);
  ~PgResult();
  PgResult(PgResult&& other) noexcept;
  PgResult& operator=(PgResult&&) = delete;
  PgResult(const PgResult&) = delete;

  int rows() const;
  bool IsNull(int row, int column) const;
  std::string Text(int row, int column) const;
  int64_t Int(int row, int column) const;  // 0 for NULL
  double Double(int row, int column) const;
  int64_t Affected() const;  // rows inserted / updated / deleted by the statement

 private:
  pg_result* result_;
};

using PgParam = std::optional<std::string>;  // nullopt = NULL

class PgConnection {
 public:
  // Connects (blocking; connect_timeout 5 s unless the URL sets one). `password`, when not empty,
  // overrides any in the URL; libpq also reads PGPASSWORD. `label` ("run log URL", URL without its
  // password) starts every error message. Unavailable when the server cannot be reached.
  static StatusOr<std::unique_ptr<PgConnection>> Connect(const std::string& url,
                                                         const std::string& password,
                                                         std::string label);
  ~PgConnection();
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;

  // Callers hold this lock around Exec calls (and around a whole transaction).
  std::unique_lock<std::mutex> Lock() { return std::unique_lock<std::mutex>(mu_); }

  // Runs one statement. When the connection was lost it reconnects first (outside a
  // transaction). Errors: Unavailable when the database cannot be reached or the connection
  // broke (the statement's outcome is then unknown), AlreadyExists for a unique violation,
  // ResourceExhausted for a full disk, Aborted for a serialisation failure or deadlock,
  // Internal otherwise; each message names `what` and carries the server's message.
  StatusOr<PgResult> Exec(const std::string& what, const std::string& sql,
                          const std::vector<PgParam>& params = {});
  // Exec for a statement that only reads: when the connection turns out lost, it runs once
  // more on a new one.
  StatusOr<PgResult> Read(const std::string& what, const std::string& sql,
                          const std::vector<PgParam>& params = {});
  // Several statements without parameters (a migration step).
  Status Script(const std::string& what, const std::string& sql);
  // A transaction: no reconnection happens between Begin and Commit / Rollback (a lost
  // connection fails the statements that follow; the server rolls the transaction back).
  Status Begin(const std::string& what);
  Status Commit(const std::string& what);
  void Rollback();

  // Brings `component`'s schema to version steps.size() by running steps[v] (v -> v + 1) in one
  // transaction under pg_advisory_xact_lock, so servers starting together migrate once. The
  // version is a row of the schema_version table. FailedPrecondition for a newer version than
  // steps.size(), or when `marker_table` exists but no version is recorded (not ours). Returns
  // the version.
  StatusOr<int> Migrate(const std::string& component, const std::vector<const char*>& steps,
                        const std::string& marker_table);

  const std::string& label() const { return label_; }
  // Times the connection was re-established after being lost.
  int64_t reconnects() const { return reconnects_; }

 private:
  PgConnection(pg_conn* conn, std::string label) : conn_(conn), label_(std::move(label)) {}
  Status EnsureConnected();
  Status ResultStatus(const std::string& what, pg_result* result);

  std::mutex mu_;
  pg_conn* conn_;
  std::string label_;
  int64_t reconnects_ = 0;
  bool in_transaction_ = false;
};

// A double as PostgreSQL float8 text that reads back bit for bit (Infinity, -Infinity, NaN).
std::string PgDouble(double value);

}  // namespace wxroute::store
