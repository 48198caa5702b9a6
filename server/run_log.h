// The run log of wxroute-server: every request (successes, failures and rejections) is one row
// of a database, written before the response is acknowledged. Two backends behind one interface
// (docs/storage.md): a SQLite file (the embedded default, one host) or a PostgreSQL database
// (several replicas sharing one log).
//
// Durability: a row whose Insert returned OK is committed and synced (SQLite: WAL with
// synchronous=FULL; PostgreSQL: its commit, fsync'd WAL) and survives a process crash, a restart
// or a power cut. Group commit: concurrent Inserts queue, and one of them writes the whole queue
// in one transaction with one sync; each Insert returns once its own batch committed.
// InsertAsync queues a row without waiting: a writer thread of the log's own writes it with
// the others queued and then calls the row's callback, so a server answers a request once its
// row is durable without holding a thread meanwhile.
// Concurrency: every method is safe to call from any thread. Several processes may open the same
// SQLite file (busy_timeout 5 s) or PostgreSQL database.
// Schema: version kSchemaVersion = 6 on both backends, the same columns (SQLite: PRAGMA
// user_version; PostgreSQL: the schema_version table). Open creates a fresh database by applying
// every migration from 0 and migrates older ones forward in one transaction (on PostgreSQL under
// an advisory lock, so servers starting together migrate once).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/common/status.h"

namespace wxroute::server {

// One request as the server saw it. Times are Unix epoch milliseconds, 0 = did not happen.
struct RunRecord {
  std::string id;         // Insert assigns 32 lower-case hex chars (std::random_device) when empty
  std::string method;     // e.g. "SolveRoute", "PutPolar", "GET /v1/runs"
  std::string transport;  // "grpc" or "http"
  int64_t received_unix_ms = 0;
  int64_t started_unix_ms = 0;   // 0 for a rejection: it never started
  int64_t finished_unix_ms = 0;  // 0 if it never finished
  std::string peer;              // e.g. "ipv4:127.0.0.1:53522"
  // The request as received (JSON, or the body of a REST call), any bytes. Insert stores valid
  // UTF-8 only (each invalid byte becomes U+FFFD) and at most StoredRequestLimit bytes (cut at a
  // character boundary); when what it stores is not the request as received (cut or
  // repaired), request_json_truncated is true. request_json_bytes and request_sha256 always
  // describe the request as received. Insert sets these three fields; the values passed in are
  // ignored.
  std::string request_json;
  bool request_json_truncated = false;
  int64_t request_json_bytes = 0;  // size of the request as received, in bytes
  std::string request_sha256;      // SHA-256 of the request as received, 64 hex digits
  std::string status_code;         // gRPC code name: "OK", "INVALID_ARGUMENT", "NOT_FOUND", ...
  std::string status_message;
  std::string route_key;  // "START_LAT,START_LON>FINISH_LAT,FINISH_LON" (3 decimals), "" if none
  // NaN is stored as NULL (SQLite has no NaN) and reads back as nullopt.
  std::optional<double> voyage_hours;
  std::optional<double> gci_fine;
  std::optional<double> half_width_hours;
  std::string convergence;  // "monotone", ... or ""
  int grids = 0;
  int64_t arcs = 0;
  double solve_ms = 0;  // wall time of the solve in milliseconds; must not be NaN
  std::string dataset_id;
  std::string dataset_sha256;  // sha256s of the dataset's files joined with ','
  std::string polar_id;
  std::string polar_sha256;
  std::string server_version;
  // The discretisation and estimator of a route or study (schema 4): the lattice ("converging",
  // "paper"), the arc model ("hull", "paper"), the error estimator ("least_squares", "gci3":
  // the one the bar used) and the number of grids in the ladder. nullopt (NULL) for requests
  // that solve nothing, and for every row written before schema 4 (not recorded then: the
  // defaults changed over those versions, so no value is guessed).
  std::optional<std::string> lattice;
  std::optional<std::string> arc_model;
  std::optional<std::string> estimator;
  std::optional<int64_t> ladder_grids;
  std::optional<std::string> arc_weather;  // "trapezoid" or "start" (schema 5)
  // The dataset version solved on: the manifest's "version" (a refreshed alias's run), else the
  // dataset id; absent for generated weather (schema 6).
  std::optional<std::string> dataset_version;

  friend bool operator==(const RunRecord&, const RunRecord&) = default;
};

// Builds a route_key: "%.3f,%.3f>%.3f,%.3f" of the start and finish (degrees), never "-0.000".
std::string MakeRouteKey(double start_lat, double start_lon, double finish_lat, double finish_lon);

// A filter and page request for RunLog::List. Unset filters match everything.
struct RunQuery {
  std::optional<int64_t> received_from_unix_ms;  // inclusive, epoch ms
  std::optional<int64_t> received_to_unix_ms;    // inclusive, epoch ms
  std::optional<std::string> route_key;          // exact match
  std::optional<std::string> status_code;        // exact match
  std::optional<std::string> method;             // exact match
  int page_size = 50;                            // 1..1000
  // Opaque, from RunPage::next_page_token of a previous List with the same filters; "" = first
  // page. A malformed token, or one issued for other filters, is InvalidArgument.
  std::string page_token;
};

struct RunPage {
  std::vector<RunRecord> runs;  // newest first: received_unix_ms descending, then id descending
  std::string next_page_token;  // "" on the last page
};

class RunLog {
 public:
  static constexpr int kSchemaVersion = 6;
  static constexpr int64_t kMaxStoredRequestJsonBytes = int64_t{1} << 20;  // 1 MiB
  static constexpr int kMaxPageSize = 1000;
  static constexpr size_t kMaxBatchRows = 256;                // rows per group commit
  static constexpr size_t kMaxBatchBytes = size_t{16} << 20;  // their requests, past the first

  // Opens the run log at `location`: a SQLite file (a path, or sqlite:PATH) created with its
  // schema if absent, or a PostgreSQL database (postgresql://USER@HOST:PORT/DB; `password`, when
  // not empty, overrides the URL's and PGPASSWORD's). Migrates an older schema forward in one
  // transaction. Errors: InvalidArgument for an empty path, a directory or an unknown scheme;
  // NotFound when the parent directory does not exist; FailedPrecondition for a database with a
  // newer schema version than kSchemaVersion (naming both), or one that is not a run log;
  // Unavailable when PostgreSQL cannot be reached; other failures carry the database's message.
  // A refused database is not modified. Messages never show a password.
  static StatusOr<std::unique_ptr<RunLog>> Open(const std::string& location,
                                                const std::string& password = "");

  virtual ~RunLog();
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;

  // Appends `record` durably (committed and synced when it returns OK) and returns its id,
  // assigning a random one if record.id is empty. Keeps at most StoredRequestLimit(record) bytes
  // of the request; every text field is stored as valid UTF-8 (invalid bytes become U+FFFD; on
  // PostgreSQL, which cannot store them, so do NUL bytes), so whatever is stored can be listed
  // and serialised. AlreadyExists if the id is taken; InvalidArgument for an id longer than 128
  // bytes or a NaN solve_ms; Unavailable when the database cannot be reached (the row may then
  // not be stored: it was not acknowledged). Thread-safe; concurrent calls share a commit.
  StatusOr<std::string> Insert(RunRecord record);

  // The same as Insert, without waiting: `done` is called exactly once with what Insert would
  // have returned, after the row's batch committed (or failed), on one of the log's writer
  // threads (started by the first InsertAsync, one per writer slot), or at once on this thread
  // for a record Insert would refuse before queueing it. `done` must not call Insert or
  // InsertAsync and should be quick: the writer writes the next batch once it returns. Rows
  // still queued when the log is destroyed are written first.
  using InsertDone = std::function<void(StatusOr<std::string>)>;
  void InsertAsync(RunRecord record, InsertDone done);

  // How much of a request Insert keeps, by outcome: nothing for UNAUTHENTICATED or
  // PERMISSION_DENIED (anyone can send those: size and digest only), kMaxStoredRejectedBytes
  // for a request refused before it started (another failure with started_unix_ms == 0), and
  // kMaxStoredRequestJsonBytes otherwise.
  static int64_t StoredRequestLimit(const RunRecord& record);
  static constexpr int64_t kMaxStoredRejectedBytes = 4096;

  // The run with this id; NotFound naming the id if there is none. Thread-safe.
  virtual StatusOr<RunRecord> Get(const std::string& id) const = 0;

  // One page of runs matching `query`, newest first, with keyset paging (pages stay consistent
  // while rows are inserted: no duplicates, no gaps among rows older than the first page).
  // InvalidArgument for page_size outside 1..1000, a reversed time range or a bad page_token.
  // Thread-safe.
  StatusOr<RunPage> List(const RunQuery& query) const;

  // The number of runs stored. Thread-safe.
  virtual StatusOr<int64_t> Count() const = 0;

  // The schema version of the open database (kSchemaVersion once Open succeeded).
  int schema_version() const { return schema_version_; }

  // Where the log is: the SQLite path given to Open, or the PostgreSQL URL without its password.
  const std::string& path() const { return location_; }

  // "sqlite" or "postgresql".
  virtual const char* backend() const = 0;

  // Group commits so far: transactions written and the rows they held.
  struct CommitStats {
    int64_t batches = 0;
    int64_t rows = 0;
  };
  CommitStats commit_stats() const;

  // The keyset position of a page: the last row of the previous one.
  struct ListCursor {
    int64_t received_unix_ms = 0;
    std::string id;
  };

 protected:
  // `text_holds_nul`: whether the backend stores NUL bytes in text (SQLite does, PostgreSQL not).
  // `writer_slots`: how many batches may be written at once (SQLite 1: one writer per file;
  // PostgreSQL several connections, whose commits the server flushes together).
  RunLog(std::string location, bool text_holds_nul, int writer_slots = 1);

  // Writes `rows` (ids assigned, text valid) in one transaction with one sync; the status of each
  // row, in order: OK, AlreadyExists for a taken id, or (for all of them) the error that failed
  // the transaction. At most one call at a time per `slot` (0 .. writer_slots - 1).
  virtual std::vector<Status> WriteBatch(int slot, const std::vector<const RunRecord*>& rows) = 0;

  // Up to `limit` rows matching the filters of `query` and, when given, older than `cursor`
  // (received_unix_ms, id), newest first.
  virtual StatusOr<std::vector<RunRecord>> ListRows(const RunQuery& query,
                                                    const std::optional<ListCursor>& cursor,
                                                    int limit) const = 0;

  int schema_version_ = 0;

  // Writes what is queued and stops the writer threads. A backend calls it first in its
  // destructor (they call WriteBatch); the base destructor calls it again (then a no-op).
  void StopWriters();

 private:
  struct Pending;
  std::string NewId();
  // Checks and normalises `record` as Insert documents (an error refuses it before queueing).
  Status Normalise(RunRecord& record);
  // Takes up to kMaxBatchRows queued rows (and a free slot, which the caller checked) with
  // `lock` held, writes them unlocked and completes them; returns with `lock` held.
  void WriteQueued(std::unique_lock<std::mutex>& lock);
  void WriterLoop();

  std::string location_;
  bool text_holds_nul_;
  std::mutex id_mutex_;
  std::random_device random_;  // guarded by id_mutex_
  // The group commit queue: Inserts waiting for a writer, and the writer slots not in use.
  mutable std::mutex queue_mutex_;
  std::condition_variable queue_cv_;   // a batch committed (Insert's waiters)
  std::condition_variable writer_cv_;  // an InsertAsync row was queued, or a slot freed
  std::vector<Pending*> queue_;
  std::vector<int> free_slots_;
  int writer_slots_ = 1;
  int writers_waiting_ = 0;
  bool stop_writers_ = false;
  std::vector<std::thread> writer_threads_;  // InsertAsync's writer threads, once started
  CommitStats stats_;
};

}  // namespace wxroute::server
