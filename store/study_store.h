// The store of studies and their results (one row per departure, member, factor and grid), so a
// study survives a restart and resumes with nothing solved twice. Used by the server for the
// studies it runs and by the CLI for the studies it spreads over replicas. Two backends
// (docs/storage.md): a SQLite file of its own (schema version in PRAGMA user_version, WAL,
// synchronous=FULL), or a PostgreSQL database (the schema_version table; it may be the run
// log's database: the tables differ).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/study/study.h"

namespace wxroute::store {

struct StudyRow {
  std::string id;         // StudyId of the spec
  std::string spec_json;  // the wxroute.v1.StudySpec as JSON
  std::string origin;     // "server" (run by the server), "shard" (parts for a client), "client"
  std::string state;      // queued, running, done, failed, cancelled
  std::string error;
  std::string servers;  // the client's: the addresses it spread the work over
  std::string out_dir;  // the client's: where it writes the CSV and SVG files
  int64_t created_unix_ms = 0;
  int64_t updated_unix_ms = 0;  // moves forward with every change, results included
  // The dataset versions the study solved on (DatasetInfo.version), in the order first used,
  // joined with ','; one unless a refresh replaced the dataset between runs of the study.
  // Empty for generated weather and for studies stored before schema 2.
  std::string dataset_version;
};

// A chunk of a study's departures, [begin, end), claimed by one replica at a time under a lease
// (docs/storage.md, "Studies across replicas").
struct StudyChunk {
  int32_t chunk = 0;
  int32_t begin = 0;
  int32_t end = 0;
};

namespace study_store_internal {
// `stored` with `version` appended (after a ',') unless it is already one of them.
std::string MergeDatasetVersions(const std::string& stored, const std::string& version);
}  // namespace study_store_internal

class StudyStore {
 public:
  // 2: studies.dataset_version, 3: study_leases, 4: study_results.member (ensemble studies)
  static constexpr int kSchemaVersion = 4;

  // Opens (creating when absent) the store at `location`: a SQLite file (a path or sqlite:PATH)
  // or a PostgreSQL database (postgresql://USER@HOST:PORT/DB; `password`, when not empty,
  // overrides the URL's and PGPASSWORD's). NotFound when the folder does not exist;
  // FailedPrecondition for a newer schema or a database that is not a study store; Unavailable
  // when PostgreSQL cannot be reached.
  static StatusOr<std::unique_ptr<StudyStore>> Open(const std::string& location,
                                                    const std::string& password = "");
  virtual ~StudyStore() = default;
  StudyStore(const StudyStore&) = delete;
  StudyStore& operator=(const StudyStore&) = delete;

  // Inserts the study unless its id exists; true when it was created. Thread-safe (all are).
  virtual StatusOr<bool> CreateIfAbsent(const StudyRow& row) = 0;
  virtual StatusOr<StudyRow> Get(const std::string& id) const = 0;  // NotFound naming the id
  virtual StatusOr<std::vector<StudyRow>> List() const = 0;         // newest first
  virtual Status SetState(const std::string& id, const std::string& state,
                          const std::string& error = "") = 0;
  virtual Status SetClient(const std::string& id, const std::string& servers,
                           const std::string& out_dir) = 0;
  virtual Status SetOrigin(const std::string& id, const std::string& origin) = 0;
  // Records that the study solves on this dataset version (StudyRow::dataset_version; an empty
  // version records nothing). NotFound naming the id.
  virtual Status AddDatasetVersion(const std::string& id, const std::string& version) = 0;

  // Stores samples in one transaction; rows already stored are kept as they are (never twice).
  // Returns the number of grid rows that were new.
  virtual StatusOr<int64_t> Put(const std::string& id, const std::vector<StudySample>& samples) = 0;
  // Every stored sample, by departure, member then factor; or those of departures [begin, end).
  StatusOr<std::vector<StudySample>> Load(const std::string& id) const;
  StatusOr<std::vector<StudySample>> Load(const std::string& id, int32_t begin, int32_t end) const;
  // Departures with `factors` stored samples, each (member, factor) counted once: pass
  // SamplesPerDeparture(spec) (factors x members).
  virtual StatusOr<std::set<int32_t>> CompleteDepartures(const std::string& id,
                                                         int factors) const = 0;
  // Stored grid rows (solves) of the study, plus `per_failed_sample` for each sample stored as
  // failed without any grid (progress counts those as attempted: the ladder's size).
  virtual StatusOr<int64_t> CountSolves(const std::string& id,
                                        int64_t per_failed_sample = 0) const = 0;

  // Leases. A running study's departures are split in chunks of `per_chunk` (the rows are made
  // by the first claim, so every replica sees the same chunks); a replica claims one chunk whose
  // lease is absent or expired, in one atomic statement, for `lease_ms` from the database's
  // clock, while the study's state is "running". Returns nullopt when there is none to claim.
  virtual StatusOr<std::optional<StudyChunk>> ClaimChunk(const std::string& id, int32_t departures,
                                                         int32_t per_chunk,
                                                         const std::string& owner,
                                                         int64_t lease_ms) = 0;
  // Extends the lease by `lease_ms`; false when it is no longer this owner's or the study is no
  // longer running (cancelled through any replica): the owner then stops.
  virtual StatusOr<bool> RenewChunk(const std::string& id, int32_t chunk, const std::string& owner,
                                    int64_t lease_ms) = 0;
  // The chunk's departures are all stored: it is never claimed again.
  virtual Status FinishChunk(const std::string& id, int32_t chunk, const std::string& owner) = 0;
  // Gives the lease up at once (a replica stopping): another replica may claim it now.
  virtual Status ReleaseChunk(const std::string& id, int32_t chunk, const std::string& owner) = 0;
  // Gives up every unfinished chunk's lease, whoever holds it, so that they can be claimed at
  // once. Only for a store one process uses (SQLite, docs/storage.md), when that process starts:
  // the leases its predecessor could not give up (killed with -9) would otherwise hold the
  // study back until they expire.
  virtual Status ReleaseAllLeases() = 0;
  // Sets a running study "done" when it has chunks and every one is finished; true when the
  // study is done (now or before).
  virtual StatusOr<bool> MarkDoneIfComplete(const std::string& id) = 0;
  // Server studies in state "running" with work for another replica: a chunk to claim (absent
  // or expired lease), or every chunk finished but the state not yet "done".
  virtual StatusOr<std::vector<std::string>> StudiesToTake() const = 0;

  // "sqlite" or "postgresql".
  virtual const char* backend() const = 0;

 protected:
  StudyStore() = default;
  virtual StatusOr<std::vector<StudySample>> LoadWhere(const std::string& id, int32_t begin,
                                                       int32_t end) const = 0;
};

// Internal to the backends (study_store*.cc).
namespace study_store_internal {
// The stop reason from its stored name (RefineStopName).
RefineStop StopFromName(const std::string& name);
StatusOr<std::unique_ptr<StudyStore>> OpenSqlite(const std::string& path);
StatusOr<std::unique_ptr<StudyStore>> OpenPostgres(const std::string& url,
                                                   const std::string& redacted,
                                                   const std::string& password);
}  // namespace study_store_internal

}  // namespace wxroute::store
