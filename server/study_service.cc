#include "server/study_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <deque>
#include <map>
#include <random>
#include <set>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "api/study_convert.h"
#include "core/ensemble/ensemble.h"
#include "core/study/study_ensemble.h"
#include "core/study/study_figures.h"
#include "core/study/study_stats.h"
#include "core/weather/weather_spec.h"
#include "google/protobuf/util/time_util.h"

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

absl::Status StudyService::Execute(const StudySpec& spec, const std::string& id,
                                   std::vector<int32_t> departures, bool progress_only,
                                   const CancelToken* cancel, const Sink& sink) {
  const int64_t nd = DepartureCount(spec.schedule);
  // The samples of one departure: every member's factors.
  const int nf = int(SamplesPerDeparture(spec));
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
  std::vector<std::shared_ptr<const WeatherSource>> member_ptrs = std::move(*members);

  v1::StudyEvent progress_event;
  progress_event.set_study_id(id);
  v1::StudyProgress& progress = *progress_event.mutable_progress();
  progress.set_total(int64_t(departures.size()) * nf * int64_t(spec.ladder_nm.size()));
  progress.set_departures_total(int64_t(departures.size()));
  progress.set_state("running");
  // One departure done: its solves (refinements beyond the ladder add to the total).
  const int64_t planned_per_departure = nf * int64_t(spec.ladder_nm.size());
  auto count_departure = [&](const std::vector<StudySample>& samples) {
    const int64_t n = AttemptedSolves(samples, spec.ladder_nm.size());
    progress.set_done(progress.done() + n);
    progress.set_total(progress.total() + std::max<int64_t>(0, n - planned_per_departure));
    progress.set_departures_done(progress.departures_done() + 1);
    return n;
  };
  bool receiver = true;
  auto send = [&](const v1::StudyEvent& e) {
    if (receiver && !sink(e)) {
      receiver = false;
      local.Cancel();
    }
  };

  // Departures already stored go out first, from the store.
  auto complete = store_->CompleteDepartures(id, nf);
  if (!complete.ok()) return complete.status();
  std::deque<int32_t> pending;
  std::vector<int32_t> stored;
  for (int32_t d : departures) {
    if (complete->count(d)) {
      stored.push_back(d);
    } else {
      pending.push_back(d);
    }
  }
  if (!stored.empty()) {
    auto samples = store_->Load(id, stored.front(), stored.back() + 1);
    if (!samples.ok()) return samples.status();
    std::map<int32_t, std::vector<StudySample>> by_departure;
    for (StudySample& s : *samples) {
      if (complete->count(s.departure)) by_departure[s.departure].push_back(std::move(s));
    }
    for (int32_t d : stored) {
      const auto& list = by_departure[d];
      count_departure(list);
      departures_from_store_.fetch_add(1);
      if (!progress_only) {
        v1::StudyEvent e;
        e.set_study_id(id);
        v1::StudyDepartureResult* r = e.mutable_result();
        r->set_departure(d);
        r->set_stored(true);
        for (const StudySample& s : list) api::StudySampleToProto(spec, s, r->add_samples());
        send(e);
      }
    }
  }
  send(progress_event);

  // The rest on the pool, at most `workers_` departures at a time.
  struct Pipe {
    std::mutex mu;
    std::condition_variable cv;
    std::deque<std::pair<int32_t, StatusOr<std::vector<StudySample>>>> completed;
  };
  auto pipe = std::make_shared<Pipe>();
  const auto started = Clock::now();
  int64_t solved_now = 0;
  int in_flight = 0;
  absl::Status failure = absl::OkStatus();
  while (true) {
    if (cancel && cancel->IsCancelled()) local.Cancel();
    while (!local.IsCancelled() && failure.ok() && in_flight < workers_ && !pending.empty()) {
      const int32_t d = pending.front();
      WorkerPool::Job job;
      StudyContext ctx{polar_ptr.get(), weather_ptr.get(), &routing_->router(), 1, {}};
      for (const auto& m : member_ptrs) ctx.member_weather.push_back(m.get());
      job.run = [pipe, spec, d, ctx, polar_ptr, weather_ptr, member_ptrs, token = &local] {
        // Every job reports back, whatever it throws: the loop below waits for each one.
        StatusOr<std::vector<StudySample>> result = absl::InternalError("not solved");
        try {
          result = SolveStudyDeparture(spec, d, ctx, token);
        } catch (const std::bad_alloc&) {
          result = absl::ResourceExhaustedError(
              absl::StrFormat("departure %d ran out of memory; use coarser grid spacings", d));
        } catch (const std::exception& e) {
          spdlog::error("study departure {} threw: {}", d, e.what());
          result = absl::InternalError(
              absl::StrFormat("departure %d failed with an internal error (logged)", d));
        }
        std::lock_guard lock(pipe->mu);
        pipe->completed.emplace_back(d, std::move(result));
        pipe->cv.notify_all();
      };
      job.on_drop = [pipe, d] {
        std::lock_guard lock(pipe->mu);
        pipe->completed.emplace_back(d, absl::UnavailableError("the server is shutting down"));
        pipe->cv.notify_all();
      };
      if (!pool_->TrySubmit(std::move(job))) {
        bool stop;
        {
          std::lock_guard lock(mu_);
          stop = stopping_;
        }
        if (stop) {
          failure = absl::UnavailableError("the server is shutting down");
          break;
        }
        break;  // the queue is full (route requests): try again after a short wait
      }
      pending.pop_front();
      ++in_flight;
    }
    if (in_flight == 0 && (pending.empty() || local.IsCancelled() || !failure.ok())) break;
    std::deque<std::pair<int32_t, StatusOr<std::vector<StudySample>>>> done;
    {
      std::unique_lock lock(pipe->mu);
      pipe->cv.wait_for(lock, std::chrono::milliseconds(50),
                        [&] { return !pipe->completed.empty(); });
      done.swap(pipe->completed);
    }
    for (auto& [d, result] : done) {
      --in_flight;
      if (!result.ok()) {
        if (!absl::IsCancelled(result.status()) && failure.ok()) failure = result.status();
        continue;  // not stored: solved again next time
      }
      auto put = store_->Put(id, *result);
      if (!put.ok()) {
        if (failure.ok()) failure = put.status();
        local.Cancel();
        continue;
      }
      const int64_t n = count_departure(*result);
      solved_now += n;
      departures_solved_.fetch_add(1);
      solves_.fetch_add(n);
      const double seconds = std::chrono::duration<double>(Clock::now() - started).count();
      if (seconds > 0) {
        progress.set_rate_per_second(double(solved_now) / seconds);
        progress.set_eta_seconds(double(progress.total() - progress.done()) /
                                 std::max(1e-9, progress.rate_per_second()));
      }
      if (!progress_only) {
        v1::StudyEvent e;
        e.set_study_id(id);
        v1::StudyDepartureResult* r = e.mutable_result();
        r->set_departure(d);
        for (const StudySample& s : *result) api::StudySampleToProto(spec, s, r->add_samples());
        send(e);
      }
      send(progress_event);
    }
  }
  if (!failure.ok()) {
    progress.set_state("failed");
    send(progress_event);
    return failure;
  }
  if (local.IsCancelled() || !pending.empty()) {
    bool stop;
    {
      std::lock_guard lock(mu_);
      stop = stopping_;
    }
    progress.set_state("cancelled");
    send(progress_event);
    if (stop) return absl::UnavailableError("the server shut down before the study finished");
    if (cancel && cancel->DeadlinePassed()) {
      return absl::DeadlineExceededError("the deadline passed before the study finished");
    }
    return absl::CancelledError("the study run was cancelled; what was solved is stored");
  }
  progress.set_state("done");
  progress.set_eta_seconds(0);
  send(progress_event);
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
    // Results go to the followers as they come; progress is the study's, from the store (so it
    // counts every replica's chunks), in state "running" until the last chunk is finished. The
    // store is asked at most every kStoredProgressEvery (its counts scan the study's rows); in
    // between, the departures solved here since are added to its answer. Rate and ETA are this
    // run's, over every chunk it solved.
    struct View {
      bool valid = false;
      Clock::time_point at;
      v1::StudyProgress stored;
      int64_t solves = 0, departures = 0;               // solved here when `stored` was read
      int64_t last_done = 0, last_departures_done = 0;  // the last progress sent
    };
    View view;
    int64_t solves_here = 0, departures_here = 0;
    const auto run_started = Clock::now();
    const int64_t ladder = int64_t(spec.ladder_nm.size());
    auto fanout = [&](const v1::StudyEvent& in) {
      v1::StudyEvent e = in;
      if (e.has_result() && !e.result().stored()) {  // stored just before it was sent
        ++departures_here;
        for (const v1::StudySample& sample : e.result().samples()) {
          solves_here += sample.grids_size() > 0 ? sample.grids_size() : ladder;
        }
      }
      if (e.has_progress()) {
        const auto now = Clock::now();
        if (!view.valid || row.state != "running" || now - view.at >= kStoredProgressEvery) {
          view.valid = true;
          view.at = now;
          view.stored = StoredProgress(spec, row);
          view.solves = solves_here;
          view.departures = departures_here;
        }
        v1::StudyProgress p = view.stored;
        p.set_done(p.done() + solves_here - view.solves);
        p.set_departures_done(std::min(p.departures_total(),
                                       p.departures_done() + departures_here - view.departures));
        // Never backwards, even when a read of the store fails (its counts are then absent).
        p.set_done(std::max(p.done(), view.last_done));
        p.set_departures_done(std::max(p.departures_done(), view.last_departures_done));
        view.last_done = p.done();
        view.last_departures_done = p.departures_done();
        p.set_total(std::max(p.total(), p.done()));
        const double seconds = std::chrono::duration<double>(now - run_started).count();
        if (solves_here > 0 && seconds > 0) {
          p.set_rate_per_second(double(solves_here) / seconds);
          if (p.state() == "running") {
            p.set_eta_seconds(double(p.total() - p.done()) / p.rate_per_second());
          }
        }
        *e.mutable_progress() = p;
      }
      std::lock_guard lock(bg->mu);
      if (e.has_progress()) bg->progress = e.progress();
      for (auto it = bg->followers.begin(); it != bg->followers.end();) {
        it = it->second(e) ? std::next(it) : bg->followers.erase(it);
      }
      return true;  // a background run goes on without followers
    };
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
