// The run log's shared part: the column list, request normalisation, group commit, page tokens
// and the choice of backend (run_log_sqlite.cc, run_log_pg.cc).
#include "server/run_log.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/run_log_columns.h"
#include "server/text_bytes.h"
#include "store/store_url.h"

namespace wxroute::server {
namespace run_log_internal {

// Column rows: a RunRecord member, its name and type (NULL <-> nullopt for optional members;
// a NaN optional double is stored as NULL).
#define WX_TEXT(m)                                                               \
  Column {                                                                       \
#m, ColumnType::kText, [](const RunRecord& r) -> Value { return r.m; },        \
        [](RunRecord& r, Value v) {                                                \
          if (auto* s = std::get_if<std::string>(&v)) r.m = std::move(*s);         \
        } \
  }
#define WX_INT(m)                                                                        \
  Column {                                                                               \
#m, ColumnType::kInteger, [](const RunRecord& r) -> Value { return int64_t(r.m); },    \
        [](RunRecord& r, Value v) {                                                        \
          if (auto* i = std::get_if<int64_t>(&v)) r.m = static_cast<decltype(r.m)>(*i);    \
        } \
  }
#define WX_REAL(m)                                                               \
  Column {                                                                       \
#m, ColumnType::kReal, [](const RunRecord& r) -> Value { return r.m; },        \
        [](RunRecord& r, Value v) {                                                \
          if (auto* d = std::get_if<double>(&v)) r.m = *d;                         \
        } \
  }
#define WX_BOOL(m)                                                                         \
  Column {                                                                                 \
#m, ColumnType::kBool, [](const RunRecord& r) -> Value { return int64_t(r.m ? 1 : 0); }, \
        [](RunRecord& r, Value v) {                                                           \
          if (auto* i = std::get_if<int64_t>(&v)) r.m = *i != 0;                              \
        } \
  }
#define WX_OPT_REAL(m)                                                                        \
  Column {                                                                                    \
#m, ColumnType::kReal,                                                                      \
        [](const RunRecord& r) -> Value {                                                       \
          return r.m.has_value() && !std::isnan(*r.m) ? Value(*r.m) : Value();                  \
        },                                                                                      \
        [](RunRecord& r, Value v) {                                                             \
          if (auto* d = std::get_if<double>(&v)) r.m = *d;                                      \
        } \
  }
#define WX_OPT_TEXT(m)                                                                        \
  Column {                                                                                    \
#m, ColumnType::kText,                                                                      \
        [](const RunRecord& r) -> Value { return r.m.has_value() ? Value(*r.m) : Value(); },    \
        [](RunRecord& r, Value v) {                                                             \
          if (auto* s = std::get_if<std::string>(&v)) r.m = std::move(*s);                     \
        } \
  }
#define WX_OPT_INT(m)                                                                         \
  Column {                                                                                    \
#m, ColumnType::kInteger,                                                                   \
        [](const RunRecord& r) -> Value { return r.m.has_value() ? Value(*r.m) : Value(); },    \
        [](RunRecord& r, Value v) {                                                             \
          if (auto* i = std::get_if<int64_t>(&v)) r.m = *i;                                     \
        } \
  }

const std::vector<Column>& Columns() {
  // The schema-3 columns first, then the nullable ones added from schema 4 on.
  static const std::vector<Column>* columns = new std::vector<Column>{
      WX_TEXT(id),
      WX_TEXT(method),
      WX_TEXT(transport),
      WX_INT(received_unix_ms),
      WX_INT(started_unix_ms),
      WX_INT(finished_unix_ms),
      WX_TEXT(peer),
      WX_TEXT(request_json),
      WX_BOOL(request_json_truncated),
      WX_INT(request_json_bytes),
      WX_TEXT(status_code),
      WX_TEXT(status_message),
      WX_TEXT(route_key),
      WX_OPT_REAL(voyage_hours),
      WX_OPT_REAL(gci_fine),
      WX_OPT_REAL(half_width_hours),
      WX_TEXT(convergence),
      WX_INT(grids),
      WX_INT(arcs),
      WX_REAL(solve_ms),
      WX_TEXT(dataset_id),
      WX_TEXT(dataset_sha256),
      WX_TEXT(polar_id),
      WX_TEXT(polar_sha256),
      WX_TEXT(server_version),
      WX_TEXT(request_sha256),
      // schema 4: the discretisation and estimator; schema 5: arc_weather; schema 6: the
      // dataset version solved on
      WX_OPT_TEXT(lattice),
      WX_OPT_TEXT(arc_model),
      WX_OPT_TEXT(estimator),
      WX_OPT_INT(ladder_grids),
      WX_OPT_TEXT(arc_weather),
      WX_OPT_TEXT(dataset_version),
  };
  return *columns;
}

#undef WX_TEXT
#undef WX_INT
#undef WX_REAL
#undef WX_BOOL
#undef WX_OPT_REAL
#undef WX_OPT_TEXT
#undef WX_OPT_INT

const std::string& ColumnList() {
  static const std::string* list = [] {
    auto* s = new std::string;
    for (const Column& c : Columns()) absl::StrAppend(s, s->empty() ? "" : ", ", c.name);
    return s;
  }();
  return *list;
}

}  // namespace run_log_internal

namespace {

using run_log_internal::kMaxIdBytes;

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

using Cursor = RunLog::ListCursor;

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

// Replaces every NUL byte by U+FFFD (for a backend whose text cannot hold them).
std::string WithoutNul(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '\0') {
      out += "\xEF\xBF\xBD";
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

std::string MakeRouteKey(double start_lat, double start_lon, double finish_lat, double finish_lon) {
  // Round first and add +0.0 so that values rounding to zero print "0.000", never "-0.000".
  auto r = [](double v) { return std::round(v * 1000.0) / 1000.0 + 0.0; };
  return absl::StrFormat("%.3f,%.3f>%.3f,%.3f", r(start_lat), r(start_lon), r(finish_lat),
                         r(finish_lon));
}

// ---- RunLog ---------------------------------------------------------------------------------

struct RunLog::Pending {
  const RunRecord* record = nullptr;
  Status status = absl::OkStatus();
  bool done = false;
  // InsertAsync's: the row it owns and the callback (none for Insert's, which waits on `done`).
  RunRecord owned;
  InsertDone on_done;
};

RunLog::RunLog(std::string location, bool text_holds_nul, int writer_slots)
    : location_(std::move(location)), text_holds_nul_(text_holds_nul) {
  writer_slots_ = std::max(1, writer_slots);
  for (int slot = writer_slots_ - 1; slot >= 0; --slot) free_slots_.push_back(slot);
}

RunLog::~RunLog() { StopWriters(); }

void RunLog::StopWriters() {
  std::vector<std::thread> writers;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stop_writers_ = true;
    writers.swap(writer_threads_);
  }
  writer_cv_.notify_all();
  for (std::thread& t : writers) t.join();
}

StatusOr<std::unique_ptr<RunLog>> RunLog::Open(const std::string& location,
                                               const std::string& password) {
  if (location.empty()) return absl::InvalidArgumentError("run log path is empty");
  StatusOr<store::StoreLocation> where = store::ParseStoreLocation(location);
  if (!where.ok())
    return absl::InvalidArgumentError(absl::StrCat("run log: ", where.status().message()));
  if (where->kind == store::StoreLocation::Kind::kPostgres) {
    return run_log_internal::OpenPostgres(where->target, where->redacted, password);
  }
  return run_log_internal::OpenSqlite(where->target);
}

std::string RunLog::NewId() {
  // 128 random bits as 32 lower-case hex digits.
  std::lock_guard<std::mutex> lock(id_mutex_);
  std::string id;
  id.reserve(32);
  for (int i = 0; i < 4; ++i) {
    absl::StrAppend(&id, absl::StrFormat("%08x", static_cast<uint32_t>(random_())));
  }
  return id;
}

RunLog::CommitStats RunLog::commit_stats() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  return stats_;
}

int64_t RunLog::StoredRequestLimit(const RunRecord& record) {
  if (record.status_code == "UNAUTHENTICATED" || record.status_code == "PERMISSION_DENIED") {
    return 0;
  }
  if (record.status_code != "OK" && record.started_unix_ms == 0) return kMaxStoredRejectedBytes;
  return kMaxStoredRequestJsonBytes;
}

Status RunLog::Normalise(RunRecord& record) {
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
  // Text fields may carry request bytes (ids from a path, messages quoting input): valid UTF-8,
  // and without NUL bytes where the backend cannot store them.
  if (!text_holds_nul_) {
    if (record.request_json.find('\0') != std::string::npos) {
      record.request_json = WithoutNul(record.request_json);
      record.request_json_truncated = true;
    }
    for (std::string* text :
         {&record.id, &record.method, &record.transport, &record.peer, &record.status_code,
          &record.status_message, &record.route_key, &record.convergence, &record.dataset_id,
          &record.dataset_sha256, &record.polar_id, &record.polar_sha256, &record.server_version}) {
      if (text->find('\0') != std::string::npos) *text = WithoutNul(*text);
    }
    for (std::optional<std::string>* text : {&record.lattice, &record.arc_model, &record.estimator,
                                             &record.arc_weather, &record.dataset_version}) {
      if (text->has_value() && (*text)->find('\0') != std::string::npos) {
        *text = WithoutNul(**text);
      }
    }
  }
  for (const run_log_internal::Column& c : run_log_internal::Columns()) {
    if (c.type != run_log_internal::ColumnType::kText) continue;
    run_log_internal::Value v = c.get(record);
    if (auto* s = std::get_if<std::string>(&v); s != nullptr && !IsValidUtf8(*s)) {
      c.set(record, ToValidUtf8(*s));
    }
  }
  if (record.id.empty()) record.id = NewId();

  return absl::OkStatus();
}

StatusOr<std::string> RunLog::Insert(RunRecord record) {
  if (Status s = Normalise(record); !s.ok()) return s;
  // Group commit: queue this row; whoever finds a writer slot free (SQLite has one) takes
  // everything queued (up to kMaxBatchRows) into one transaction, then wakes the others. Each
  // Insert returns once the batch holding its row has committed.
  Pending me;
  me.record = &record;
  std::unique_lock<std::mutex> lock(queue_mutex_);
  queue_.push_back(&me);
  while (!me.done) {
    if (free_slots_.empty() || queue_.empty()) {
      queue_cv_.wait(lock);
      continue;
    }
    WriteQueued(lock);
  }
  lock.unlock();
  if (!me.status.ok()) return me.status;
  return record.id;
}

void RunLog::InsertAsync(RunRecord record, InsertDone done) {
  if (Status s = Normalise(record); !s.ok()) {
    done(s);
    return;
  }
  auto* p = new Pending;
  p->owned = std::move(record);
  p->record = &p->owned;
  p->on_done = std::move(done);
  bool wake = false;
  {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    if (stop_writers_) {
      lock.unlock();
      InsertDone on_done = std::move(p->on_done);
      delete p;
      on_done(absl::UnavailableError("the run log is closing: the row was not stored"));
      return;
    }
    if (writer_threads_.empty()) {
      for (int i = 0; i < writer_slots_; ++i)
        writer_threads_.emplace_back([this] { WriterLoop(); });
    }
    queue_.push_back(p);
    wake = writers_waiting_ > 0 && !free_slots_.empty();
  }
  if (wake) writer_cv_.notify_one();
}

void RunLog::WriterLoop() {
  std::unique_lock<std::mutex> lock(queue_mutex_);
  for (;;) {
    if (!queue_.empty() && !free_slots_.empty()) {
      WriteQueued(lock);
      continue;
    }
    if (stop_writers_ && queue_.empty()) return;
    ++writers_waiting_;
    writer_cv_.wait(lock);
    --writers_waiting_;
  }
}

void RunLog::WriteQueued(std::unique_lock<std::mutex>& lock) {
  const int slot = free_slots_.back();
  free_slots_.pop_back();
  // At most kMaxBatchRows rows and, past the first, kMaxBatchBytes of requests.
  size_t n = 0;
  for (size_t bytes = 0; n < std::min(queue_.size(), kMaxBatchRows); ++n) {
    bytes += queue_[n]->record->request_json.size();
    if (n > 0 && bytes > kMaxBatchBytes) break;
  }
  std::vector<Pending*> batch(queue_.begin(), queue_.begin() + static_cast<ptrdiff_t>(n));
  queue_.erase(queue_.begin(), queue_.begin() + static_cast<ptrdiff_t>(n));
  lock.unlock();
  std::vector<const RunRecord*> rows;
  rows.reserve(n);
  for (Pending* p : batch) rows.push_back(p->record);
  std::vector<Status> statuses = WriteBatch(slot, rows);
  statuses.resize(n, absl::InternalError("run log: the batch returned too few statuses"));
  // InsertAsync's rows are answered here, before the lock is taken again (their callbacks may
  // take a while); Insert's waiters below.
  bool waiters = false;
  for (size_t i = 0; i < n; ++i) {
    Pending* p = batch[i];
    if (!p->on_done) {
      waiters = true;
      continue;
    }
    if (statuses[i].ok()) {
      p->on_done(std::move(p->owned.id));
    } else {
      p->on_done(std::move(statuses[i]));
    }
    delete p;
    batch[i] = nullptr;
  }
  lock.lock();
  for (size_t i = 0; i < n; ++i) {
    if (batch[i] == nullptr) continue;
    batch[i]->status = std::move(statuses[i]);
    batch[i]->done = true;
  }
  ++stats_.batches;
  stats_.rows += static_cast<int64_t>(n);
  free_slots_.push_back(slot);
  if (waiters || !queue_.empty()) queue_cv_.notify_all();  // Insert's waiters: done, or write
  if (writers_waiting_ > 0 && !queue_.empty()) writer_cv_.notify_one();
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
  // One row more than the page tells whether another page follows.
  StatusOr<std::vector<RunRecord>> rows = ListRows(query, cursor, query.page_size + 1);
  if (!rows.ok()) return rows.status();
  RunPage page;
  page.runs = *std::move(rows);
  if (static_cast<int>(page.runs.size()) > query.page_size) {
    page.runs.resize(static_cast<size_t>(query.page_size));
    const RunRecord& last = page.runs.back();
    page.next_page_token = EncodePageToken(fingerprint, last.received_unix_ms, last.id);
  }
  return page;
}

}  // namespace wxroute::server
