#include "server/study_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <random>
#include <set>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "api/study_convert.h"
#include "core/ensemble/ensemble.h"
#include "core/study/study_ensemble.h"
#include "core/study/study_figures.h"
#include "core/study/study_runner.h"
#include "core/study/study_stats.h"
#include "core/weather/weather_spec.h"
#include "google/protobuf/util/time_util.h"
#include "server/study_pool_executor.h"

namespace wxroute::server {
namespace {

using Clock = std::chrono::steady_clock;
using google::protobuf::util::TimeUtil;

// How often a background run's progress is read from the store (between reads, the departures
// it solved are added): the page polls every 2 s.
constexpr auto kStoredProgressEvery = std::chrono::milliseconds(500);

bool Terminal(const std::string& state) {
  return state == "done" || state == "failed" || state == "cancelled";
}

// Departures per lease chunk: at least 8, at most 32 chunks a study. A function of the schedule
// only; the first claim stores the chunks, so replicas agree whatever they compute.
int32_t ChunkDepartures(int64_t departures) {
  return int32_t(std::max<int64_t>(8, (departures + 31) / 32));
}

std::string MakeOwner() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = 0;
  std::random_device rd;
  return absl::StrFormat("%s:%d:%08x%08x", host, int(getpid()), rd(), rd());
}

}  // namespace

// A study running in the background, and who follows it.
struct StudyService::Background {
  CancelToken token;
  std::mutex mu;
  std::condition_variable cv;
  std::map<int, Sink> followers;  // guarded by mu
  int next_follower = 0;
  v1::StudyProgress progress;  // the latest, guarded by mu
  bool finished = false;       // guarded by mu
};

StudyService::StudyService(RoutingService* routing, StudyStore* store, WorkerPool* pool,
                           int workers, StudyLimits limits, int64_t lease_ms)
    : routing_(routing),
      store_(store),
      pool_(pool),
      workers_(std::max(1, workers)),
      limits_(limits),
      lease_ms_(std::clamp<int64_t>(lease_ms, 1000, 3'600'000)),
      owner_(MakeOwner()) {}

StudyService::~StudyService() { Shutdown(); }

StatusOr<StudySpec> StudyService::ParseSpec(const v1::StudySpec& in) const {
  // The member count first: nothing else is looked at (nor loaded) for a list over the bound.
  if (in.members_size() > kMaxStudyMembers) return api::StudySpecFromProto(in, limits_);
  if (!in.ensemble() && in.members_size() == 0) return api::StudySpecFromProto(in, limits_);
  // An ensemble study: its members must be in its dataset, checked (and, for `ensemble` without
  // numbers, filled in) before the study is stored, so that its id names them.
  if (in.dataset_id().empty() || IsGeneratedWeatherSpec(in.dataset_id())) {
    return InvalidArgument(
        "dataset_id \"%s\" is not an ensemble dataset; an ensemble study needs a dataset with "
        "members (ListDatasets lists them; docs/ensembles.md)",
        in.dataset_id());
  }
  auto dataset = routing_->cache()->GetDataset(in.dataset_id());
  if (!dataset.ok()) {
    return absl::Status(dataset.status().code(),
                        "dataset_id: " + std::string(dataset.status().message()));
  }
  v1::StudySpec resolved = in;
  const std::vector<DatasetMember>& all = (*dataset)->members();
  if (resolved.members_size() == 0) {
    for (const DatasetMember& m : all) resolved.add_members(m.number);
  }
  auto chosen =
      ChooseMembers(in.dataset_id(), all, {resolved.members().begin(), resolved.members().end()});
  if (!chosen.ok()) return chosen.status();
  return api::StudySpecFromProto(resolved, limits_);
}

StatusOr<std::vector<std::shared_ptr<const WeatherSource>>> StudyService::MemberWeather(
    const StudySpec& spec) const {
  std::vector<std::shared_ptr<const WeatherSource>> out;
  if (spec.members.empty()) return out;
  auto dataset = routing_->cache()->GetDataset(spec.weather);
  if (!dataset.ok()) {
    return absl::Status(dataset.status().code(),
                        "dataset_id: " + std::string(dataset.status().message()));
  }
  auto chosen = ChooseMembers(spec.weather, (*dataset)->members(), spec.members);
  if (!chosen.ok()) return chosen.status();
  // ChooseMembers keeps the numbers' order: the spec's (sorted), so index i is spec.members[i].
  for (const EnsembleMember& m : *chosen) out.push_back(m.weather);
  return out;
}

void StudyService::Spawn(std::function<void()> fn) {
  std::lock_guard lock(mu_);
  threads_.emplace_back(std::move(fn));
}

void StudyService::Shutdown() {
  std::vector<std::thread> threads;
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    for (CancelToken* t : active_) t->Cancel();
    for (auto& [id, bg] : background_) bg->token.Cancel();
    threads.swap(threads_);
  }
  cv_.notify_all();
  for (std::thread& t : threads) {
    if (t.joinable()) t.join();
  }
}

namespace {

// A run's progress as the wire has it.
void ProgressToProto(const StudyRunProgress& in, v1::StudyProgress* out) {
  out->set_done(in.done);
  out->set_total(in.total);
  out->set_departures_done(in.departures_done);
  out->set_departures_total(in.departures_total);
  out->set_rate_per_second(in.rate_per_second);
  out->set_eta_seconds(in.eta_seconds);
}

}  // namespace

// Where a server run's departures go: each solved one into the store, then (like the stored
// ones, replayed first) to the receiver as a result event and a progress event.
class StudyService::StreamSink : public StudyRunSink {
 public:
  StreamSink(StudyService* service, const StudySpec& spec, const std::string& id,
             const std::set<int32_t>& complete, bool progress_only, const Sink& sink)
      : service_(service),
        spec_(spec),
        id_(id),
        complete_(complete),
        progress_only_(progress_only),
        sink_(sink) {
    event_.set_study_id(id);
    event_.mutable_progress()->set_state("running");
  }

  StatusOr<std::map<int32_t, std::vector<StudySample>>> LoadStored(
      const std::vector<int32_t>& stored) override {
    auto samples = service_->store_->Load(id_, stored.front(), stored.back() + 1);
    if (!samples.ok()) {
      load_failed_ = true;
      return samples.status();
    }
    std::map<int32_t, std::vector<StudySample>> by_departure;
    for (StudySample& s : *samples) {
      if (complete_.count(s.departure)) by_departure[s.departure].push_back(std::move(s));
    }
    return by_departure;
  }
  bool Replayed(int32_t d, const std::vector<StudySample>& samples,
                const StudyRunProgress& progress) override {
    ProgressToProto(progress, event_.mutable_progress());
    service_->departures_from_store_.fetch_add(1);
    if (!progress_only_) SendResult(d, samples, true);
    return receiver_;
  }
  bool Started(const StudyRunProgress& progress) override { return SendProgress(progress); }
  StatusOr<bool> Put(int32_t /*d*/, const std::vector<StudySample>& samples) override {
    auto put = service_->store_->Put(id_, samples);
    if (!put.ok()) return put.status();
    return true;
  }
  bool Solved(int32_t d, const std::vector<StudySample>& samples, bool /*counted*/,
              const StudyRunProgress& progress) override {
    service_->departures_solved_.fetch_add(1);
    service_->solves_.fetch_add(AttemptedSolves(samples, spec_.ladder_nm.size()));
    if (!progress_only_) SendResult(d, samples, false);
    return SendProgress(progress);
  }

  // The last progress event, in `state`.
  void Finish(const StudyRunProgress& progress, const char* state) {
    event_.mutable_progress()->set_state(state);
    SendProgress(progress);
  }
  // LoadStored failed (the run then ends without a last event).
  bool load_failed() const { return load_failed_; }

 private:
  bool SendResult(int32_t d, const std::vector<StudySample>& samples, bool stored) {
    v1::StudyEvent e;
    e.set_study_id(id_);
    v1::StudyDepartureResult* r = e.mutable_result();
    r->set_departure(d);
    if (stored) r->set_stored(true);
    for (const StudySample& s : samples) api::StudySampleToProto(spec_, s, r->add_samples());
    return Send(e);
  }
  bool SendProgress(const StudyRunProgress& progress) {
    ProgressToProto(progress, event_.mutable_progress());
    return Send(event_);
  }
  bool Send(const v1::StudyEvent& e) {
    if (receiver_ && !sink_(e)) receiver_ = false;
    return receiver_;
  }

  StudyService* service_;
  const StudySpec& spec_;
  const std::string& id_;
  const std::set<int32_t>& complete_;
  bool progress_only_;
  const Sink& sink_;
  v1::StudyEvent event_;  // the progress event, kept between sends
  bool receiver_ = true;
  bool load_failed_ = false;
};

StatusOr<StudyDepartureSolver> StudyService::DepartureSolver(const StudySpec& spec,
                                                             const std::string& id) {
  // What every solve shares.
  auto polar = routing_->cache()->GetPolar(spec.polar);
  if (!polar.ok()) {
    return absl::Status(polar.status().code(),
                        "polar_id: " + std::string(polar.status().message()));
  }
  auto region = routing_->router().Region(StudyRouteRequest(spec, 0, 0));
  if (!region.ok()) return region.status();
  std::string dataset_version;
  auto weather =
      routing_->Weather(spec.weather, *region, spec.schedule.from_hours, &dataset_version);
  if (!weather.ok()) return weather.status();
  // The version solved on, recorded before any result (a refreshed alias may name another one
  // on a later run: both are kept).
  if (Status s = store_->AddDatasetVersion(id, dataset_version); !s.ok()) return s;
  std::shared_ptr<const Polar> polar_ptr = polar->polar;
  std::shared_ptr<const WeatherSource> weather_ptr = *weather;
  auto members = MemberWeather(spec);
  if (!members.ok()) return members.status();
  StudyContext ctx{polar_ptr.get(), weather_ptr.get(), &routing_->router(), 1, {}};
  for (const auto& m : *members) ctx.member_weather.push_back(m.get());
  // The solver keeps the polar and weather alive while any job holds it.
  return StudyDepartureSolver(
      [spec, ctx, polar_ptr, weather_ptr, member_ptrs = std::move(*members)](
          int32_t d, const CancelToken& cancel) {
        return SolveStudyDeparture(spec, d, ctx, &cancel);
      });
}

absl::Status StudyService::Execute(const StudySpec& spec, const std::string& id,
                                   std::vector<int32_t> departures, bool progress_only,
                                   const CancelToken* cancel, const Sink& sink) {
  const int64_t nd = DepartureCount(spec.schedule);
  if (departures.empty()) {
    for (int64_t d = 0; d < nd; ++d) departures.push_back(int32_t(d));
  }
  std::sort(departures.begin(), departures.end());
  departures.erase(std::unique(departures.begin(), departures.end()), departures.end());
  if (departures.front() < 0 || departures.back() >= nd) {
    return InvalidArgument("departure index %d is outside the schedule; allowed: 0 to %d",
                           departures.front() < 0 ? departures.front() : departures.back(), nd - 1);
  }
  CancelToken local;
  {
    std::lock_guard lock(mu_);
    if (stopping_) return absl::UnavailableError("the server is shutting down");
    active_.push_back(&local);
  }
  struct Unregister {
    StudyService* s;
    CancelToken* t;
    ~Unregister() {
      std::lock_guard lock(s->mu_);
      s->active_.erase(std::remove(s->active_.begin(), s->active_.end(), t), s->active_.end());
    }
  } unregister{this, &local};

  auto solve = DepartureSolver(spec, id);
  if (!solve.ok()) return solve.status();
  // Departures already stored go out first, from the store; the rest on the pool, at most
  // `workers_` departures at a time.
  auto complete = store_->CompleteDepartures(id, int(SamplesPerDeparture(spec)));
  if (!complete.ok()) return complete.status();
  const StudyRunPlan plan = PlanStudyRun(spec, departures, *complete);
  StreamSink stream(this, spec, id, *complete, progress_only, sink);
  StudyPoolExecutor executor(pool_, workers_, std::move(*solve), [this] {
    std::lock_guard lock(mu_);
    return stopping_;
  });
  // The run stops on the caller's cancel, and on this service's (Shutdown) through `local`.
  const StudyRunOutcome outcome = RunStudyPlan(plan, executor, stream, {cancel, &local});
  if (!outcome.failure.ok()) {
    if (!stream.load_failed()) stream.Finish(outcome.progress, "failed");
    return outcome.failure;
  }
  if (!outcome.complete) {
    bool stop;
    {
      std::lock_guard lock(mu_);
      stop = stopping_;
    }
    stream.Finish(outcome.progress, "cancelled");
    if (stop) return absl::UnavailableError("the server shut down before the study finished");
    if (cancel && cancel->DeadlinePassed()) {
      return absl::DeadlineExceededError("the deadline passed before the study finished");
    }
    return absl::CancelledError("the study run was cancelled; what was solved is stored");
  }
  stream.Finish(outcome.progress, "done");
  return absl::OkStatus();
}

Status StudyService::Create(const StudySpec& spec, const std::string& id, const std::string& origin,
                            const std::string& state) {
  v1::StudySpec normalised;
  api::StudySpecToProto(spec, &normalised);
  StudyRow row;
  row.id = id;
  row.spec_json = api::ProtoToJson(normalised);
  row.origin = origin;
  row.state = state;
  return store_->CreateIfAbsent(row).status();
}

absl::Status StudyService::RunShard(const v1::RunStudyRequest& request, const CancelToken* cancel,
                                    const Sink& sink) {
  auto spec = ParseSpec(request.spec());
  if (!spec.ok()) return spec.status();
  const std::string id = StudyId(*spec);
  const int64_t nd = DepartureCount(spec->schedule);
  for (int32_t d : request.departures()) {
    if (d < 0 || d >= nd) {
      return InvalidArgument("departure index %d is outside the schedule; allowed: 0 to %d", d,
                             nd - 1);
    }
  }
  if (Status s = Create(*spec, id, "shard", "running"); !s.ok()) return s;
  std::vector<int32_t> departures(request.departures().begin(), request.departures().end());
  return Execute(*spec, id, departures, request.progress_only(), cancel, sink);
}

StatusOr<StudyService::Loaded> StudyService::Load(const std::string& id) const {
  if (id.size() != 32 || id.find_first_not_of("0123456789abcdef") != std::string::npos) {
    return InvalidArgument("study id '%s' is not allowed; it is 32 lower-case hex digits", id);
  }
  auto row = store_->Get(id);
  if (!row.ok()) return row.status();
  auto spec = api::StudySpecFromStoredJson(row->spec_json);
  if (!spec.ok()) return spec.status();
  return Loaded{*spec, *row};
}

void StudyService::FillStudy(const StudySpec& spec, const StudyRow& row, v1::Study* out) {
  out->set_id(row.id);
  api::StudySpecToProto(spec, out->mutable_spec());
  *out->mutable_created() = TimeUtil::MillisecondsToTimestamp(row.created_unix_ms);
  *out->mutable_updated() = TimeUtil::MillisecondsToTimestamp(row.updated_unix_ms);
  out->set_error(row.error);
  out->set_dataset_version(row.dataset_version);
  std::shared_ptr<Background> bg;
  {
    std::lock_guard lock(mu_);
    auto it = background_.find(row.id);
    if (it != background_.end()) bg = it->second;
  }
  bool live = false;
  if (bg) {
    std::lock_guard lock(bg->mu);
    if (!bg->finished && bg->progress.total() > 0) {
      *out->mutable_progress() = bg->progress;
      live = true;
    }
  }
  if (!live) *out->mutable_progress() = StoredProgress(spec, row);
  for (const char* name :
       {"vt_vs_factor", "nondim_vs_factor", "nondim_sd_vs_factor", "gci_vs_vt", "vt_vs_dn"}) {
    out->add_figures(name);
  }
  if (!spec.members.empty()) out->add_figures("arrival_by_departure");
}

v1::StudyProgress StudyService::StoredProgress(const StudySpec& spec, const StudyRow& row) {
  v1::StudyProgress p;
  const int64_t departures = DepartureCount(spec.schedule);
  p.set_total(PlannedSolves(spec));  // saturated: a stored spec may be one that fails checks
  p.set_departures_total(departures);
  if (auto n = store_->CountSolves(row.id, int64_t(spec.ladder_nm.size())); n.ok()) {
    p.set_done(*n);
    p.set_total(std::max(p.total(), *n));
  }
  if (auto c = store_->CompleteDepartures(row.id, int(SamplesPerDeparture(spec))); c.ok()) {
    p.set_departures_done(int64_t(c->size()));
  }
  p.set_state(row.origin == "shard" ? (p.departures_done() == departures ? "done" : "partial")
                                    : row.state);
  return p;
}

StatusOr<v1::Study> StudyService::Start(const v1::StudySpec& request) {
  auto spec = ParseSpec(request);
  if (!spec.ok()) return spec.status();
  const std::string id = StudyId(*spec);
  if (Status s = Create(*spec, id, "server", "queued"); !s.ok()) return s;
  auto loaded = store_->Get(id);
  if (!loaded.ok()) return loaded.status();
  if (loaded->origin != "server") {
    // The same spec was stored as shards for a client: it becomes a server study now (and so
    // resumes after a restart like the others).
    if (Status s = store_->SetOrigin(id, "server"); !s.ok()) return s;
  }
  if (loaded->state != "done") {
    if (Status s = store_->SetState(id, "running"); !s.ok()) return s;
    StartBackground(*spec, id);
  }
  return Get(id, "");
}

// A background run's events to its followers. Results go to them as they come; progress is the
// study's, from the store (so it counts every replica's chunks), in state "running" until the
// last chunk is finished. The store is asked at most every kStoredProgressEvery (its counts scan
// the study's rows); in between, the departures solved here since are added to its answer. Rate
// and ETA are this run's, over every chunk it solved.
class StudyService::Fanout {
 public:
  Fanout(StudyService* service, const StudySpec& spec, const StudyRow* row, Background* bg)
      : service_(service),
        spec_(spec),
        row_(row),
        bg_(bg),
        ladder_(int64_t(spec.ladder_nm.size())) {}

  // Always true: a background run goes on without followers.
  bool Send(const v1::StudyEvent& in) {
    v1::StudyEvent e = in;
    if (e.has_result() && !e.result().stored()) {  // stored just before it was sent
      ++departures_here_;
      for (const v1::StudySample& sample : e.result().samples()) {
        solves_here_ += sample.grids_size() > 0 ? sample.grids_size() : ladder_;
      }
    }
    if (e.has_progress()) *e.mutable_progress() = Progress();
    std::lock_guard lock(bg_->mu);
    if (e.has_progress()) bg_->progress = e.progress();
    for (auto it = bg_->followers.begin(); it != bg_->followers.end();) {
      it = it->second(e) ? std::next(it) : bg_->followers.erase(it);
    }
    return true;
  }

 private:
  v1::StudyProgress Progress() {
    const auto now = Clock::now();
    if (!valid_ || row_->state != "running" || now - at_ >= kStoredProgressEvery) {
      valid_ = true;
      at_ = now;
      stored_ = service_->StoredProgress(spec_, *row_);
      solves_ = solves_here_;
      departures_ = departures_here_;
    }
    v1::StudyProgress p = stored_;
    p.set_done(p.done() + solves_here_ - solves_);
    p.set_departures_done(
        std::min(p.departures_total(), p.departures_done() + departures_here_ - departures_));
    // Never backwards, even when a read of the store fails (its counts are then absent).
    p.set_done(std::max(p.done(), last_done_));
    p.set_departures_done(std::max(p.departures_done(), last_departures_done_));
    last_done_ = p.done();
    last_departures_done_ = p.departures_done();
    p.set_total(std::max(p.total(), p.done()));
    const double seconds = std::chrono::duration<double>(now - run_started_).count();
    if (solves_here_ > 0 && seconds > 0) {
      p.set_rate_per_second(double(solves_here_) / seconds);
      if (p.state() == "running") {
        p.set_eta_seconds(double(p.total() - p.done()) / p.rate_per_second());
      }
    }
    return p;
  }

  StudyService* service_;
  const StudySpec& spec_;
  const StudyRow* row_;
  Background* bg_;
  const int64_t ladder_;
  const Clock::time_point run_started_ = Clock::now();
  int64_t solves_here_ = 0, departures_here_ = 0;
  // The view of the store: when it was read, what it said, and what was solved here by then.
  bool valid_ = false;
  Clock::time_point at_;
  v1::StudyProgress stored_;
  int64_t solves_ = 0, departures_ = 0;
  int64_t last_done_ = 0, last_departures_done_ = 0;  // the last progress sent
};

void StudyService::StartBackground(const StudySpec& spec, const std::string& id) {
  std::shared_ptr<Background> bg;
  {
    std::lock_guard lock(mu_);
    if (stopping_) return;
    auto it = background_.find(id);
    if (it != background_.end()) {
      std::lock_guard bl(it->second->mu);
      if (!it->second->finished) return;  // already running
    }
    bg = std::make_shared<Background>();
    background_[id] = bg;
  }
  Spawn([this, spec, id, bg] {
    StudyRow row;
    row.id = id;
    row.origin = "server";
    row.state = "running";
    Fanout fanout_to(this, spec, &row, bg.get());
    auto fanout = [&fanout_to](const v1::StudyEvent& e) { return fanout_to.Send(e); };
    const int64_t departures = DepartureCount(spec.schedule);
    absl::Status s;
    bool done = false;
    try {
      while (!bg->token.IsCancelled()) {
        auto chunk = store_->ClaimChunk(id, int32_t(departures), ChunkDepartures(departures),
                                        owner_, lease_ms_);
        if (!chunk.ok()) {
          s = chunk.status();
          break;
        }
        if (!chunk->has_value()) {  // every chunk finished, or held by live replicas
          auto complete = store_->MarkDoneIfComplete(id);
          if (!complete.ok()) s = complete.status();
          done = complete.ok() && *complete;
          break;
        }
        s = RunChunk(spec, id, **chunk, bg.get(), fanout);
        if (!s.ok()) break;
      }
    } catch (const std::exception& e) {
      // Marked failed below: a study that throws must not resume (and throw) at every start.
      s = absl::InternalError(
          absl::StrFormat("the study stopped on an internal error: %s", e.what()));
    }
    bool stop;
    {
      std::lock_guard lock(mu_);
      stop = stopping_;
    }
    if (done) {
      row.state = "done";
      v1::StudyEvent e;
      e.set_study_id(id);
      e.mutable_progress()->set_state("done");
      fanout(e);
    } else if (absl::IsCancelled(s) || absl::IsUnavailable(s) || stop || s.ok()) {
      // Cancelled (here or through another replica, whose Cancel set the state), the lease
      // lost, the database unreachable or the server stopping: the state stays as it is, and a
      // running study is taken again (here by the poll, or by another replica).
      if (!s.ok() && !absl::IsCancelled(s)) {
        spdlog::warn("study {}: {}", id, std::string(s.message()));
      }
    } else {
      spdlog::error("study {}: {}", id, std::string(s.message()));
      (void)store_->SetState(id, "failed", std::string(s.message()));
    }
    std::lock_guard lock(bg->mu);
    bg->finished = true;
    bg->followers.clear();
    bg->cv.notify_all();
  });
}

absl::Status StudyService::RunChunk(const StudySpec& spec, const std::string& id,
                                    const StudyChunk& chunk, Background* bg, const Sink& sink) {
  CancelToken token;
  std::mutex mu;
  std::condition_variable cv;
  bool finished = false;
  // The keeper: passes a cancel of the study on at once, and renews the lease every third of
  // its period; a lease lost (taken by another replica after an expiry) or a study no longer
  // running (cancelled through any replica) stops the chunk.
  std::thread keeper([&] {
    const auto renew_every = std::chrono::milliseconds(lease_ms_ / 3);
    auto next = Clock::now() + renew_every;
    std::unique_lock lock(mu);
    while (!finished) {
      cv.wait_for(lock, std::chrono::milliseconds(50));
      if (finished) break;
      if (bg->token.IsCancelled()) token.Cancel();
      if (Clock::now() < next) continue;
      next = Clock::now() + renew_every;
      lock.unlock();
      auto kept = store_->RenewChunk(id, chunk.chunk, owner_, lease_ms_);
      lock.lock();
      if (!kept.ok()) {
        spdlog::warn("study {}: renewing the lease of chunk {}: {}", id, chunk.chunk,
                     std::string(kept.status().message()));
      } else if (!*kept) {
        spdlog::info("study {}: chunk {} is no longer ours (cancelled or taken over); stopping", id,
                     chunk.chunk);
        token.Cancel();
      }
    }
  });
  std::vector<int32_t> departures;
  for (int32_t d = chunk.begin; d < chunk.end; ++d) departures.push_back(d);
  absl::Status s = absl::InternalError("not run");
  try {
    s = departures.empty() ? absl::OkStatus() : Execute(spec, id, departures, false, &token, sink);
  } catch (...) {
    {
      std::lock_guard lock(mu);
      finished = true;
    }
    cv.notify_all();
    keeper.join();
    throw;
  }
  {
    std::lock_guard lock(mu);
    finished = true;
  }
  cv.notify_all();
  keeper.join();
  if (s.ok()) return store_->FinishChunk(id, chunk.chunk, owner_);
  // Not finished: another replica (or this one, later) may claim it at once.
  (void)store_->ReleaseChunk(id, chunk.chunk, owner_);
  return s;
}

absl::Status StudyService::Follow(const v1::RunStudyRequest& request, const CancelToken* cancel,
                                  const Sink& sink) {
  auto study = Start(request.spec());
  if (!study.ok()) return study.status();
  const std::string id = study->id();
  std::shared_ptr<Background> bg;
  {
    std::lock_guard lock(mu_);
    auto it = background_.find(id);
    if (it != background_.end()) bg = it->second;
  }
  if (!bg) {  // done before: stream what is stored
    return RunShard(request, cancel, sink);
  }
  auto alive = std::make_shared<std::atomic<bool>>(true);
  int me;
  {
    std::lock_guard lock(bg->mu);
    if (bg->finished) return RunShard(request, cancel, sink);
    me = bg->next_follower++;
    const bool progress_only = request.progress_only();
    bg->followers[me] = [sink, alive, progress_only](const v1::StudyEvent& e) {
      if (progress_only && e.has_result()) return true;
      if (!sink(e)) {
        alive->store(false);
        return false;
      }
      return true;
    };
  }
  std::unique_lock lock(bg->mu);
  while (!bg->finished && alive->load() && !(cancel && cancel->IsCancelled())) {
    bg->cv.wait_for(lock, std::chrono::milliseconds(100));
  }
  bg->followers.erase(me);
  const bool finished = bg->finished;
  lock.unlock();
  if (!finished) return absl::CancelledError("stopped following; the study goes on");
  auto row = store_->Get(id);
  // Finished here while other replicas hold the study's last chunks: follow it in the store.
  while (row.ok() && row->state == "running" && !(cancel && cancel->IsCancelled())) {
    {
      std::unique_lock wait(mu_);
      if (cv_.wait_for(wait, std::chrono::milliseconds(250), [&] { return stopping_; })) break;
    }
    row = store_->Get(id);
    if (!row.ok()) break;
    auto spec = api::StudySpecFromStoredJson(row->spec_json);
    if (!spec.ok()) break;
    v1::StudyEvent e;
    e.set_study_id(id);
    *e.mutable_progress() = StoredProgress(*spec, *row);
    if (!sink(e)) return absl::CancelledError("stopped following; the study goes on");
  }
  if (row.ok() && row->state == "failed") return absl::InternalError(row->error);
  if (row.ok() && row->state == "cancelled") return absl::CancelledError("the study was cancelled");
  if (row.ok() && row->state == "running") {
    return absl::UnavailableError("the server shut down; the study resumes at its next start");
  }
  return absl::OkStatus();
}

StatusOr<v1::Study> StudyService::Cancel(const std::string& id) {
  auto loaded = Load(id);
  if (!loaded.ok()) return loaded.status();
  std::shared_ptr<Background> bg;
  {
    std::lock_guard lock(mu_);
    auto it = background_.find(id);
    if (it != background_.end()) bg = it->second;
  }
  if (bg) bg->token.Cancel();
  if (!Terminal(loaded->row.state)) (void)store_->SetState(id, "cancelled");
  if (bg) {
    std::unique_lock lock(bg->mu);
    bg->cv.wait_for(lock, std::chrono::seconds(10), [&] { return bg->finished; });
  }
  return Get(id, "");
}

StatusOr<std::shared_ptr<const StudyService::Computed>> StudyService::Results(
    const std::string& id, const Loaded& loaded) {
  {
    std::lock_guard lock(mu_);
    auto it = computed_.find(id);
    if (it != computed_.end() && it->second->updated_unix_ms == loaded.row.updated_unix_ms) {
      return it->second;
    }
  }
  auto samples = store_->Load(id);
  if (!samples.ok()) return samples.status();
  auto computed = std::make_shared<Computed>();
  computed->updated_unix_ms = loaded.row.updated_unix_ms;
  if (loaded.spec.members.empty()) {
    computed->stats = ComputeStudyStatistics(loaded.spec, *samples);
  } else {
    // The deterministic statistics are the control member's (index 0: the lowest number).
    computed->stats = ComputeStudyStatistics(loaded.spec, MemberSamples(*samples, 0));
    computed->ensemble = ComputeEnsembleStudyStatistics(loaded.spec, *samples);
  }
  computed->samples = std::move(*samples);
  std::lock_guard lock(mu_);
  computed_[id] = computed;
  return std::shared_ptr<const Computed>(computed);
}

StatusOr<v1::Study> StudyService::Get(const std::string& id, const std::string& view) {
  if (!view.empty() && view != "full" && view != "summary") {
    return InvalidArgument("view '%s' is not allowed; use \"summary\" (default) or \"full\"", view);
  }
  auto loaded = Load(id);
  if (!loaded.ok()) return loaded.status();
  v1::Study out;
  FillStudy(loaded->spec, loaded->row, &out);
  auto results = Results(id, *loaded);
  if (!results.ok()) return results.status();
  api::StudyStatisticsToProto((*results)->stats, view == "full", out.mutable_statistics());
  if (!loaded->spec.members.empty()) {
    api::EnsembleStatisticsToProto((*results)->ensemble, view == "full",
                                   out.mutable_statistics()->mutable_ensemble());
  }
  return out;
}

absl::Status StudyService::List(v1::ListStudiesResponse* out) {
  auto rows = store_->List();
  if (!rows.ok()) return rows.status();
  for (const StudyRow& row : *rows) {
    auto spec = api::StudySpecFromStoredJson(row.spec_json);
    if (!spec.ok()) continue;
    FillStudy(*spec, row, out->add_studies());
  }
  return absl::OkStatus();
}

absl::Status StudyService::ListResults(const v1::ListStudyResultsRequest& in,
                                       v1::ListStudyResultsResponse* out) {
  auto loaded = Load(in.id());
  if (!loaded.ok()) return loaded.status();
  const int page = in.page_size() == 0 ? 50 : in.page_size();
  if (page < 1 || page > 500) {
    return InvalidArgument("page_size %d is not allowed; use 1 to 500 (default 50)", page);
  }
  int32_t begin = 0;
  if (!in.page_token().empty() && !absl::SimpleAtoi(in.page_token(), &begin)) {
    return InvalidArgument("page_token '%s' is not one this server gave", in.page_token());
  }
  const int32_t nd = int32_t(DepartureCount(loaded->spec.schedule));
  const int32_t end = std::min<int64_t>(nd, int64_t(begin) + page);
  auto samples = store_->Load(in.id(), begin, end);
  if (!samples.ok()) return samples.status();
  for (const StudySample& s : *samples) {
    if (out->results_size() == 0 || out->results().rbegin()->departure() != s.departure) {
      v1::StudyDepartureResult* r = out->add_results();
      r->set_departure(s.departure);
      r->set_stored(true);
    }
    api::StudySampleToProto(loaded->spec, s, out->mutable_results()->rbegin()->add_samples());
  }
  if (end < nd) out->set_next_page_token(std::to_string(end));
  return absl::OkStatus();
}

StatusOr<std::string> StudyService::Figure(const std::string& id, const std::string& name,
                                           const std::string& ext) {
  if (ext != "svg" && ext != "csv") {
    return InvalidArgument("figure format '%s' is not allowed; use .svg or .csv", ext);
  }
  auto loaded = Load(id);
  if (!loaded.ok()) return loaded.status();
  auto results = Results(id, *loaded);
  if (!results.ok()) return results.status();
  const std::vector<StudySample>& samples = (*results)->samples;
  const StudyStatistics& stats = (*results)->stats;
  if (ext == "csv") {
    if (name == "results") return StudyResultsCsv(loaded->spec, samples);
    if (name == "departures") return StudyDeparturesCsv(stats);
    if (name == "factors") return StudyFactorsCsv(stats);
    if (name == "summary") return StudySummaryCsv(stats);
  }
  const bool ensemble = !loaded->spec.members.empty();
  if (ensemble) {
    const EnsembleStudyStatistics& e = (*results)->ensemble;
    if (ext == "csv" && name == "ranking") return EnsembleRankingCsv(e);
    if (ext == "csv" && name == "members") return EnsembleMembersCsv(e);
    if (ext == "csv" && name == "budget") return EnsembleBudgetCsv(e);
    if (name == "arrival_by_departure") {
      StudyFigure f = EnsembleArrivalFigure(loaded->spec, e);
      return ext == "svg" ? std::move(f.svg) : std::move(f.csv);
    }
  }
  // An ensemble study's deterministic figures are the control member's.
  const std::vector<StudySample> control = ensemble ? MemberSamples(samples, 0) : samples;
  for (StudyFigure& f : MakeStudyFigures(loaded->spec, stats, control)) {
    if (f.name == name) return ext == "svg" ? std::move(f.svg) : std::move(f.csv);
  }
  return absl::NotFoundError(absl::StrFormat(
      "there is no figure '%s'; figures: vt_vs_factor, nondim_vs_factor, nondim_sd_vs_factor, "
      "gci_vs_vt, vt_vs_dn%s (.svg or .csv), tables: results, departures, factors, summary%s "
      "(.csv)",
      name, ensemble ? ", arrival_by_departure" : "",
      ensemble ? ", ranking, members, budget" : ""));
}

void StudyService::ResumeAll() {
  // A SQLite store is this process's alone: the leases in it are those of the process before,
  // which may have been killed before it could give them up.
  if (std::string(store_->backend()) == "sqlite") {
    if (Status s = store_->ReleaseAllLeases(); !s.ok()) {
      spdlog::warn("studies: {}", std::string(s.message()));
    }
  }
  auto rows = store_->List();
  if (!rows.ok()) {
    spdlog::error("studies: {}", std::string(rows.status().message()));
    return;
  }
  for (const StudyRow& row : *rows) {
    if (row.origin != "server" || Terminal(row.state)) continue;
    auto loaded = Load(row.id);
    Status check = loaded.ok() ? api::CheckStoredStudySpec(loaded->spec) : loaded.status();
    if (!check.ok()) {
      // Marked failed, not resumed: a spec that an older version accepted may not be safe to
      // run, and resuming it at every start could crash-loop the server.
      spdlog::error("study {}: not resumed: {}", row.id, std::string(check.message()));
      (void)store_->SetState(row.id, "failed", std::string(check.message()));
      continue;
    }
    spdlog::info("study {}: resuming", row.id);
    if (row.state != "running") (void)store_->SetState(row.id, "running");
    StartBackground(loaded->spec, row.id);
  }
  Spawn([this] { Poll(); });
}

void StudyService::Poll() {
  const auto every = std::chrono::milliseconds(std::clamp<int64_t>(lease_ms_ / 2, 100, 10'000));
  while (true) {
    {
      std::unique_lock lock(mu_);
      if (cv_.wait_for(lock, every, [&] { return stopping_; })) return;
    }
    auto ids = store_->StudiesToTake();
    if (!ids.ok()) {
      spdlog::warn("studies: looking for work: {}", std::string(ids.status().message()));
      continue;
    }
    for (const std::string& id : *ids) {
      {
        std::lock_guard lock(mu_);
        auto it = background_.find(id);
        if (it != background_.end()) {
          std::lock_guard bl(it->second->mu);
          if (!it->second->finished) continue;  // running here
        }
      }
      auto loaded = Load(id);
      if (!loaded.ok() || !api::CheckStoredStudySpec(loaded->spec).ok()) continue;
      spdlog::info("study {}: taking over its unclaimed chunks", id);
      StartBackground(loaded->spec, id);
    }
  }
}

}  // namespace wxroute::server
