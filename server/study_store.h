// The SQLite store of studies and their results (one row per departure, factor and grid), so
// a study survives a restart and resumes with nothing solved twice. Used by the server for the
// studies it runs and by the CLI for the studies it spreads over replicas. Its own database file
// (schema version in PRAGMA user_version), WAL, synchronous=FULL.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/study/study.h"

struct sqlite3;

namespace wxroute::server {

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
};

class StudyStore {
 public:
  static constexpr int kSchemaVersion = 1;

  // Opens (creating when absent) the database at `path`. NotFound when the folder does not
  // exist; FailedPrecondition for a newer schema or a file that is not a study store.
  static StatusOr<std::unique_ptr<StudyStore>> Open(const std::string& path);
  ~StudyStore();
  StudyStore(const StudyStore&) = delete;
  StudyStore& operator=(const StudyStore&) = delete;

  // Inserts the study unless its id exists; true when it was created. Thread-safe (all are).
  StatusOr<bool> CreateIfAbsent(const StudyRow& row);
  StatusOr<StudyRow> Get(const std::string& id) const;  // NotFound naming the id
  StatusOr<std::vector<StudyRow>> List() const;         // newest first
  Status SetState(const std::string& id, const std::string& state, const std::string& error = "");
  Status SetClient(const std::string& id, const std::string& servers, const std::string& out_dir);
  Status SetOrigin(const std::string& id, const std::string& origin);

  // Stores samples in one transaction; rows already stored are kept as they are (never twice).
  // Returns the number of grid rows that were new.
  StatusOr<int64_t> Put(const std::string& id, const std::vector<StudySample>& samples);
  // Every stored sample, by departure then factor; or those of departures [begin, end).
  StatusOr<std::vector<StudySample>> Load(const std::string& id) const;
  StatusOr<std::vector<StudySample>> Load(const std::string& id, int32_t begin, int32_t end) const;
  // Departures with a stored sample for each of `factors` factors.
  StatusOr<std::set<int32_t>> CompleteDepartures(const std::string& id, int factors) const;
  // Stored grid rows (solves) of the study, plus `per_failed_sample` for each sample stored as
  // failed without any grid (progress counts those as attempted: the ladder's size).
  StatusOr<int64_t> CountSolves(const std::string& id, int64_t per_failed_sample = 0) const;

 private:
  explicit StudyStore(sqlite3* db) : db_(db) {}
  StatusOr<std::vector<StudySample>> LoadWhere(const std::string& id, int32_t begin,
                                               int32_t end) const;
  mutable std::mutex mu_;
  sqlite3* db_;
};

}  // namespace wxroute::server
