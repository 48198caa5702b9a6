// The study store's PostgreSQL backend: the same tables and columns as the SQLite one
// (study_store.cc), one connection serialised by its lock, the schema version in the
// schema_version table (docs/storage.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "store/pg_conn.h"
#include "store/study_store.h"

namespace wxroute::store::study_store_internal {
namespace {

// Version 1, the SQLite schema's columns. Ids sort bytewise (COLLATE "C") as in SQLite.
constexpr const char* kPgTo1 = R"sql(
CREATE TABLE studies (
  id              TEXT COLLATE "C" PRIMARY KEY NOT NULL,
  spec_json       TEXT NOT NULL,
  origin          TEXT NOT NULL,
  state           TEXT NOT NULL,
  error           TEXT NOT NULL DEFAULT '',
  servers         TEXT NOT NULL DEFAULT '',
  out_dir         TEXT NOT NULL DEFAULT '',
  created_unix_ms BIGINT NOT NULL,
  updated_unix_ms BIGINT NOT NULL
);
CREATE TABLE study_results (
  study_id     TEXT COLLATE "C" NOT NULL,
  departure    INTEGER NOT NULL,
  factor       INTEGER NOT NULL,
  grid         INTEGER NOT NULL,  -- -1: a failed sample without grids
  dn_nm        DOUBLE PRECISION NOT NULL,
  reachable    BOOLEAN NOT NULL,
  voyage_hours DOUBLE PRECISION,  -- NULL when not reachable
  arcs         BIGINT NOT NULL,
  solve_ms     DOUBLE PRECISION NOT NULL,
  stop         TEXT NOT NULL,
  error        TEXT NOT NULL,
  PRIMARY KEY (study_id, departure, factor, grid)
);
)sql";

// Version 2: the dataset versions a study solved on (StudyRow::dataset_version).
constexpr const char* kPgTo2 = R"sql(
ALTER TABLE studies ADD COLUMN dataset_version TEXT NOT NULL DEFAULT '';
)sql";

// Version 3: chunk leases (StudyStore::ClaimChunk); expiry in ms of the database's clock.
constexpr const char* kPgTo3 = R"sql(
CREATE TABLE study_leases (
  study_id        TEXT COLLATE "C" NOT NULL,
  chunk           INTEGER NOT NULL,
  first_departure INTEGER NOT NULL,
  end_departure   INTEGER NOT NULL,
  owner           TEXT NOT NULL DEFAULT '',
  expires_unix_ms BIGINT NOT NULL DEFAULT 0,
  done            BOOLEAN NOT NULL DEFAULT false,
  PRIMARY KEY (study_id, chunk)
);
)sql";

// Version 4: the ensemble member of each result (index into the spec's members; 0 for the rows
// of deterministic studies), in the primary key.
constexpr const char* kPgTo4 = R"sql(
ALTER TABLE study_results ADD COLUMN IF NOT EXISTS member INTEGER NOT NULL DEFAULT 0;
ALTER TABLE study_results DROP CONSTRAINT IF EXISTS study_results_pkey;
ALTER TABLE study_results ADD PRIMARY KEY (study_id, departure, member, factor, grid);
)sql";

// The database's clock in ms: every replica's leases are measured on one clock.
constexpr const char* kDbNowMs = "(extract(epoch from clock_timestamp()) * 1000)::bigint";

constexpr const char* kStudyColumns =
    "id, spec_json, origin, state, error, servers, out_dir, created_unix_ms, updated_unix_ms, "
    "dataset_version";
constexpr size_t kResultRowsPerStatement = 1000;  // 12 parameters each, well below 65535

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

PgParam Real(double v) {
  if (!std::isfinite(v)) return std::nullopt;
  return PgDouble(v);
}

double ColReal(const PgResult& r, int row, int column) {
  return r.IsNull(row, column) ? std::numeric_limits<double>::infinity() : r.Double(row, column);
}

// PostgreSQL text cannot hold NUL bytes; a study's text never needs them.
std::string NoNul(std::string text) {
  std::replace(text.begin(), text.end(), '\0', ' ');
  return text;
}

StudyRow RowFrom(const PgResult& r, int i) {
  StudyRow row;
  row.id = r.Text(i, 0);
  row.spec_json = r.Text(i, 1);
  row.origin = r.Text(i, 2);
  row.state = r.Text(i, 3);
  row.error = r.Text(i, 4);
  row.servers = r.Text(i, 5);
  row.out_dir = r.Text(i, 6);
  row.created_unix_ms = r.Int(i, 7);
  row.updated_unix_ms = r.Int(i, 8);
  row.dataset_version = r.Text(i, 9);
  return row;
}

Status NoStudy(const std::string& id) {
  return absl::NotFoundError(absl::StrFormat("there is no study with id %s", id));
}

class PgStudyStore final : public StudyStore {
 public:
  explicit PgStudyStore(std::unique_ptr<PgConnection> conn) : conn_(std::move(conn)) {}

  StatusOr<bool> CreateIfAbsent(const StudyRow& row) override {
    const int64_t now = NowMs();
    auto lock = conn_->Lock();
    auto r = conn_->Exec(
        "insert study " + row.id,
        absl::StrCat("INSERT INTO studies (", kStudyColumns,
                     ") VALUES ($1,$2,$3,$4,$5,$6,$7,$8,$9,$10) ON CONFLICT (id) DO NOTHING"),
        {NoNul(row.id), NoNul(row.spec_json), NoNul(row.origin),
         row.state.empty() ? "queued" : NoNul(row.state), NoNul(row.error), NoNul(row.servers),
         NoNul(row.out_dir), absl::StrCat(row.created_unix_ms ? row.created_unix_ms : now),
         absl::StrCat(now), NoNul(row.dataset_version)});
    if (!r.ok()) return r.status();
    return r->Affected() > 0;
  }

  StatusOr<StudyRow> Get(const std::string& id) const override {
    auto lock = conn_->Lock();
    auto r = conn_->Read("get study " + id,
                         absl::StrCat("SELECT ", kStudyColumns, " FROM studies WHERE id = $1"),
                         {NoNul(id)});
    if (!r.ok()) return r.status();
    if (r->rows() == 0) return NoStudy(id);
    return RowFrom(*r, 0);
  }

  StatusOr<std::vector<StudyRow>> List() const override {
    auto lock = conn_->Lock();
    auto r = conn_->Read(
        "list studies",
        absl::StrCat("SELECT ", kStudyColumns, " FROM studies ORDER BY created_unix_ms DESC, id"));
    if (!r.ok()) return r.status();
    std::vector<StudyRow> rows;
    for (int i = 0; i < r->rows(); ++i) rows.push_back(RowFrom(*r, i));
    return rows;
  }

  Status SetState(const std::string& id, const std::string& state,
                  const std::string& error) override {
    auto lock = conn_->Lock();
    auto r =
        conn_->Exec("update study " + id,
                    "UPDATE studies SET state = $1, error = $2, updated_unix_ms = $3 WHERE id = $4",
                    {NoNul(state), NoNul(error), absl::StrCat(NowMs()), NoNul(id)});
    if (!r.ok()) return r.status();
    if (r->Affected() == 0) return NoStudy(id);
    return absl::OkStatus();
  }

  Status SetClient(const std::string& id, const std::string& servers,
                   const std::string& out_dir) override {
    auto lock = conn_->Lock();
    return conn_
        ->Exec("update study " + id,
               "UPDATE studies SET servers = $1, out_dir = $2, updated_unix_ms = $3 WHERE id = $4",
               {NoNul(servers), NoNul(out_dir), absl::StrCat(NowMs()), NoNul(id)})
        .status();
  }

  Status SetOrigin(const std::string& id, const std::string& origin) override {
    auto lock = conn_->Lock();
    return conn_
        ->Exec("update study " + id,
               "UPDATE studies SET origin = $1, updated_unix_ms = $2 WHERE id = $3",
               {NoNul(origin), absl::StrCat(NowMs()), NoNul(id)})
        .status();
  }

  Status AddDatasetVersion(const std::string& id, const std::string& version) override {
    if (version.empty()) return absl::OkStatus();
    auto lock = conn_->Lock();
    auto r = conn_->Read("get study " + id, "SELECT dataset_version FROM studies WHERE id = $1",
                         {NoNul(id)});
    if (!r.ok()) return r.status();
    if (r->rows() == 0) return NoStudy(id);
    const std::string stored = r->Text(0, 0);
    const std::string merged = MergeDatasetVersions(stored, NoNul(version));
    if (merged == stored) return absl::OkStatus();
    return conn_
        ->Exec("update study " + id,
               "UPDATE studies SET dataset_version = $1, updated_unix_ms = $2 WHERE id = $3",
               {merged, absl::StrCat(NowMs()), NoNul(id)})
        .status();
  }

  StatusOr<int64_t> Put(const std::string& id, const std::vector<StudySample>& samples) override {
    // Every grid row as its 12 parameters.
    std::vector<std::vector<PgParam>> rows;
    for (const StudySample& s : samples) {
      const size_t n = std::max<size_t>(1, s.grids.size());
      for (size_t g = 0; g < n; ++g) {
        const bool has = g < s.grids.size();
        const StudyGridResult grid = has ? s.grids[g] : StudyGridResult{};
        rows.push_back({NoNul(id), absl::StrCat(s.departure), absl::StrCat(s.factor),
                        absl::StrCat(has ? int64_t(g) : -1), Real(grid.dn_nm),
                        grid.reachable ? "true" : "false",
                        grid.reachable ? Real(grid.voyage_hours) : std::nullopt,
                        absl::StrCat(grid.arcs), Real(grid.solve_ms), RefineStopName(s.stop),
                        NoNul(s.error), absl::StrCat(s.member)});
      }
    }
    auto lock = conn_->Lock();
    if (Status s = conn_->Begin("begin storing results of study " + id); !s.ok()) return s;
    int64_t added = 0;
    for (size_t first = 0; first < rows.size(); first += kResultRowsPerStatement) {
      const size_t last = std::min(rows.size(), first + kResultRowsPerStatement);
      std::string sql =
          "INSERT INTO study_results (study_id, departure, factor, grid, dn_nm, reachable, "
          "voyage_hours, arcs, solve_ms, stop, error, member) VALUES ";
      std::vector<PgParam> params;
      for (size_t r = first; r < last; ++r) {
        absl::StrAppend(&sql, r == first ? "(" : ", (");
        for (size_t c = 0; c < rows[r].size(); ++c) {
          absl::StrAppend(&sql, c == 0 ? "$" : ", $", params.size() + 1);
          params.push_back(rows[r][c]);
        }
        absl::StrAppend(&sql, ")");
      }
      absl::StrAppend(&sql, " ON CONFLICT DO NOTHING");
      auto r = conn_->Exec("insert results of study " + id, sql, params);
      if (!r.ok()) {
        conn_->Rollback();
        return r.status();
      }
      added += r->Affected();
    }
    // Strictly increasing, so that every change of the results has its own stamp.
    auto u = conn_->Exec(
        "stamp study " + id,
        "UPDATE studies SET updated_unix_ms = GREATEST($1, updated_unix_ms + 1) WHERE id = $2",
        {absl::StrCat(NowMs()), NoNul(id)});
    if (!u.ok()) {
      conn_->Rollback();
      return u.status();
    }
    if (Status s = conn_->Commit("commit results of study " + id); !s.ok()) return s;
    return added;
  }

  StatusOr<std::set<int32_t>> CompleteDepartures(const std::string& id,
                                                 int factors) const override {
    auto lock = conn_->Lock();
    auto r = conn_->Read("complete departures of study " + id,
                         "SELECT departure FROM (SELECT DISTINCT departure, member, factor FROM "
                         "study_results WHERE study_id = $1) AS samples GROUP BY departure "
                         "HAVING count(*) >= $2",
                         {NoNul(id), absl::StrCat(factors)});
    if (!r.ok()) return r.status();
    std::set<int32_t> out;
    for (int i = 0; i < r->rows(); ++i) out.insert(int32_t(r->Int(i, 0)));
    return out;
  }

  StatusOr<int64_t> CountSolves(const std::string& id, int64_t per_failed_sample) const override {
    auto lock = conn_->Lock();
    auto r = conn_->Read("count results of study " + id,
                         "SELECT coalesce(sum(CASE WHEN grid >= 0 THEN 1 ELSE $1::bigint END), 0) "
                         "FROM study_results WHERE study_id = $2",
                         {absl::StrCat(per_failed_sample), NoNul(id)});
    if (!r.ok()) return r.status();
    return r->Int(0, 0);
  }

  StatusOr<std::optional<StudyChunk>> ClaimChunk(const std::string& id, int32_t departures,
                                                 int32_t per_chunk, const std::string& owner,
                                                 int64_t lease_ms) override {
    if (departures < 1 || per_chunk < 1) {
      return absl::InvalidArgumentError("study chunks need at least one departure");
    }
    auto lock = conn_->Lock();
    // The chunks, made once by whichever replica claims first (a concurrent maker's rows
    // conflict and are skipped).
    auto made =
        conn_->Exec("make chunks of study " + id,
                    "INSERT INTO study_leases (study_id, chunk, first_departure, end_departure) "
                    "SELECT $1, c, c * $3::int, LEAST((c + 1) * $3::int, $2::int) "
                    "FROM generate_series(0, ($2::int + $3::int - 1) / $3::int - 1) AS c "
                    "WHERE NOT EXISTS (SELECT 1 FROM study_leases WHERE study_id = $1) "
                    "ON CONFLICT DO NOTHING",
                    {NoNul(id), absl::StrCat(departures), absl::StrCat(per_chunk)});
    if (!made.ok()) return made.status();
    auto r = conn_->Exec(
        "claim a chunk of study " + id,
        absl::StrCat("UPDATE study_leases SET owner = $2, expires_unix_ms = ", kDbNowMs,
                     " + $3::bigint WHERE (study_id, chunk) IN (SELECT study_id, chunk FROM "
                     "study_leases WHERE study_id = $1 AND NOT done AND expires_unix_ms < ",
                     kDbNowMs,
                     " ORDER BY chunk LIMIT 1 FOR UPDATE SKIP LOCKED) AND EXISTS (SELECT 1 FROM "
                     "studies WHERE id = $1 AND state = 'running') "
                     "RETURNING chunk, first_departure, end_departure"),
        {NoNul(id), NoNul(owner), absl::StrCat(lease_ms)});
    if (!r.ok()) return r.status();
    if (r->rows() == 0) return std::optional<StudyChunk>();
    return std::optional<StudyChunk>(
        StudyChunk{int32_t(r->Int(0, 0)), int32_t(r->Int(0, 1)), int32_t(r->Int(0, 2))});
  }

  StatusOr<bool> RenewChunk(const std::string& id, int32_t chunk, const std::string& owner,
                            int64_t lease_ms) override {
    auto lock = conn_->Lock();
    auto r = conn_->Exec(
        "renew the lease of study " + id,
        absl::StrCat("UPDATE study_leases SET expires_unix_ms = ", kDbNowMs,
                     " + $4::bigint WHERE study_id = $1 AND chunk = $2 AND owner = $3 AND NOT "
                     "done AND EXISTS (SELECT 1 FROM studies WHERE id = $1 AND state = "
                     "'running')"),
        {NoNul(id), absl::StrCat(chunk), NoNul(owner), absl::StrCat(lease_ms)});
    if (!r.ok()) return r.status();
    return r->Affected() > 0;
  }

  Status FinishChunk(const std::string& id, int32_t chunk, const std::string&) override {
    auto lock = conn_->Lock();
    return conn_
        ->Exec("finish a chunk of study " + id,
               "UPDATE study_leases SET done = true WHERE study_id = $1 AND chunk = $2",
               {NoNul(id), absl::StrCat(chunk)})
        .status();
  }

  Status ReleaseChunk(const std::string& id, int32_t chunk, const std::string& owner) override {
    auto lock = conn_->Lock();
    return conn_
        ->Exec("release a chunk of study " + id,
               "UPDATE study_leases SET expires_unix_ms = 0 WHERE study_id = $1 AND chunk = $2 "
               "AND owner = $3",
               {NoNul(id), absl::StrCat(chunk), NoNul(owner)})
        .status();
  }

  Status ReleaseAllLeases() override {
    auto lock = conn_->Lock();
    return conn_
        ->Exec("release the leases",
               "UPDATE study_leases SET expires_unix_ms = 0 WHERE NOT done AND expires_unix_ms > 0",
               {})
        .status();
  }

  StatusOr<bool> MarkDoneIfComplete(const std::string& id) override {
    auto lock = conn_->Lock();
    auto r = conn_->Exec(
        "finish study " + id,
        "UPDATE studies SET state = 'done', error = '', updated_unix_ms = GREATEST($2, "
        "updated_unix_ms + 1) WHERE id = $1 AND state = 'running' AND EXISTS (SELECT 1 FROM "
        "study_leases WHERE study_id = $1) AND NOT EXISTS (SELECT 1 FROM study_leases WHERE "
        "study_id = $1 AND NOT done)",
        {NoNul(id), absl::StrCat(NowMs())});
    if (!r.ok()) return r.status();
    if (r->Affected() > 0) return true;
    auto s = conn_->Read("get study " + id, "SELECT state FROM studies WHERE id = $1", {NoNul(id)});
    if (!s.ok()) return s.status();
    return s->rows() > 0 && s->Text(0, 0) == "done";
  }

  StatusOr<std::vector<std::string>> StudiesToTake() const override {
    auto lock = conn_->Lock();
    auto r = conn_->Read(
        "studies to take",
        absl::StrCat("SELECT s.id FROM studies s WHERE s.state = 'running' AND s.origin = "
                     "'server' AND (EXISTS (SELECT 1 FROM study_leases l WHERE l.study_id = s.id "
                     "AND NOT l.done AND l.expires_unix_ms < ",
                     kDbNowMs,
                     ") OR NOT EXISTS (SELECT 1 FROM study_leases l WHERE l.study_id = s.id AND "
                     "NOT l.done)) ORDER BY s.created_unix_ms, s.id"));
    if (!r.ok()) return r.status();
    std::vector<std::string> ids;
    for (int i = 0; i < r->rows(); ++i) ids.push_back(r->Text(i, 0));
    return ids;
  }

  const char* backend() const override { return "postgresql"; }

 protected:
  StatusOr<std::vector<StudySample>> LoadWhere(const std::string& id, int32_t begin,
                                               int32_t end) const override {
    auto lock = conn_->Lock();
    auto r = conn_->Read(
        "load results of study " + id,
        "SELECT departure, factor, grid, dn_nm, reachable, voyage_hours, arcs, solve_ms, stop, "
        "error, member FROM study_results WHERE study_id = $1 AND departure >= $2 AND departure "
        "< $3 ORDER BY departure, member, factor, grid",
        {NoNul(id), absl::StrCat(begin), absl::StrCat(end)});
    if (!r.ok()) return r.status();
    std::vector<StudySample> out;
    for (int i = 0; i < r->rows(); ++i) {
      const int32_t d = int32_t(r->Int(i, 0)), f = int32_t(r->Int(i, 1)),
                    m = int32_t(r->Int(i, 10));
      if (out.empty() || out.back().departure != d || out.back().factor != f ||
          out.back().member != m) {
        StudySample s;
        s.departure = d;
        s.factor = f;
        s.member = m;
        s.stop = StopFromName(r->Text(i, 8));
        s.error = r->Text(i, 9);
        out.push_back(std::move(s));
      }
      if (r->Int(i, 2) < 0) continue;
      StudyGridResult g;
      g.dn_nm = ColReal(*r, i, 3);
      g.reachable = r->Text(i, 4) == "t";
      g.voyage_hours = g.reachable ? ColReal(*r, i, 5) : std::numeric_limits<double>::infinity();
      g.arcs = r->Int(i, 6);
      g.solve_ms = ColReal(*r, i, 7);
      out.back().grids.push_back(g);
    }
    return out;
  }

 private:
  std::unique_ptr<PgConnection> conn_;
};

}  // namespace

StatusOr<std::unique_ptr<StudyStore>> OpenPostgres(const std::string& url,
                                                   const std::string& redacted,
                                                   const std::string& password) {
  auto conn = PgConnection::Connect(url, password, absl::StrCat("study store ", redacted));
  if (!conn.ok()) return conn.status();
  StatusOr<int> version =
      (*conn)->Migrate("study_store", {kPgTo1, kPgTo2, kPgTo3, kPgTo4}, "studies");
  if (!version.ok()) return version.status();
  return std::unique_ptr<StudyStore>(new PgStudyStore(*std::move(conn)));
}

}  // namespace wxroute::store::study_store_internal
