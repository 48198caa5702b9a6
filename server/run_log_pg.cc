// The run log's PostgreSQL backend: one connection for the group-commit writer and one for
// readers, text parameters, the schema version in the schema_version table (docs/storage.md).
#include <spdlog/spdlog.h>

#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/run_log.h"
#include "server/run_log_columns.h"
#include "store/pg_conn.h"

namespace wxroute::server::run_log_internal {
namespace {

using store::PgConnection;
using store::PgDouble;
using store::PgParam;
using store::PgResult;

// ---- Schema ---------------------------------------------------------------------------------
//
// The same versions and columns as the SQLite schema (run_log_sqlite.cc): kPgMigrations[v]
// takes version v to v + 1; PgConnection::Migrate runs the missing steps in one transaction
// under an advisory lock and records the version. Steps are never edited once released. The id
// sorts bytewise (COLLATE "C") like SQLite's, so the newest-first order and the page cursor
// agree with it.

constexpr const char* kPgTo1 = R"sql(
CREATE TABLE runs (
  id               TEXT COLLATE "C" PRIMARY KEY NOT NULL,
  method           TEXT NOT NULL,
  received_unix_ms BIGINT NOT NULL,
  started_unix_ms  BIGINT NOT NULL,
  finished_unix_ms BIGINT NOT NULL,
  peer             TEXT NOT NULL,
  request_json     TEXT NOT NULL,
  status_code      TEXT NOT NULL,
  status_message   TEXT NOT NULL,
  route_key        TEXT NOT NULL,
  voyage_hours     DOUBLE PRECISION,
  gci_fine         DOUBLE PRECISION,
  convergence      TEXT NOT NULL,
  grids            INTEGER NOT NULL,
  arcs             BIGINT NOT NULL,
  solve_ms         DOUBLE PRECISION NOT NULL,
  dataset_id       TEXT NOT NULL,
  dataset_sha256   TEXT NOT NULL,
  polar_id         TEXT NOT NULL,
  polar_sha256     TEXT NOT NULL,
  server_version   TEXT NOT NULL
);
CREATE INDEX runs_by_received ON runs (received_unix_ms DESC, id DESC);
)sql";

constexpr const char* kPgTo2 = R"sql(
ALTER TABLE runs ADD COLUMN transport TEXT NOT NULL DEFAULT '',
                 ADD COLUMN half_width_hours DOUBLE PRECISION,
                 ADD COLUMN request_json_truncated BOOLEAN NOT NULL DEFAULT false,
                 ADD COLUMN request_json_bytes BIGINT NOT NULL DEFAULT 0;
CREATE INDEX runs_by_route ON runs (route_key, received_unix_ms DESC, id DESC);
CREATE INDEX runs_by_status ON runs (status_code, received_unix_ms DESC, id DESC);
CREATE INDEX runs_by_method ON runs (method, received_unix_ms DESC, id DESC);
)sql";

constexpr const char* kPgTo3 = R"sql(
ALTER TABLE runs ADD COLUMN request_sha256 TEXT NOT NULL DEFAULT '';
)sql";

constexpr const char* kPgTo4 = R"sql(
ALTER TABLE runs ADD COLUMN lattice TEXT, ADD COLUMN arc_model TEXT, ADD COLUMN estimator TEXT,
                 ADD COLUMN ladder_grids BIGINT;
)sql";

constexpr const char* kPgTo5 = R"sql(
ALTER TABLE runs ADD COLUMN arc_weather TEXT;
)sql";

// 5 -> 6: the dataset version a run solved on (a refreshed forecast alias names one run).
constexpr const char* kPgTo6 = R"sql(
ALTER TABLE runs ADD COLUMN dataset_version TEXT;
)sql";

const std::vector<const char*>& PgMigrations() {
  static const std::vector<const char*> steps = {kPgTo1, kPgTo2, kPgTo3, kPgTo4, kPgTo5, kPgTo6};
  return steps;
}

PgParam ToParam(const Value& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto* n = std::get_if<int64_t>(&v)) return absl::StrCat(*n);
  if (const auto* d = std::get_if<double>(&v)) return PgDouble(*d);
  return std::nullopt;
}

RunRecord ReadRecord(const PgResult& result, int row) {
  RunRecord r;
  int i = 0;
  for (const Column& c : Columns()) {
    const int column = i++;
    if (result.IsNull(row, column)) continue;
    switch (c.type) {
      case ColumnType::kText:
        c.set(r, result.Text(row, column));
        break;
      case ColumnType::kInteger:
        c.set(r, result.Int(row, column));
        break;
      case ColumnType::kBool:
        c.set(r, int64_t{result.Text(row, column) == "t" ? 1 : 0});
        break;
      case ColumnType::kReal:
        c.set(r, result.Double(row, column));
        break;
    }
  }
  return r;
}

class PgRunLog final : public RunLog {
 public:
  // Batches written at once, each on a connection of its own: the server flushes concurrent
  // commits together, so more rows share a sync than with one writer.
  static constexpr size_t kWriters = 4;

  PgRunLog(std::string redacted, std::vector<std::unique_ptr<PgConnection>> writers,
           std::unique_ptr<PgConnection> reader)
      : RunLog(std::move(redacted), false, static_cast<int>(writers.size())),
        writers_(std::move(writers)),
        reader_(std::move(reader)) {}
  ~PgRunLog() override { StopWriters(); }  // before the connections they use close

  static StatusOr<std::unique_ptr<RunLog>> Open(const std::string& url, const std::string& redacted,
                                                const std::string& password);
  StatusOr<RunRecord> Get(const std::string& id) const override;
  StatusOr<int64_t> Count() const override;
  const char* backend() const override { return "postgresql"; }

 protected:
  std::vector<Status> WriteBatch(int slot, const std::vector<const RunRecord*>& rows) override;
  StatusOr<std::vector<RunRecord>> ListRows(const RunQuery& query,
                                            const std::optional<ListCursor>& cursor,
                                            int limit) const override;

 private:
  std::vector<std::unique_ptr<PgConnection>> writers_;  // one per writer slot
  std::unique_ptr<PgConnection> reader_;
};

StatusOr<std::unique_ptr<RunLog>> PgRunLog::Open(const std::string& url,
                                                 const std::string& redacted,
                                                 const std::string& password) {
  const std::string label = absl::StrCat("run log ", redacted);
  auto writer = PgConnection::Connect(url, password, label);
  if (!writer.ok()) return writer.status();
  StatusOr<int> version = (*writer)->Migrate("run_log", PgMigrations(), "runs");
  if (!version.ok()) return version.status();
  if (*version != kSchemaVersion) {
    return absl::InternalError(absl::StrFormat("%s: schema version %d after migration, expected %d",
                                               label, *version, kSchemaVersion));
  }
  std::vector<std::unique_ptr<PgConnection>> writers;
  writers.push_back(*std::move(writer));
  while (writers.size() < kWriters) {
    auto more = PgConnection::Connect(url, password, label);
    if (!more.ok()) return more.status();
    writers.push_back(*std::move(more));
  }
  auto reader = PgConnection::Connect(url, password, label);
  if (!reader.ok()) return reader.status();
  auto log = std::make_unique<PgRunLog>(redacted, std::move(writers), *std::move(reader));
  log->schema_version_ = *version;
  return std::unique_ptr<RunLog>(std::move(log));
}

std::vector<Status> PgRunLog::WriteBatch(int slot, const std::vector<const RunRecord*>& rows) {
  PgConnection* writer = writers_[static_cast<size_t>(slot)].get();
  // One multi-row INSERT is one transaction and one WAL flush. ON CONFLICT DO NOTHING keeps a
  // taken id from failing the others; RETURNING tells which rows went in.
  const size_t columns = Columns().size();
  std::string sql = absl::StrCat("INSERT INTO runs (", ColumnList(), ") VALUES ");
  std::vector<PgParam> params;
  params.reserve(rows.size() * columns);
  for (size_t r = 0; r < rows.size(); ++r) {
    absl::StrAppend(&sql, r == 0 ? "(" : ", (");
    for (size_t c = 0; c < columns; ++c) {
      absl::StrAppend(&sql, c == 0 ? "$" : ", $", params.size() + 1);
      params.push_back(ToParam(Columns()[c].get(*rows[r])));
    }
    absl::StrAppend(&sql, ")");
  }
  absl::StrAppend(&sql, " ON CONFLICT (id) DO NOTHING RETURNING id");
  auto lock = writer->Lock();
  StatusOr<PgResult> result =
      writer->Exec(rows.size() == 1 ? absl::StrCat("inserting run ", rows[0]->id)
                                    : absl::StrFormat("inserting %d runs", rows.size()),
                   sql, params);
  if (!result.ok()) return std::vector<Status>(rows.size(), result.status());
  std::multiset<std::string> inserted;
  for (int i = 0; i < result->rows(); ++i) inserted.insert(result->Text(i, 0));
  std::vector<Status> statuses;
  statuses.reserve(rows.size());
  for (const RunRecord* row : rows) {
    auto it = inserted.find(row->id);
    if (it != inserted.end()) {
      inserted.erase(it);
      statuses.push_back(absl::OkStatus());
    } else {
      statuses.push_back(absl::AlreadyExistsError(
          absl::StrFormat("%s: inserting run %s: the id is taken (unique constraint runs_pkey)",
                          writer->label(), row->id)));
    }
  }
  return statuses;
}

StatusOr<RunRecord> PgRunLog::Get(const std::string& id) const {
  auto lock = reader_->Lock();
  StatusOr<PgResult> result =
      reader_->Read(absl::StrCat("reading run ", id),
                    absl::StrCat("SELECT ", ColumnList(), " FROM runs WHERE id = $1"), {id});
  if (!result.ok()) return result.status();
  if (result->rows() == 0) {
    return absl::NotFoundError(absl::StrFormat("run %s not found in the run log", id));
  }
  return ReadRecord(*result, 0);
}

StatusOr<std::vector<RunRecord>> PgRunLog::ListRows(const RunQuery& query,
                                                    const std::optional<ListCursor>& cursor,
                                                    int limit) const {
  std::string sql = absl::StrCat("SELECT ", ColumnList(), " FROM runs WHERE true");
  std::vector<PgParam> params;
  auto add = [&](const char* clause, std::string value) {
    params.push_back(std::move(value));
    absl::StrAppend(&sql, absl::StrFormat(clause, params.size()));
  };
  if (query.received_from_unix_ms) {
    add(" AND received_unix_ms >= $%d", absl::StrCat(*query.received_from_unix_ms));
  }
  if (query.received_to_unix_ms) {
    add(" AND received_unix_ms <= $%d", absl::StrCat(*query.received_to_unix_ms));
  }
  if (query.route_key) add(" AND route_key = $%d", *query.route_key);
  if (query.status_code) add(" AND status_code = $%d", *query.status_code);
  if (query.method) add(" AND method = $%d", *query.method);
  if (cursor) {
    add(" AND (received_unix_ms, id) < ($%d", absl::StrCat(cursor->received_unix_ms));
    add(", $%d)", cursor->id);
  }
  absl::StrAppend(&sql, " ORDER BY received_unix_ms DESC, id DESC");
  add(" LIMIT $%d", absl::StrCat(limit));
  auto lock = reader_->Lock();
  StatusOr<PgResult> result = reader_->Read("listing runs", sql, params);
  if (!result.ok()) return result.status();
  std::vector<RunRecord> rows;
  rows.reserve(static_cast<size_t>(result->rows()));
  for (int i = 0; i < result->rows(); ++i) rows.push_back(ReadRecord(*result, i));
  return rows;
}

StatusOr<int64_t> PgRunLog::Count() const {
  auto lock = reader_->Lock();
  StatusOr<PgResult> result = reader_->Read("counting runs", "SELECT count(*) FROM runs");
  if (!result.ok()) return result.status();
  return result->Int(0, 0);
}

}  // namespace

StatusOr<std::unique_ptr<RunLog>> OpenPostgres(const std::string& url, const std::string& redacted,
                                               const std::string& password) {
  return PgRunLog::Open(url, redacted, password);
}

}  // namespace wxroute::server::run_log_internal
