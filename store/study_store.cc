#include "store/study_store.h"

#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <thread>
#include <variant>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "store/store_url.h"

namespace wxroute::store {
namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE studies (
  id              TEXT PRIMARY KEY NOT NULL,
  spec_json       TEXT NOT NULL,
  origin          TEXT NOT NULL,
  state           TEXT NOT NULL,
  error           TEXT NOT NULL DEFAULT '',
  servers         TEXT NOT NULL DEFAULT '',
  out_dir         TEXT NOT NULL DEFAULT '',
  created_unix_ms INTEGER NOT NULL,
  updated_unix_ms INTEGER NOT NULL,
  dataset_version TEXT NOT NULL DEFAULT ''
);
CREATE TABLE study_results (
  study_id     TEXT NOT NULL,
  departure    INTEGER NOT NULL,
  member       INTEGER NOT NULL DEFAULT 0,  -- index into the spec's members (0: deterministic)
  factor       INTEGER NOT NULL,
  grid         INTEGER NOT NULL,  -- -1: a failed sample without grids
  dn_nm        REAL NOT NULL,
  reachable    INTEGER NOT NULL,
  voyage_hours REAL,              -- NULL when not reachable
  arcs         INTEGER NOT NULL,
  solve_ms     REAL NOT NULL,
  stop         TEXT NOT NULL,
  error        TEXT NOT NULL,
  PRIMARY KEY (study_id, departure, member, factor, grid)
) WITHOUT ROWID;
CREATE TABLE study_leases (
  study_id        TEXT NOT NULL,
  chunk           INTEGER NOT NULL,
  first_departure INTEGER NOT NULL,
  end_departure   INTEGER NOT NULL,
  owner           TEXT NOT NULL DEFAULT '',
  expires_unix_ms INTEGER NOT NULL DEFAULT 0,
  done            INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY (study_id, chunk)
) WITHOUT ROWID;
PRAGMA user_version = 4;
)sql";

// Schema 1 to 2: the dataset versions a study solved on.
constexpr const char* kSqliteTo2 = R"sql(
ALTER TABLE studies ADD COLUMN dataset_version TEXT NOT NULL DEFAULT '';
PRAGMA user_version = 2;
)sql";

// Schema 2 to 3: chunk leases (one process on a SQLite file: they only matter for a restart).
constexpr const char* kSqliteTo3 = R"sql(
CREATE TABLE study_leases (
  study_id        TEXT NOT NULL,
  chunk           INTEGER NOT NULL,
  first_departure INTEGER NOT NULL,
  end_departure   INTEGER NOT NULL,
  owner           TEXT NOT NULL DEFAULT '',
  expires_unix_ms INTEGER NOT NULL DEFAULT 0,
  done            INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY (study_id, chunk)
) WITHOUT ROWID;
PRAGMA user_version = 3;
)sql";

// Schema 3 to 4: the ensemble member of each result, in the primary key (a WITHOUT ROWID table's
// key cannot be altered: the table is rebuilt, every stored row kept as member 0).
constexpr const char* kSqliteTo4 = R"sql(
CREATE TABLE study_results_4 (
  study_id     TEXT NOT NULL,
  departure    INTEGER NOT NULL,
  member       INTEGER NOT NULL DEFAULT 0,
  factor       INTEGER NOT NULL,
  grid         INTEGER NOT NULL,
  dn_nm        REAL NOT NULL,
  reachable    INTEGER NOT NULL,
  voyage_hours REAL,
  arcs         INTEGER NOT NULL,
  solve_ms     REAL NOT NULL,
  stop         TEXT NOT NULL,
  error        TEXT NOT NULL,
  PRIMARY KEY (study_id, departure, member, factor, grid)
) WITHOUT ROWID;
INSERT INTO study_results_4 (study_id, departure, member, factor, grid, dn_nm, reachable,
  voyage_hours, arcs, solve_ms, stop, error)
  SELECT study_id, departure, 0, factor, grid, dn_nm, reachable, voyage_hours, arcs, solve_ms,
    stop, error FROM study_results;
DROP TABLE study_results;
ALTER TABLE study_results_4 RENAME TO study_results;
PRAGMA user_version = 4;
)sql";

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Status SqlError(sqlite3* db, const std::string& what) {
  return absl::InternalError(absl::StrFormat("study store: %s: %s", what, sqlite3_errmsg(db)));
}

// A prepared statement, finalized at scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK) s_ = nullptr;
  }
  ~Stmt() { sqlite3_finalize(s_); }
  bool ok() const { return s_ != nullptr; }
  sqlite3_stmt* get() { return s_; }
  void Text(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.data(), int(v.size()), SQLITE_TRANSIENT);
  }
  void Int(int i, int64_t v) { sqlite3_bind_int64(s_, i, v); }
  void Real(int i, double v) {
    if (std::isfinite(v)) {
      sqlite3_bind_double(s_, i, v);
    } else {
      sqlite3_bind_null(s_, i);
    }
  }
  int Step() { return sqlite3_step(s_); }
  std::string ColText(int i) {
    const unsigned char* t = sqlite3_column_text(s_, i);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  int64_t ColInt(int i) { return sqlite3_column_int64(s_, i); }
  double ColReal(int i) {
    return sqlite3_column_type(s_, i) == SQLITE_NULL ? std::numeric_limits<double>::infinity()
                                                     : sqlite3_column_double(s_, i);
  }
  void Reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

StudyRow RowFrom(Stmt& q) {
  StudyRow r;
  r.id = q.ColText(0);
  r.spec_json = q.ColText(1);
  r.origin = q.ColText(2);
  r.state = q.ColText(3);
  r.error = q.ColText(4);
  r.servers = q.ColText(5);
  r.out_dir = q.ColText(6);
  r.created_unix_ms = q.ColInt(7);
  r.updated_unix_ms = q.ColInt(8);
  r.dataset_version = q.ColText(9);
  return r;
}

constexpr const char* kStudyColumns =
    "id, spec_json, origin, state, error, servers, out_dir, created_unix_ms, updated_unix_ms, "
    "dataset_version";

using study_store_internal::StopFromName;

class SqliteStudyStore final : public StudyStore {
 public:
  explicit SqliteStudyStore(sqlite3* db) : db_(db) {}
  ~SqliteStudyStore() override { sqlite3_close(db_); }
  static StatusOr<std::unique_ptr<StudyStore>> Open(const std::string& path);

  StatusOr<bool> CreateIfAbsent(const StudyRow& row) override;
  StatusOr<StudyRow> Get(const std::string& id) const override;
  StatusOr<std::vector<StudyRow>> List() const override;
  Status SetState(const std::string& id, const std::string& state,
                  const std::string& error) override;
  Status SetClient(const std::string& id, const std::string& servers,
                   const std::string& out_dir) override;
  Status SetOrigin(const std::string& id, const std::string& origin) override;
  Status AddDatasetVersion(const std::string& id, const std::string& version) override;
  StatusOr<int64_t> Put(const std::string& id, const std::vector<StudySample>& samples) override;
  StatusOr<std::set<int32_t>> CompleteDepartures(const std::string& id, int factors) const override;
  StatusOr<int64_t> CountSolves(const std::string& id, int64_t per_failed_sample) const override;
  StatusOr<std::optional<StudyChunk>> ClaimChunk(const std::string& id, int32_t departures,
                                                 int32_t per_chunk, const std::string& owner,
                                                 int64_t lease_ms) override;
  StatusOr<bool> RenewChunk(const std::string& id, int32_t chunk, const std::string& owner,
                            int64_t lease_ms) override;
  Status FinishChunk(const std::string& id, int32_t chunk, const std::string& owner) override;
  Status ReleaseChunk(const std::string& id, int32_t chunk, const std::string& owner) override;
  Status ReleaseAllLeases() override;
  StatusOr<bool> MarkDoneIfComplete(const std::string& id) override;
  StatusOr<std::vector<std::string>> StudiesToTake() const override;
  const char* backend() const override { return "sqlite"; }

 protected:
  StatusOr<std::vector<StudySample>> LoadWhere(const std::string& id, int32_t begin,
                                               int32_t end) const override;

 private:
  // One statement with text and integer parameters (std::string or int64_t), run to the end;
  // the rows it changed, or -1 on error. Called with mu_ held.
  int64_t Run(const char* sql, const std::vector<std::variant<std::string, int64_t>>& params);

  mutable std::mutex mu_;
  sqlite3* db_;
};

}  // namespace

namespace study_store_internal {

RefineStop StopFromName(const std::string& name) {
  for (RefineStop s : {RefineStop::kNone, RefineStop::kTargetMet, RefineStop::kArcBudget,
                       RefineStop::kMaxRefinements, RefineStop::kNoRoute, RefineStop::kError}) {
    if (name == RefineStopName(s)) return s;
  }
  return RefineStop::kNone;
}

StatusOr<std::unique_ptr<StudyStore>> OpenSqlite(const std::string& path) {
  return SqliteStudyStore::Open(path);
}

std::string MergeDatasetVersions(const std::string& stored, const std::string& version) {
  if (version.empty()) return stored;
  if (stored.empty()) return version;
  for (absl::string_view v : absl::StrSplit(stored, ',')) {
    if (v == version) return stored;
  }
  return absl::StrCat(stored, ",", version);
}

}  // namespace study_store_internal

StatusOr<std::unique_ptr<StudyStore>> StudyStore::Open(const std::string& location,
                                                       const std::string& password) {
  if (location.empty()) return absl::InvalidArgumentError("study store: the path is empty");
  StatusOr<StoreLocation> where = ParseStoreLocation(location);
  if (!where.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("study store: ", where.status().message()));
  }
  if (where->kind == StoreLocation::Kind::kPostgres) {
    return study_store_internal::OpenPostgres(where->target, where->redacted, password);
  }
  return study_store_internal::OpenSqlite(where->target);
}

StatusOr<std::vector<StudySample>> StudyStore::Load(const std::string& id) const {
  return LoadWhere(id, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max());
}

StatusOr<std::vector<StudySample>> StudyStore::Load(const std::string& id, int32_t begin,
                                                    int32_t end) const {
  return LoadWhere(id, begin, end);
}

namespace {

// A path the study store can be created at: not empty, not a folder, in a folder that exists.
Status CheckStorePath(const std::string& path) {
  if (path.empty()) return absl::InvalidArgumentError("study store: the path is empty");
  const std::filesystem::path p(path);
  std::error_code ec;
  if (std::filesystem::is_directory(p, ec)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("study store: %s is a directory; give a file path", path));
  }
  const auto parent = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(parent, ec)) {
    return absl::NotFoundError(
        absl::StrFormat("study store: the folder %s does not exist", parent.string()));
  }
  return absl::OkStatus();
}

// WAL with full syncs. Switching a new file to WAL takes an exclusive lock, refused at once (no
// busy wait) while another connection opens the same file: try again for up to 5 s.
Status SetWalMode(sqlite3* db, const std::string& path) {
  int rc = SQLITE_BUSY;
  for (int attempt = 0; attempt < 250; ++attempt) {
    rc = sqlite3_exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;", nullptr, nullptr,
                      nullptr);
    if (rc != SQLITE_BUSY && rc != SQLITE_LOCKED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) return SqlError(db, "set WAL mode on " + path);
  if (rc != SQLITE_OK) {
    return absl::FailedPreconditionError(
        absl::StrFormat("study store: %s is not a SQLite database (%s)", path, sqlite3_errmsg(db)));
  }
  return absl::OkStatus();
}

// One number from a query; the statement is finalized before the next one (a statement left
// open keeps a read transaction, and a write lock is then refused without waiting).
bool ReadInt(sqlite3* db, const char* sql, int64_t* out) {
  Stmt q(db, sql);
  if (!q.ok() || q.Step() != SQLITE_ROW) return false;
  *out = q.ColInt(0);
  return true;
}

Status NewerSchema(const std::string& path, int64_t version) {
  return absl::FailedPreconditionError(
      absl::StrFormat("study store: %s has schema version %d, newer than this program's %d", path,
                      version, StudyStore::kSchemaVersion));
}

// Creates the schema under the write lock, looking again once it is held: another process (a
// second CLI, a reader) may have created it since.
Status CreateSchema(sqlite3* db, const std::string& path) {
  if (sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
    return SqlError(db, "lock " + path + " to create the schema");
  }
  auto rollback = [db] { sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr); };
  int64_t version = 0, tables = 0;
  if (!ReadInt(db, "PRAGMA user_version", &version) ||
      !ReadInt(db, "SELECT count(*) FROM sqlite_master WHERE type = 'table'", &tables)) {
    Status s = SqlError(db, "inspect " + path);
    rollback();
    return s;
  }
  if (version == 0) {
    if (tables != 0) {
      rollback();
      return absl::FailedPreconditionError(absl::StrFormat(
          "study store: %s holds other tables and is not a study store; give another file", path));
    }
    char* err = nullptr;
    if (sqlite3_exec(db, kSchema, nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string msg = err ? err : "";
      sqlite3_free(err);
      rollback();
      return absl::InternalError("study store: create the schema: " + msg);
    }
  }
  if (sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    Status s = SqlError(db, "create the schema");
    rollback();
    return s;
  }
  if (version > StudyStore::kSchemaVersion) return NewerSchema(path, version);
  return absl::OkStatus();
}

// One upgrade step, `from` to `from + 1`, under the write lock, looking again once it is held
// (another process may have run it since).
Status UpgradeStep(sqlite3* db, const std::string& path, int64_t from, const char* sql) {
  if (sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
    return SqlError(db, "lock " + path + " to upgrade the schema");
  }
  char* err = nullptr;
  int64_t version = 0;
  if (ReadInt(db, "PRAGMA user_version", &version) && version == from &&
      sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "";
    sqlite3_free(err);
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    return absl::InternalError(
        absl::StrFormat("study store: upgrade the schema to version %d: %s", from + 1, msg));
  }
  if (sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    Status s = SqlError(db, "upgrade the schema");
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    return s;
  }
  return absl::OkStatus();
}

// The schema at this program's version: created in a new file, upgraded step by step in an
// older one, refused when newer; then the three tables checked.
Status MigrateSchema(sqlite3* db, const std::string& path) {
  int64_t version = 0;
  if (!ReadInt(db, "PRAGMA user_version", &version)) {
    return SqlError(db, "read the schema version");
  }
  if (version > StudyStore::kSchemaVersion) return NewerSchema(path, version);
  if (version == 0) {
    if (Status s = CreateSchema(db, path); !s.ok()) return s;
  }
  const std::pair<int64_t, const char*> steps[] = {
      {1, kSqliteTo2}, {2, kSqliteTo3}, {3, kSqliteTo4}};
  for (const auto& [from, sql] : steps) {
    if (!ReadInt(db, "PRAGMA user_version", &version)) {
      return SqlError(db, "read the schema version");
    }
    if (version != from) continue;
    if (Status s = UpgradeStep(db, path, from, sql); !s.ok()) return s;
  }
  int64_t known = 0;
  if (!ReadInt(db,
               "SELECT count(*) FROM sqlite_master WHERE name IN ('studies','study_results',"
               "'study_leases')",
               &known) ||
      known != 3) {
    return absl::FailedPreconditionError(
        absl::StrFormat("study store: %s is not a study store", path));
  }
  return absl::OkStatus();
}

}  // namespace

StatusOr<std::unique_ptr<StudyStore>> SqliteStudyStore::Open(const std::string& path) {
  if (Status s = CheckStorePath(path); !s.ok()) return s;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    Status s = SqlError(db, "open " + path);
    sqlite3_close(db);
    return s;
  }
  std::unique_ptr<StudyStore> store(new SqliteStudyStore(db));
  sqlite3_busy_timeout(db, 5000);
  if (Status s = SetWalMode(db, path); !s.ok()) return s;
  if (Status s = MigrateSchema(db, path); !s.ok()) return s;
  return store;
}

StatusOr<bool> SqliteStudyStore::CreateIfAbsent(const StudyRow& row) {
  std::lock_guard lock(mu_);
  Stmt q(db_, absl::StrFormat("INSERT OR IGNORE INTO studies (%s) VALUES (?,?,?,?,?,?,?,?,?,?)",
                              kStudyColumns)
                  .c_str());
  if (!q.ok()) return SqlError(db_, "prepare insert");
  const int64_t now = NowMs();
  q.Text(1, row.id);
  q.Text(2, row.spec_json);
  q.Text(3, row.origin);
  q.Text(4, row.state.empty() ? "queued" : row.state);
  q.Text(5, row.error);
  q.Text(6, row.servers);
  q.Text(7, row.out_dir);
  q.Int(8, row.created_unix_ms ? row.created_unix_ms : now);
  q.Int(9, now);
  q.Text(10, row.dataset_version);
  if (q.Step() != SQLITE_DONE) return SqlError(db_, "insert study " + row.id);
  return sqlite3_changes(db_) > 0;
}

StatusOr<StudyRow> SqliteStudyStore::Get(const std::string& id) const {
  std::lock_guard lock(mu_);
  Stmt q(db_, absl::StrFormat("SELECT %s FROM studies WHERE id = ?", kStudyColumns).c_str());
  if (!q.ok()) return SqlError(db_, "prepare get");
  q.Text(1, id);
  const int rc = q.Step();
  if (rc == SQLITE_ROW) return RowFrom(q);
  if (rc == SQLITE_DONE) {
    return absl::NotFoundError(absl::StrFormat("there is no study with id %s", id));
  }
  return SqlError(db_, "get study " + id);
}

StatusOr<std::vector<StudyRow>> SqliteStudyStore::List() const {
  std::lock_guard lock(mu_);
  Stmt q(db_,
         absl::StrFormat("SELECT %s FROM studies ORDER BY created_unix_ms DESC, id", kStudyColumns)
             .c_str());
  if (!q.ok()) return SqlError(db_, "prepare list");
  std::vector<StudyRow> rows;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) rows.push_back(RowFrom(q));
  if (rc != SQLITE_DONE) return SqlError(db_, "list studies");
  return rows;
}

Status SqliteStudyStore::SetState(const std::string& id, const std::string& state,
                                  const std::string& error) {
  std::lock_guard lock(mu_);
  Stmt q(db_, "UPDATE studies SET state = ?, error = ?, updated_unix_ms = ? WHERE id = ?");
  if (!q.ok()) return SqlError(db_, "prepare update");
  q.Text(1, state);
  q.Text(2, error);
  q.Int(3, NowMs());
  q.Text(4, id);
  if (q.Step() != SQLITE_DONE) return SqlError(db_, "update study " + id);
  if (sqlite3_changes(db_) == 0) {
    return absl::NotFoundError(absl::StrFormat("there is no study with id %s", id));
  }
  return absl::OkStatus();
}

Status SqliteStudyStore::SetClient(const std::string& id, const std::string& servers,
                                   const std::string& out_dir) {
  std::lock_guard lock(mu_);
  Stmt q(db_, "UPDATE studies SET servers = ?, out_dir = ?, updated_unix_ms = ? WHERE id = ?");
  if (!q.ok()) return SqlError(db_, "prepare update");
  q.Text(1, servers);
  q.Text(2, out_dir);
  q.Int(3, NowMs());
  q.Text(4, id);
  if (q.Step() != SQLITE_DONE) return SqlError(db_, "update study " + id);
  return absl::OkStatus();
}

Status SqliteStudyStore::SetOrigin(const std::string& id, const std::string& origin) {
  std::lock_guard lock(mu_);
  Stmt q(db_, "UPDATE studies SET origin = ?, updated_unix_ms = ? WHERE id = ?");
  if (!q.ok()) return SqlError(db_, "prepare update");
  q.Text(1, origin);
  q.Int(2, NowMs());
  q.Text(3, id);
  if (q.Step() != SQLITE_DONE) return SqlError(db_, "update study " + id);
  return absl::OkStatus();
}

Status SqliteStudyStore::AddDatasetVersion(const std::string& id, const std::string& version) {
  if (version.empty()) return absl::OkStatus();
  std::lock_guard lock(mu_);
  std::string stored;
  {
    Stmt q(db_, "SELECT dataset_version FROM studies WHERE id = ?");
    if (!q.ok()) return SqlError(db_, "prepare get");
    q.Text(1, id);
    const int rc = q.Step();
    if (rc == SQLITE_DONE) {
      return absl::NotFoundError(absl::StrFormat("there is no study with id %s", id));
    }
    if (rc != SQLITE_ROW) return SqlError(db_, "get study " + id);
    stored = q.ColText(0);
  }
  const std::string merged = study_store_internal::MergeDatasetVersions(stored, version);
  if (merged == stored) return absl::OkStatus();
  Stmt q(db_, "UPDATE studies SET dataset_version = ?, updated_unix_ms = ? WHERE id = ?");
  if (!q.ok()) return SqlError(db_, "prepare update");
  q.Text(1, merged);
  q.Int(2, NowMs());
  q.Text(3, id);
  if (q.Step() != SQLITE_DONE) return SqlError(db_, "update study " + id);
  return absl::OkStatus();
}

StatusOr<int64_t> SqliteStudyStore::Put(const std::string& id,
                                        const std::vector<StudySample>& samples) {
  std::lock_guard lock(mu_);
  if (sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
    return SqlError(db_, "begin");
  }
  Stmt q(db_,
         "INSERT OR IGNORE INTO study_results (study_id, departure, factor, grid, dn_nm, "
         "reachable, voyage_hours, arcs, solve_ms, stop, error, member) VALUES "
         "(?,?,?,?,?,?,?,?,?,?,?,?)");
  if (!q.ok()) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return SqlError(db_, "prepare insert");
  }
  int64_t added = 0;
  for (const StudySample& s : samples) {
    const size_t rows = std::max<size_t>(1, s.grids.size());
    for (size_t g = 0; g < rows; ++g) {
      const bool has = g < s.grids.size();
      const StudyGridResult grid = has ? s.grids[g] : StudyGridResult{};
      q.Reset();
      q.Text(1, id);
      q.Int(2, s.departure);
      q.Int(3, s.factor);
      q.Int(4, has ? int64_t(g) : -1);
      q.Real(5, grid.dn_nm);
      q.Int(6, grid.reachable ? 1 : 0);
      q.Real(7, grid.reachable ? grid.voyage_hours : std::numeric_limits<double>::infinity());
      q.Int(8, grid.arcs);
      q.Real(9, grid.solve_ms);
      q.Text(10, RefineStopName(s.stop));
      q.Text(11, s.error);
      q.Int(12, s.member);
      if (q.Step() != SQLITE_DONE) {
        Status st = SqlError(db_, "insert results of study " + id);
        sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
        return st;
      }
      added += sqlite3_changes(db_);
    }
  }
  // Strictly increasing, so that every change of the results has its own stamp.
  Stmt u(db_, "UPDATE studies SET updated_unix_ms = max(?, updated_unix_ms + 1) WHERE id = ?");
  if (u.ok()) {
    u.Int(1, NowMs());
    u.Text(2, id);
    u.Step();
  }
  if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    Status st = SqlError(db_, "commit");
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return st;
  }
  return added;
}

StatusOr<std::vector<StudySample>> SqliteStudyStore::LoadWhere(const std::string& id, int32_t begin,
                                                               int32_t end) const {
  std::lock_guard lock(mu_);
  Stmt q(db_,
         "SELECT departure, factor, grid, dn_nm, reachable, voyage_hours, arcs, solve_ms, stop, "
         "error, member FROM study_results WHERE study_id = ? AND departure >= ? AND departure "
         "< ? ORDER BY departure, member, factor, grid");
  if (!q.ok()) return SqlError(db_, "prepare load");
  q.Text(1, id);
  q.Int(2, begin);
  q.Int(3, end);
  std::vector<StudySample> out;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
    const int32_t d = int32_t(q.ColInt(0)), f = int32_t(q.ColInt(1)), m = int32_t(q.ColInt(10));
    if (out.empty() || out.back().departure != d || out.back().factor != f ||
        out.back().member != m) {
      StudySample s;
      s.departure = d;
      s.factor = f;
      s.member = m;
      s.stop = StopFromName(q.ColText(8));
      s.error = q.ColText(9);
      out.push_back(std::move(s));
    }
    if (q.ColInt(2) < 0) continue;
    StudyGridResult g;
    g.dn_nm = q.ColReal(3);
    g.reachable = q.ColInt(4) != 0;
    g.voyage_hours = g.reachable ? q.ColReal(5) : std::numeric_limits<double>::infinity();
    g.arcs = q.ColInt(6);
    g.solve_ms = q.ColReal(7);
    out.back().grids.push_back(g);
  }
  if (rc != SQLITE_DONE) return SqlError(db_, "load results of study " + id);
  return out;
}

StatusOr<std::set<int32_t>> SqliteStudyStore::CompleteDepartures(const std::string& id,
                                                                 int factors) const {
  std::lock_guard lock(mu_);
  Stmt q(db_,
         "SELECT departure FROM (SELECT departure, count(*) AS n FROM (SELECT DISTINCT departure, "
         "member, factor FROM study_results WHERE study_id = ?) GROUP BY departure) WHERE n >= ?");
  if (!q.ok()) return SqlError(db_, "prepare complete");
  q.Text(1, id);
  q.Int(2, factors);
  std::set<int32_t> out;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out.insert(int32_t(q.ColInt(0)));
  if (rc != SQLITE_DONE) return SqlError(db_, "complete departures of study " + id);
  return out;
}

StatusOr<int64_t> SqliteStudyStore::CountSolves(const std::string& id,
                                                int64_t per_failed_sample) const {
  std::lock_guard lock(mu_);
  Stmt q(db_,
         "SELECT coalesce(sum(CASE WHEN grid >= 0 THEN 1 ELSE ? END), 0) FROM study_results "
         "WHERE study_id = ?");
  if (!q.ok()) return SqlError(db_, "prepare count");
  q.Int(1, per_failed_sample);
  q.Text(2, id);
  if (q.Step() != SQLITE_ROW) return SqlError(db_, "count results of study " + id);
  return q.ColInt(0);
}

int64_t SqliteStudyStore::Run(const char* sql,
                              const std::vector<std::variant<std::string, int64_t>>& params) {
  Stmt q(db_, sql);
  if (!q.ok()) return -1;
  for (size_t i = 0; i < params.size(); ++i) {
    if (const auto* t = std::get_if<std::string>(&params[i])) {
      q.Text(int(i + 1), *t);
    } else {
      q.Int(int(i + 1), std::get<int64_t>(params[i]));
    }
  }
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
  }
  if (rc != SQLITE_DONE) return -1;
  return sqlite3_changes(db_);
}

StatusOr<std::optional<StudyChunk>> SqliteStudyStore::ClaimChunk(const std::string& id,
                                                                 int32_t departures,
                                                                 int32_t per_chunk,
                                                                 const std::string& owner,
                                                                 int64_t lease_ms) {
  if (departures < 1 || per_chunk < 1) {
    return absl::InvalidArgumentError("study chunks need at least one departure");
  }
  std::lock_guard lock(mu_);
  // One transaction under the write lock: the check and the claim are one step.
  if (sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
    return SqlError(db_, "begin");
  }
  auto fail = [&](const std::string& what) {
    Status s = SqlError(db_, what + " of study " + id);
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return s;
  };
  int64_t chunks = 0;
  {
    Stmt q(db_, "SELECT count(*) FROM study_leases WHERE study_id = ?");
    if (!q.ok()) return fail("count chunks");
    q.Text(1, id);
    if (q.Step() != SQLITE_ROW) return fail("count chunks");
    chunks = q.ColInt(0);
  }
  if (chunks == 0) {
    for (int32_t c = 0; int64_t(c) * per_chunk < departures; ++c) {
      const int64_t begin = int64_t(c) * per_chunk;
      const int64_t end = std::min<int64_t>(begin + per_chunk, departures);
      if (Run("INSERT INTO study_leases (study_id, chunk, first_departure, end_departure) VALUES "
              "(?, ?, ?, ?)",
              {id, int64_t(c), begin, end}) < 0) {
        return fail("make chunks");
      }
    }
  }
  const int64_t now = NowMs();
  std::optional<StudyChunk> claimed;
  {
    Stmt q(db_,
           "SELECT l.chunk, l.first_departure, l.end_departure FROM study_leases l JOIN studies s "
           "ON s.id = l.study_id WHERE l.study_id = ? AND NOT l.done AND l.expires_unix_ms < ? "
           "AND s.state = 'running' ORDER BY l.chunk LIMIT 1");
    if (!q.ok()) return fail("find a chunk");
    q.Text(1, id);
    q.Int(2, now);
    const int rc = q.Step();
    if (rc == SQLITE_ROW) {
      claimed = StudyChunk{int32_t(q.ColInt(0)), int32_t(q.ColInt(1)), int32_t(q.ColInt(2))};
    } else if (rc != SQLITE_DONE) {
      return fail("find a chunk");
    }
  }
  if (claimed && Run("UPDATE study_leases SET owner = ?, expires_unix_ms = ? WHERE study_id = ? "
                     "AND chunk = ?",
                     {owner, now + lease_ms, id, int64_t(claimed->chunk)}) < 0) {
    return fail("claim a chunk");
  }
  if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) return fail("commit");
  return claimed;
}

StatusOr<bool> SqliteStudyStore::RenewChunk(const std::string& id, int32_t chunk,
                                            const std::string& owner, int64_t lease_ms) {
  std::lock_guard lock(mu_);
  const int64_t n = Run(
      "UPDATE study_leases SET expires_unix_ms = ? WHERE study_id = ? AND chunk = ? AND owner = ? "
      "AND NOT done AND EXISTS (SELECT 1 FROM studies WHERE id = ? AND state = 'running')",
      {NowMs() + lease_ms, id, int64_t(chunk), owner, id});
  if (n < 0) return SqlError(db_, "renew the lease of study " + id);
  return n > 0;
}

Status SqliteStudyStore::FinishChunk(const std::string& id, int32_t chunk, const std::string&) {
  std::lock_guard lock(mu_);
  if (Run("UPDATE study_leases SET done = 1 WHERE study_id = ? AND chunk = ?",
          {id, int64_t(chunk)}) < 0) {
    return SqlError(db_, "finish a chunk of study " + id);
  }
  return absl::OkStatus();
}

Status SqliteStudyStore::ReleaseChunk(const std::string& id, int32_t chunk,
                                      const std::string& owner) {
  std::lock_guard lock(mu_);
  if (Run("UPDATE study_leases SET expires_unix_ms = 0 WHERE study_id = ? AND chunk = ? AND "
          "owner = ?",
          {id, int64_t(chunk), owner}) < 0) {
    return SqlError(db_, "release a chunk of study " + id);
  }
  return absl::OkStatus();
}

Status SqliteStudyStore::ReleaseAllLeases() {
  std::lock_guard lock(mu_);
  if (Run("UPDATE study_leases SET expires_unix_ms = 0 WHERE NOT done AND expires_unix_ms > 0",
          {}) < 0) {
    return SqlError(db_, "release the leases");
  }
  return absl::OkStatus();
}

StatusOr<bool> SqliteStudyStore::MarkDoneIfComplete(const std::string& id) {
  std::lock_guard lock(mu_);
  const int64_t n = Run(
      "UPDATE studies SET state = 'done', error = '', updated_unix_ms = max(?, updated_unix_ms + "
      "1) WHERE id = ? AND state = 'running' AND EXISTS (SELECT 1 FROM study_leases WHERE "
      "study_id = ?) AND NOT EXISTS (SELECT 1 FROM study_leases WHERE study_id = ? AND NOT done)",
      {NowMs(), id, id, id});
  if (n < 0) return SqlError(db_, "finish study " + id);
  if (n > 0) return true;
  Stmt q(db_, "SELECT state FROM studies WHERE id = ?");
  if (!q.ok()) return SqlError(db_, "prepare get");
  q.Text(1, id);
  return q.Step() == SQLITE_ROW && q.ColText(0) == "done";
}

StatusOr<std::vector<std::string>> SqliteStudyStore::StudiesToTake() const {
  std::lock_guard lock(mu_);
  Stmt q(db_,
         "SELECT s.id FROM studies s WHERE s.state = 'running' AND s.origin = 'server' AND (EXISTS "
         "(SELECT 1 FROM study_leases l WHERE l.study_id = s.id AND NOT l.done AND "
         "l.expires_unix_ms < ?) OR NOT EXISTS (SELECT 1 FROM study_leases l WHERE l.study_id = "
         "s.id AND NOT l.done)) ORDER BY s.created_unix_ms, s.id");
  if (!q.ok()) return SqlError(db_, "prepare studies to take");
  q.Int(1, NowMs());
  std::vector<std::string> ids;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) ids.push_back(q.ColText(0));
  if (rc != SQLITE_DONE) return SqlError(db_, "studies to take");
  return ids;
}

}  // namespace wxroute::store
