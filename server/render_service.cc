#include "server/render_service.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "core/atlas.h"
#include "core/bake_report.h"
#include "core/direct_light.h"
#include "core/image_io.h"
#include "core/job_spec.h"
#include "core/radiosity_solver.h"
#include "core/scene_files.h"
#include "server/convert.h"
#include "worker/trace/render.h"

namespace rad {
namespace fs = std::filesystem;
using nlohmann::json;
namespace pb = radiosity::v1;

namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

constexpr const char* kGather = "gather";
constexpr const char* kTile = "trace_tile";
constexpr const char* kNoop = "noop";

// Points per gather task: at least two tasks per baker that was connected when the bake
// started, otherwise tasks of about 256 points (fewer, larger GL batches), never under 32
// points nor over 256 tasks per list. Depends only on the list's length and that recorded
// worker count (persisted with the job), so a replay after a restart makes the same tasks.
size_t GatherChunk(size_t n, int bakers) {
  const size_t by_size = (n + 255) / 256;
  const size_t most = std::max<size_t>(1, std::min<size_t>(256, (n + 31) / 32));
  const size_t tasks =
      std::clamp<size_t>(std::max<size_t>(by_size, 2 * std::max(0, bakers)), 1, most);
  return (n + tasks - 1) / tasks;
}

json FilesJson(const std::vector<std::pair<std::string, BlobDigest>>& files) {
  json a = json::array();
  for (const auto& [name, d] : files) a.push_back({name, d.sha256, d.size_bytes});
  return a;
}

std::vector<std::pair<std::string, BlobDigest>> FilesFromJson(const json& a) {
  std::vector<std::pair<std::string, BlobDigest>> out;
  for (const json& e : a)
    out.push_back({e[0].get<std::string>(), {e[1].get<std::string>(), e[2].get<int64_t>()}});
  return out;
}

absl::Status Named(const absl::Status& st, const std::string& prefix_to_strip) {
  if (st.ok()) return st;
  return absl::Status(st.code(), absl::StrReplaceAll(st.message(), {{prefix_to_strip, ""}}));
}

}  // namespace

// The solve's Gatherer on the server: each gather list becomes tasks on baker workers.
class RenderService::TaskGatherer final : public Gatherer {
 public:
  TaskGatherer(RenderService* s, std::string job, BlobDigest context, const Scene& scene,
               int bakers, int64_t* cursor)
      : s_(s),
        job_(std::move(job)),
        context_(std::move(context)),
        direct_(scene, 4096),
        bakers_(bakers),
        cursor_(cursor) {}

  absl::Status SetLightmap(const Lightmap& h) override {
    auto d = s_->blobs_->Put(PackLightmap(h));
    if (!d.ok()) return d.status();
    lightmap_ = *d;
    return absl::OkStatus();
  }

  absl::Status Gather(const std::vector<GatherPoint>& points,
                      std::vector<GatherValue>* out) override {
    const size_t chunk = GatherChunk(points.size(), bakers_);
    std::vector<std::string> payloads;
    std::vector<size_t> counts;
    for (size_t first = 0; first < points.size(); first += chunk) {
      const size_t n = std::min(chunk, points.size() - first);
      pb::GatherTask t;
      *t.mutable_context() = ToProto(context_);
      *t.mutable_lightmap() = ToProto(lightmap_);
      t.set_points(PackPoints(points, first, n));
      payloads.push_back(t.SerializeAsString());
      counts.push_back(n);
    }
    const int64_t total = static_cast<int64_t>(points.size());
    auto results = s_->RunTaskGroup(job_, cursor_, kGather, payloads, [&](int64_t done, int64_t) {
      int64_t texels = 0;
      for (int64_t i = 0; i < done && i < static_cast<int64_t>(counts.size()); ++i)
        texels += static_cast<int64_t>(counts[i]);
      s_->UpdateProgress(job_, [&](pb::Progress* p) {
        p->set_texels_done(texels);
        p->set_texels_total(total);
      });
    });
    if (!results.ok()) return results.status();
    out->clear();
    out->reserve(points.size());
    for (size_t i = 0; i < results->size(); ++i) {
      pb::GatherResult r;
      if (!r.ParseFromString((*results)[i]))
        return absl::DataLossError("a gather result does not parse (worker bug)");
      auto v = UnpackValues(r.values(), counts[i]);
      if (!v.ok()) return v.status();
      s_->hemicubes_ += static_cast<int64_t>(counts[i]);
      out->insert(out->end(), v->begin(), v->end());
      chunks_drawn_ += r.chunks_drawn();
      chunks_culled_ += r.chunks_culled();
    }
    return absl::OkStatus();
  }

  std::string Renderer() const override { return "rad-baker serve workers"; }
  bool UnoccludedDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) override {
    return direct_.Evaluate(points, out);
  }
  int64_t chunks_drawn() const { return chunks_drawn_; }
  int64_t chunks_culled() const { return chunks_culled_; }

 private:
  RenderService* s_;
  std::string job_;
  BlobDigest context_, lightmap_;
  AnalyticDirectLight direct_;
  int bakers_;
  int64_t* cursor_;
  int64_t chunks_drawn_ = 0, chunks_culled_ = 0;
};

absl::StatusOr<std::unique_ptr<RenderService>> RenderService::Create(const ServiceOptions& o) {
  std::unique_ptr<RenderService> s(new RenderService(o));
  s->options_.limits.confine_to_directory = true;
  std::error_code ec;
  fs::create_directories(fs::path(o.data_dir) / "jobs", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(o.data_dir, ": ", ec.message()));
  JobStore::Options jo;
  jo.max_attempts = o.max_attempts;
  auto store = JobStore::Open((fs::path(o.data_dir) / "jobs.sqlite").string(), jo);
  if (!store.ok()) return store.status();
  s->store_ = *std::move(store);
  BlobStore::Options bo;
  bo.max_blob_bytes = o.max_upload_bytes;
  auto blobs = BlobStore::Open(o.data_dir, bo);
  if (!blobs.ok()) return blobs.status();
  s->blobs_ = *std::move(blobs);
  return s;
}

RenderService::~RenderService() { Shutdown(); }

void RenderService::Start() {
  if (auto n = store_->ReleaseAllLeases(); n.ok() && *n > 0)
    spdlog::info("event=resume released_leases={}", *n);
  auto jobs = store_->ListJobs();
  if (jobs.ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    for (const JobRecord& j : *jobs)
      if ((j.state == JobState::kQueued || j.state == JobState::kRunning) && !j.spec.empty()) {
        pending_.insert(j.id);
        if (!j.gl_renderer.empty()) pinned_[j.id] = j.gl_renderer;
        spdlog::info("event=resume job={} state={}", j.id, JobStateName(j.state));
      }
  }
  // Temporary submit directories of a crashed server.
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / "jobs", ec))
    if (e.path().filename().string().rfind("tmp-", 0) == 0) fs::remove_all(e.path(), ec);
  SchedulePlanners();
  background_ = std::thread([this] { BackgroundLoop(); });
}

void RenderService::Shutdown() {
  if (stopping_.exchange(true)) return;
  Notify();
  if (background_.joinable()) background_.join();
  std::map<std::string, std::thread> planners;
  std::vector<std::thread> finished;
  {
    std::lock_guard<std::mutex> lock(mu_);
    planners.swap(planners_);
    finished.swap(finished_planners_);
  }
  for (auto& [id, t] : planners)
    if (t.joinable()) t.join();
  for (auto& t : finished)
    if (t.joinable()) t.join();
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& t : finished_planners_)
    if (t.joinable()) t.join();
  finished_planners_.clear();
}

void RenderService::Notify() {
  version_.fetch_add(1);
  changed_.notify_all();
}

int RenderService::AddWorkListener(std::function<void()> f) {
  std::lock_guard<std::mutex> lock(listeners_mu_);
  listeners_[++next_listener_] = std::move(f);
  return next_listener_;
}

void RenderService::RemoveWorkListener(int id) {
  std::lock_guard<std::mutex> lock(listeners_mu_);
  listeners_.erase(id);
}

void RenderService::NotifyWork() {
  std::lock_guard<std::mutex> lock(listeners_mu_);
  for (auto& [id, f] : listeners_) f();
}

void RenderService::WaitForChange(uint64_t seen, double timeout_seconds) {
  std::unique_lock<std::mutex> lock(mu_);
  changed_.wait_for(lock, std::chrono::duration<double>(timeout_seconds),
                    [&] { return version_.load() != seen || stopping_.load(); });
}

std::string RenderService::JobDir(const std::string& job_id) const {
  return (fs::path(options_.data_dir) / "jobs" / job_id).string();
}

void RenderService::UpdateProgress(const std::string& job_id,
                                   const std::function<void(pb::Progress*)>& f) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    f(&progress_[job_id].progress);
  }
  Notify();
}

// ---------------------------------------------------------------------------------------------
// Submit

absl::StatusOr<std::string> RenderService::MaterializeInputs(const pb::SubmitJobRequest& req,
                                                             const std::string& dir) {
  for (int i = 0; i < req.files_size(); ++i) {
    const pb::SceneFile& f = req.files(i);
    auto src = blobs_->PathOf(FromProto(f.digest()));
    if (!src.ok())
      return absl::FailedPreconditionError(
          absl::StrCat("files[", i, "] '", f.name(), "': blob ", f.digest().sha256(),
                       " is not on the server (upload it with BlobService.UploadBlob first)"));
    const fs::path dest = fs::path(dir) / f.name();  // the name passed ValidateSceneFileName
    std::error_code ec;
    fs::create_directories(dest.parent_path(), ec);
    fs::create_hard_link(*src, dest, ec);
    if (ec) {
      ec.clear();
      fs::copy_file(*src, dest, fs::copy_options::overwrite_existing, ec);
    }
    if (ec) return absl::InternalError(absl::StrCat(dest.string(), ": ", ec.message()));
  }
  return (fs::path(dir) / req.scene()).string();
}

absl::StatusOr<pb::Job> RenderService::Submit(const pb::SubmitJobRequest& req) {
  if (req.files_size() < 1 || req.files_size() > 10000)
    return absl::InvalidArgumentError(
        absl::StrCat("files: ", req.files_size(), " files; 1 to 10000 are allowed"));
  if (req.priority() < -1000 || req.priority() > 1000)
    return absl::InvalidArgumentError(
        absl::StrCat("priority: ", req.priority(), " is outside [-1000, 1000]"));
  std::set<std::string> names;
  int64_t bytes = 0;
  std::vector<std::pair<std::string, BlobDigest>> files;
  for (int i = 0; i < req.files_size(); ++i) {
    const std::string field = absl::StrCat("files[", i, "].name");
    if (auto st = ValidateSceneFileName(req.files(i).name(), field); !st.ok()) return st;
    if (!names.insert(req.files(i).name()).second)
      return absl::InvalidArgumentError(
          absl::StrCat(field, " '", req.files(i).name(), "' appears twice"));
    const BlobDigest d = FromProto(req.files(i).digest());
    if (auto st = ValidateDigest(d, absl::StrCat("files[", i, "].digest")); !st.ok()) return st;
    bytes += d.size_bytes;
    files.push_back({req.files(i).name(), d});
  }
  if (!names.count(req.scene()))
    return absl::InvalidArgumentError(
        absl::StrCat("scene: '", req.scene(), "' is not one of the files"));
  if (bytes > options_.max_job_input_bytes)
    return absl::ResourceExhaustedError(absl::StrCat("the scene's files hold ", bytes,
                                                     " bytes; this server accepts at most ",
                                                     options_.max_job_input_bytes));
  {
    auto jobs = store_->ListJobs();
    if (!jobs.ok()) return jobs.status();
    int queued = 0;
    for (const JobRecord& j : *jobs) queued += j.state == JobState::kQueued;
    if (queued >= options_.max_queued_jobs)
      return absl::ResourceExhaustedError(
          absl::StrCat(queued, " jobs are queued (the limit); retry later"));
  }
  // Analyse now, so a bad job never enters the queue.
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  const fs::path tmp = fs::path(options_.data_dir) / "jobs" /
                       absl::StrCat("tmp-", absl::Hex(rng(), absl::kZeroPad16));
  const std::string input_dir = (tmp / "input").string();
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      if (!p.empty()) fs::remove_all(p, ec);
    }
  } cleanup{tmp};
  auto scene_path = MaterializeInputs(req, input_dir);
  if (!scene_path.ok()) return scene_path.status();
  auto scene = LoadScene(*scene_path, options_.limits);
  if (!scene.ok()) {
    absl::Status st = Named(scene.status(), input_dir + "/");
    if (st.code() == absl::StatusCode::kNotFound)  // a file the scene names was not submitted
      st = absl::InvalidArgumentError(
          absl::StrCat(st.message(), " (every file the scene references must be submitted)"));
    return st;
  }
  auto settings = ResolveJobSpec(req.spec(), scene->bounds);
  if (!settings.ok()) return settings.status();
  // The bake key: everything the bake result depends on.
  std::sort(files.begin(), files.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  Sha256 h;
  const json all = SettingsToJson(*settings);
  const std::string key_text = absl::StrCat(RAD_VERSION, "\n", RAD_GIT_COMMIT, "\n", req.scene(),
                                            "\n", FilesJson(files).dump(), "\n", all["bake"].dump(),
                                            "\n", all.value("probes", json::array()).dump());
  h.Update(key_text.data(), key_text.size());
  const std::string key = h.HexDigest();
  auto rec = store_->CreateJob(req.priority(), req.SerializeAsString(), key);
  if (!rec.ok()) return rec.status();
  std::error_code ec;
  fs::rename(tmp, JobDir(rec->id), ec);
  if (ec) return absl::InternalError(absl::StrCat(JobDir(rec->id), ": ", ec.message()));
  cleanup.p.clear();
  spdlog::info("event=submit job={} scene={} triangles={} priority={}", rec->id, req.scene(),
               scene->TriangleCount(), req.priority());
  {
    std::lock_guard<std::mutex> lock(mu_);
    progress_[rec->id].progress.set_stage("queued");
    pending_.insert(rec->id);
  }
  SchedulePlanners();
  Notify();
  return ToJob(*rec, true);
}

// ---------------------------------------------------------------------------------------------
// Queries

pb::Job RenderService::ToJob(const JobRecord& r, bool details) {
  pb::Job j;
  j.set_id(r.id);
  j.set_state(ToProto(r.state));
  j.set_error(r.error);
  j.set_priority(r.priority);
  j.set_submitted_unix(r.submitted_unix);
  j.set_finished_unix(r.finished_unix);
  j.set_gl_renderer(r.gl_renderer);
  pb::SubmitJobRequest req;
  if (req.ParseFromString(r.spec)) j.set_scene(req.scene());
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = progress_.find(r.id);
    if (it != progress_.end()) {
      *j.mutable_progress() = it->second.progress;
      j.set_bake_cached(it->second.bake_cached);
    }
  }
  if (!details) j.mutable_progress()->clear_skipped();
  const json meta = json::parse(r.meta.empty() ? "{}" : r.meta, nullptr, false);
  if (meta.is_object()) {
    if (meta.contains("bake_cached_from")) j.set_bake_cached(true);
    if (details && r.state == JobState::kSucceeded && meta.contains("outputs"))
      for (const auto& [name, d] : FilesFromJson(meta["outputs"])) {
        pb::OutputFile* o = j.add_outputs();
        o->set_name(name);
        *o->mutable_digest() = ToProto(d);
      }
  }
  if (r.state == JobState::kSucceeded) j.mutable_progress()->set_stage("done");
  if (r.state == JobState::kQueued && j.progress().stage().empty())
    j.mutable_progress()->set_stage("queued");
  return j;
}

absl::StatusOr<pb::Job> RenderService::GetJob(const std::string& id, bool details) {
  auto r = store_->GetJob(id);
  if (!r.ok()) return r.status();
  return ToJob(*r, details);
}

absl::StatusOr<std::vector<pb::Job>> RenderService::ListJobs(const std::set<pb::JobState>& states) {
  auto all = store_->ListJobs();
  if (!all.ok()) return all.status();
  std::sort(all->begin(), all->end(),
            [](const JobRecord& a, const JobRecord& b) { return a.seq < b.seq; });
  std::vector<pb::Job> out;
  for (const JobRecord& r : *all) {
    if (r.spec.empty()) continue;  // benchmark jobs
    if (!states.empty() && !states.count(ToProto(r.state))) continue;
    out.push_back(ToJob(r, false));
  }
  return out;
}

absl::StatusOr<pb::Job> RenderService::Cancel(const std::string& id) {
  if (auto st = store_->Cancel(id); !st.ok()) return st;
  spdlog::info("event=cancel job={}", id);
  Notify();
  return GetJob(id);
}

std::vector<pb::WorkerInfo> RenderService::Workers() {
  std::vector<pb::WorkerInfo> out;
  std::lock_guard<std::mutex> lock(mu_);
  const double now = Now();
  for (const auto& [id, w] : workers_) {
    pb::WorkerInfo i;
    i.set_id(id);
    i.set_kind(w.caps.kind());
    i.set_gl_renderer(w.caps.gl_renderer());
    i.set_cpu(w.caps.cpu());
    i.set_threads(w.caps.threads());
    i.set_hostname(w.caps.hostname());
    i.set_version(w.caps.version());
    i.set_completed_tasks(w.completed);
    i.set_connected_seconds(now - w.connected_at);
    i.set_leased_tasks(w.leased);
    out.push_back(i);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Workers

absl::StatusOr<std::string> RenderService::Connect(const pb::ConnectRequest& req) {
  if (req.kind() != pb::WORKER_KIND_BAKER && req.kind() != pb::WORKER_KIND_TRACER)
    return absl::InvalidArgumentError("kind: must be WORKER_KIND_BAKER or WORKER_KIND_TRACER");
  if (req.kind() == pb::WORKER_KIND_BAKER && req.gl_renderer().empty())
    return absl::InvalidArgumentError("gl_renderer: a baker must name its GL renderer");
  if (req.threads() < 1) return absl::InvalidArgumentError("threads: must be >= 1");
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  std::string id;
  {
    std::lock_guard<std::mutex> lock(mu_);
    id = absl::StrCat(req.kind() == pb::WORKER_KIND_BAKER ? "baker-" : "tracer-", ++next_worker_,
                      "-", absl::Hex(rng() & 0xffffff, absl::kZeroPad6));
    WorkerEntry& w = workers_[id];
    w.caps = req;
    w.connected_at = Now();
  }
  spdlog::info("event=worker_connected worker={} host={} renderer=\"{}\" threads={}", id,
               req.hostname(), req.gl_renderer(), req.threads());
  Notify();
  return id;
}

void RenderService::Disconnect(const std::string& worker_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    workers_.erase(worker_id);
  }
  auto n = store_->ReleaseWorker(worker_id);
  if (n.ok()) released_ += *n;
  spdlog::info("event=worker_disconnected worker={} released={}", worker_id, n.ok() ? *n : -1);
  Notify();
  if (n.ok() && *n > 0) NotifyWork();
}

absl::StatusOr<std::vector<pb::Task>> RenderService::Lease(const std::string& worker_id,
                                                           int max_tasks) {
  if (max_tasks < 1 || max_tasks > 256)
    return absl::InvalidArgumentError("max_tasks: must be in [1, 256]");
  std::lock_guard<std::mutex> lease_lock(lease_mu_);
  pb::ConnectRequest caps;
  std::vector<std::string> skip;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it == workers_.end())
      return absl::NotFoundError(absl::StrCat("worker ", worker_id, " is not connected"));
    caps = it->second.caps;
    for (const auto& [job, n] : it->second.failures)
      if (n >= options_.worker_job_failures) skip.push_back(job);
    if (caps.kind() == pb::WORKER_KIND_BAKER)
      for (const auto& [job, renderer] : pinned_)
        if (renderer != caps.gl_renderer()) skip.push_back(job);
  }
  const bool baker = caps.kind() == pb::WORKER_KIND_BAKER;
  const std::vector<std::string> kinds = {baker ? kGather : kTile, kNoop};
  auto leased = store_->Lease(worker_id, max_tasks, Now(), options_.lease_seconds, skip, kinds);
  if (!leased.ok()) return leased.status();
  leased_ += static_cast<int64_t>(leased->size());
  std::vector<pb::Task> out;
  for (TaskRecord& t : *leased) {
    if (t.kind == kGather) {
      std::string pinned;
      {
        std::lock_guard<std::mutex> lock(mu_);
        auto it = pinned_.find(t.job_id);
        if (it != pinned_.end()) pinned = it->second;
      }
      if (pinned.empty()) {
        auto p = store_->PinRenderer(t.job_id, caps.gl_renderer());
        if (!p.ok()) return p.status();
        pinned = *p;
        std::lock_guard<std::mutex> lock(mu_);
        pinned_[t.job_id] = pinned;
        if (pinned == caps.gl_renderer())
          spdlog::info("event=pin job={} gl_renderer=\"{}\"", t.job_id, pinned);
      }
      if (pinned != caps.gl_renderer()) {  // pinned by an earlier server run
        (void)store_->Fail(t.job_id, t.task_id, worker_id, "other GL renderer", false);
        continue;
      }
    }
    pb::Task task;
    task.set_job_id(t.job_id);
    task.set_task_id(t.task_id);
    task.set_attempt(t.attempt);
    bool parsed = true;
    if (t.kind == kGather) {
      parsed = task.mutable_gather()->ParseFromString(t.payload);
    } else if (t.kind == kTile) {
      parsed = task.mutable_trace_tile()->ParseFromString(t.payload);
    } else {
      task.set_noop(t.payload);
    }
    if (!parsed) return absl::InternalError("a stored task payload does not parse");
    out.push_back(std::move(task));
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it != workers_.end()) it->second.leased += static_cast<int>(out.size());
    for (const pb::Task& t : out) job_workers_[t.job_id()][worker_id] = Now();
  }
  return out;
}

absl::StatusOr<int> RenderService::Heartbeat(const std::string& worker_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!workers_.count(worker_id))
      return absl::NotFoundError(absl::StrCat("worker ", worker_id, " is not connected"));
  }
  auto n = store_->Renew(worker_id, Now(), options_.lease_seconds);
  if (!n.ok()) return n.status();
  std::lock_guard<std::mutex> lock(mu_);
  auto it = workers_.find(worker_id);
  if (it != workers_.end()) it->second.leased = *n;
  return *n;
}

absl::StatusOr<std::vector<bool>> RenderService::Complete(
    const std::string& worker_id, const std::vector<JobStore::Completion>& done) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!workers_.count(worker_id))
      return absl::NotFoundError(absl::StrCat("worker ", worker_id, " is not connected"));
  }
  auto accepted = store_->CompleteBatch(done);
  if (!accepted.ok()) return accepted.status();
  int n = 0;
  for (bool a : *accepted) n += a;
  completed_ += n;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it != workers_.end()) {
      it->second.completed += n;
      it->second.leased = std::max(0, it->second.leased - static_cast<int>(done.size()));
    }
  }
  Notify();
  return accepted;
}

absl::Status RenderService::Fail(const std::string& worker_id, const std::string& job_id,
                                 int64_t task_id, const std::string& reason, bool handed_back) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it == workers_.end())
      return absl::NotFoundError(absl::StrCat("worker ", worker_id, " is not connected"));
    if (!handed_back) ++it->second.failures[job_id];
    it->second.leased = std::max(0, it->second.leased - 1);
  }
  auto st =
      store_->Fail(job_id, task_id, worker_id, absl::StrCat(worker_id, ": ", reason), !handed_back);
  if (!st.ok()) return st.status();
  if (handed_back) {
    ++handed_back_;
  } else {
    ++failed_;
    if (*st == TaskState::kQueued) ++retried_;  // another attempt is coming
  }
  spdlog::info("event=task_failed job={} task={} worker={} handed_back={} reason=\"{}\" now={}",
               job_id, task_id, worker_id, handed_back, reason, TaskStateName(*st));
  Notify();
  if (*st == TaskState::kQueued) NotifyWork();
  return absl::OkStatus();
}

absl::StatusOr<std::string> RenderService::CreateNoopJob(int n, int priority) {
  auto rec = store_->CreateJob(priority, "");
  if (!rec.ok()) return rec.status();
  std::vector<std::pair<std::string, std::string>> tasks(n, {kNoop, ""});
  if (auto st = store_->AddTasks(rec->id, tasks); !st.ok()) return st;
  Notify();
  NotifyWork();
  return rec->id;
}

// ---------------------------------------------------------------------------------------------
// Planning

void RenderService::SchedulePlanners() {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& t : finished_planners_)
    if (t.joinable()) t.join();
  finished_planners_.clear();
  if (stopping_) return;
  while (static_cast<int>(planners_.size()) < options_.max_running_jobs && !pending_.empty()) {
    // Highest priority first, then submission order (job ids sort by seq within a length).
    std::string best;
    int best_prio = 0;
    int64_t best_seq = 0;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const std::string id = *it;
      auto r = store_->GetJob(id);
      if (!r.ok() || IsTerminal(r->state)) {
        it = pending_.erase(it);  // cancelled (or removed) while waiting
        continue;
      }
      ++it;
      if (best.empty() || r->priority > best_prio ||
          (r->priority == best_prio && r->seq < best_seq)) {
        best = id;
        best_prio = r->priority;
        best_seq = r->seq;
      }
    }
    if (best.empty()) {
      pending_.clear();
      break;
    }
    pending_.erase(best);
    planners_[best] = std::thread([this, best] { RunPlanner(best); });
  }
}

// Upper bounds of the job-duration histogram's buckets, seconds (the last one is +Inf).
constexpr double kDurationBounds[] = {1, 5, 15, 60, 300, 900, 3600, 14400, 86400, 1e300};

void RenderService::ObserveJobEnd(const std::string& job_id) {
  static_assert(std::size(kDurationBounds) == kDurationBuckets);
  auto r = store_->GetJob(job_id);
  if (!r.ok() || r->finished_unix <= 0) return;
  const double d = std::max(0.0, r->finished_unix - r->submitted_unix);
  std::lock_guard<std::mutex> lock(mu_);
  DurationHistogram& h = durations_[JobStateName(r->state)];
  for (int i = 0; i < kDurationBuckets; ++i) h.buckets[i] += d <= kDurationBounds[i];
  ++h.count;
  h.sum += d;
}

std::string RenderService::MetricsText() {
  std::string out;
  auto metric = [&](const char* name, const char* type, const char* help) {
    absl::StrAppend(&out, "# HELP ", name, " ", help, "\n# TYPE ", name, " ", type, "\n");
  };
  metric("rad_tasks", "gauge", "Tasks of unfinished jobs by kind (stage) and state.");
  std::map<std::string, std::array<int64_t, 2>> depth;
  for (const char* k : {kGather, kTile}) depth[k] = {0, 0};
  if (auto totals = store_->TaskTotals(); totals.ok())
    for (const auto& [key, n] : *totals)
      depth[key.first][key.second == TaskState::kQueued ? 0 : 1] += n;
  for (const auto& [kind, n] : depth) {
    absl::StrAppend(&out, "rad_tasks{kind=\"", kind, "\",state=\"queued\"} ", n[0], "\n");
    absl::StrAppend(&out, "rad_tasks{kind=\"", kind, "\",state=\"leased\"} ", n[1], "\n");
  }
  metric("rad_jobs", "gauge", "Jobs by state.");
  std::map<std::string, int64_t> jobs;
  for (JobState st : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded,
                      JobState::kFailed, JobState::kCancelled})
    jobs[JobStateName(st)] = 0;
  if (auto all = store_->ListJobs(); all.ok())
    for (const JobRecord& j : *all)
      if (!j.spec.empty()) ++jobs[JobStateName(j.state)];
  for (const auto& [state, n] : jobs)
    absl::StrAppend(&out, "rad_jobs{state=\"", state, "\"} ", n, "\n");
  metric("rad_workers", "gauge", "Connected workers by kind.");
  int bakers = 0, tracers = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [id, w] : workers_)
      (w.caps.kind() == pb::WORKER_KIND_BAKER ? bakers : tracers)++;
  }
  absl::StrAppend(&out, "rad_workers{kind=\"baker\"} ", bakers, "\n");
  absl::StrAppend(&out, "rad_workers{kind=\"tracer\"} ", tracers, "\n");
  struct Counter {
    const char* name;
    const std::atomic<int64_t>* value;
    const char* help;
  };
  const Counter counters[] = {
      {"rad_tasks_leased_total", &leased_, "Task leases handed out."},
      {"rad_tasks_completed_total", &completed_, "Task results accepted."},
      {"rad_tasks_failed_total", &failed_,
       "Tasks a worker reported as failed (retried until max attempts)."},
      {"rad_tasks_retried_total", &retried_, "Failed tasks queued again for another attempt."},
      {"rad_tasks_handed_back_total", &handed_back_,
       "Tasks handed back by stopping workers (retried, no attempt used)."},
      {"rad_leases_expired_total", &expired_, "Leases that expired without heartbeat (retried)."},
      {"rad_leases_released_total", &released_,
       "Leases returned when a worker's session ended (retried)."},
      {"rad_hemicubes_gathered_total", &hemicubes_,
       "Hemicubes gathered by bakers (texels/s: rate of this)."},
      {"rad_rays_traced_total", &rays_, "Rays traced by tracers (rays/s: rate of this)."}};
  for (const Counter& c : counters) {
    metric(c.name, "counter", c.help);
    absl::StrAppend(&out, c.name, " ", c.value->load(), "\n");
  }
  metric("rad_job_duration_seconds", "histogram", "Submission to end, by final state.");
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [state, h] : durations_) {
    for (int i = 0; i < kDurationBuckets; ++i)
      absl::StrAppend(&out, "rad_job_duration_seconds_bucket{state=\"", state, "\",le=\"",
                      i + 1 < kDurationBuckets ? absl::StrCat(kDurationBounds[i]) : "+Inf", "\"} ",
                      h.buckets[i], "\n");
    absl::StrAppend(&out, "rad_job_duration_seconds_sum{state=\"", state, "\"} ", h.sum, "\n");
    absl::StrAppend(&out, "rad_job_duration_seconds_count{state=\"", state, "\"} ", h.count, "\n");
  }
  return out;
}

void RenderService::RunPlanner(const std::string& job_id) {
  const absl::Status st = PlanJob(job_id);
  if (!st.ok() && !stopping_) {
    auto r = store_->GetJob(job_id);
    if (r.ok() && (r->state == JobState::kQueued || r->state == JobState::kRunning)) {
      (void)store_->SetJobState(job_id, JobState::kFailed, std::string(st.message()));
      spdlog::warn("event=job_failed job={} error=\"{}\"", job_id, std::string(st.message()));
    } else if (r.ok()) {
      spdlog::info("event=job_ended job={} state={}", job_id, JobStateName(r->state));
    }
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = planners_.find(job_id);
    if (it != planners_.end()) {
      finished_planners_.push_back(std::move(it->second));
      planners_.erase(it);
    }
    pinned_.erase(job_id);
    job_workers_.erase(job_id);
  }
  if (!stopping_) ObserveJobEnd(job_id);
  reschedule_ = true;
  Notify();
}

absl::StatusOr<std::vector<std::string>> RenderService::RunTaskGroup(
    const std::string& job_id, int64_t* cursor, const std::string& kind,
    const std::vector<std::string>& payloads,
    const std::function<void(int64_t, int64_t)>& on_progress) {
  const int64_t first = *cursor, n = static_cast<int64_t>(payloads.size());
  *cursor += n;
  if (n == 0) return std::vector<std::string>{};
  auto counts = store_->TaskCounts(job_id, first, n);
  if (!counts.ok()) return counts.status();
  int64_t existing = 0;
  for (int64_t c : *counts) existing += c;
  if (existing == 0) {
    std::vector<std::pair<std::string, std::string>> tasks;
    tasks.reserve(payloads.size());
    for (const std::string& p : payloads) tasks.push_back({kind, p});
    if (auto st = store_->AddTasks(job_id, tasks); !st.ok()) return st;
    Notify();
    NotifyWork();
  } else {
    // Replay after a restart: the same tasks must be there.
    auto have = store_->TasksRange(job_id, first, n);
    if (!have.ok()) return have.status();
    if (static_cast<int64_t>(have->size()) != n)
      return absl::InternalError("resume: the stored tasks do not match the plan");
    for (int64_t i = 0; i < n; ++i)
      if ((*have)[i].kind != kind || (*have)[i].payload != payloads[i])
        return absl::InternalError(absl::StrCat("resume: stored task ", first + i,
                                                " differs from the plan (changed build?)"));
  }
  const auto start = std::chrono::steady_clock::now();
  int64_t last_done = -1;
  while (true) {
    if (stopping_) return absl::AbortedError("server shutting down");
    const uint64_t seen = version_.load();
    counts = store_->TaskCounts(job_id, first, n);
    if (!counts.ok()) return counts.status();
    const int64_t done = (*counts)[static_cast<int>(TaskState::kDone)];
    // Only real progress notifies (a notification wakes this loop and every watcher).
    if (on_progress && done != last_done) on_progress(done, n);
    last_done = done;
    auto job = store_->GetJob(job_id);
    if (!job.ok()) return job.status();
    if (job->state == JobState::kCancelled) return absl::CancelledError("cancelled");
    if (job->state == JobState::kFailed || (*counts)[static_cast<int>(TaskState::kFailed)] > 0)
      return absl::AbortedError(job->error.empty() ? "a task failed" : job->error);
    if (done == n) break;
    {
      std::lock_guard<std::mutex> lock(mu_);
      JobProgress& p = progress_[job_id];
      const double t = Since(start);
      p.progress.set_eta_seconds(done > 0 ? t / done * (n - done) : -1.0);
      int workers = 0;
      const double now = Now();
      for (const auto& [w, at] : job_workers_[job_id]) workers += now - at < 10.0;
      p.progress.set_workers(workers);
    }
    WaitForChange(seen, 0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // coalesce wake-ups
  }
  auto tasks = store_->TasksRange(job_id, first, n);
  if (!tasks.ok()) return tasks.status();
  std::vector<std::string> out;
  out.reserve(tasks->size());
  for (TaskRecord& t : *tasks) out.push_back(std::move(t.result));
  return out;
}

absl::Status RenderService::PlanJob(const std::string& job_id) {
  const auto t_start = std::chrono::steady_clock::now();
  auto rec = store_->GetJob(job_id);
  if (!rec.ok()) return rec.status();
  pb::SubmitJobRequest req;
  if (!req.ParseFromString(rec->spec)) return absl::DataLossError("stored job does not parse");
  const std::string dir = JobDir(job_id);
  const std::string input_dir = (fs::path(dir) / "input").string();
  std::error_code ec;
  if (!fs::exists(fs::path(input_dir) / req.scene(), ec)) {
    auto m = MaterializeInputs(req, input_dir);
    if (!m.ok()) return m.status();
  }
  UpdateProgress(job_id, [](pb::Progress* p) { p->set_stage("analyse"); });
  auto scene = LoadScene((fs::path(input_dir) / req.scene()).string(), options_.limits);
  if (!scene.ok()) return Named(scene.status(), input_dir + "/");
  auto settings = ResolveJobSpec(req.spec(), scene->bounds);
  if (!settings.ok()) return settings.status();
  json meta = json::parse(rec->meta.empty() ? "{}" : rec->meta, nullptr, false);
  if (!meta.is_object()) meta = json::object();
  int64_t cursor = 0;

  std::vector<std::string> skipped;
  if (!scene->HasEmitters()) skipped.push_back("no emitters: no gathering, lightmaps are zero");
  bool specular = false;
  for (const Material& m : scene->materials) specular |= m.Specular() && !m.Emissive();
  if (!specular) skipped.push_back("no glossy or specular material: no reflection rays");
  if (req.spec().bake_only()) skipped.push_back("bake_only: no image stage");

  // --- Bake (or reuse) ---
  if (!meta.contains("bake")) {
    auto cached = store_->FindBakeJob(rec->bake_key);
    json cmeta = cached.ok()
                     ? json::parse(cached->meta.empty() ? "{}" : cached->meta, nullptr, false)
                     : json();
    bool reuse = cached.ok() && cached->id != job_id && cmeta.is_object() && cmeta.contains("bake");
    if (reuse)
      for (const auto& [name, d] : FilesFromJson(cmeta["bake"]["files"]))
        reuse &= blobs_->Contains(d);
    if (reuse) {
      meta["bake"] = cmeta["bake"];
      meta["bake_cached_from"] = cached->id;
      meta["trace_cursor"] = 0;
      skipped.push_back(absl::StrCat("bake: reused from job ", cached->id,
                                     " (same scene files and bake settings)"));
      {
        std::lock_guard<std::mutex> lock(mu_);
        progress_[job_id].bake_cached = true;
      }
      spdlog::info("event=bake_cached job={} from={}", job_id, cached->id);
    } else {
      UpdateProgress(job_id, [&](pb::Progress* p) {
        p->set_stage("bake");
        p->set_max_passes(static_cast<uint32_t>(settings->bake.max_passes));
        for (const std::string& s : skipped) p->add_skipped(s);
      });
      AtlasOptions ao;
      ao.texel_size = settings->bake.texel_size;
      ao.max_page_size = settings->bake.max_page_size;
      auto atlas = BuildAtlas(*scene, ao);
      if (!atlas.ok()) return atlas.status();
      pb::BakeContext ctx;
      *ctx.mutable_files() = req.files();
      ctx.set_scene(req.scene());
      *ctx.mutable_spec() = req.spec();
      auto ctx_digest = blobs_->Put(ctx.SerializeAsString());
      if (!ctx_digest.ok()) return ctx_digest.status();
      if (!meta.contains("gather_bakers")) {
        int bakers = 0;
        for (const pb::WorkerInfo& w : Workers()) bakers += w.kind() == pb::WORKER_KIND_BAKER;
        meta["gather_bakers"] = bakers;
        if (auto st = store_->SetJobMeta(job_id, meta.dump()); !st.ok()) return st;
      }
      TaskGatherer gatherer(this, job_id, *ctx_digest, *scene, meta["gather_bakers"].get<int>(),
                            &cursor);
      SolveOptions so;
      std::vector<double> pass_seconds;
      so.on_pass = [&](const PassStats& ps) {
        pass_seconds.push_back(ps.seconds);
        double eta = -1;
        const double tol = settings->bake.tolerance;
        const float ratio = std::max({ps.ratio.x, ps.ratio.y, ps.ratio.z});
        const int left_max = settings->bake.max_passes - ps.pass;
        if (left_max <= 0 || (tol > 0 && ps.estimated_error <= tol)) {
          eta = 0;
        } else if (ps.ratio_measured && ratio > 0 && ratio < 1 && tol > 0) {
          double mean = 0;
          for (double s : pass_seconds) mean += s;
          mean /= pass_seconds.size();
          const double passes = std::ceil(std::log(tol / ps.estimated_error) / std::log(ratio));
          eta = std::min<double>(left_max, std::max(1.0, passes)) * mean;
        }
        spdlog::info("event=pass job={} pass={} residual={:.3e} estimated_error={:.3e}", job_id,
                     ps.pass, ps.residual, ps.estimated_error);
        UpdateProgress(job_id, [&](pb::Progress* p) {
          p->set_pass(static_cast<uint32_t>(ps.pass + 1));
          p->set_passes_done(static_cast<uint32_t>(ps.pass));
          p->set_residual(ps.residual);
          p->set_estimated_error(ps.estimated_error);
          p->set_eta_seconds(eta);
        });
      };
      UpdateProgress(job_id, [](pb::Progress* p) { p->set_pass(1); });
      const auto t_bake = std::chrono::steady_clock::now();
      auto solve = SolveRadiosity(*scene, *atlas, settings->bake, &gatherer, so);
      if (!solve.ok()) return solve.status();
      const double bake_seconds = Since(t_bake);
      const std::vector<ProbeResult> probes =
          EvaluateProbes(*scene, *atlas, *settings, solve->lightmap);
      auto pinned = store_->GetJob(job_id);
      BakeReportInputs in;
      in.scene = &*scene;
      in.settings = &*settings;
      in.atlas = &*atlas;
      in.solve = &*solve;
      in.probes = &probes;
      in.scene_label = req.scene();
      // Bakers register as "GL_RENDERER / GL_VERSION".
      const std::string pin = pinned.ok() ? pinned->gl_renderer : "";
      const size_t slash = pin.find(" / ");
      in.gl_renderer = pin.substr(0, slash);
      in.gl_version = slash == std::string::npos ? "" : pin.substr(slash + 3);
      in.gl_platform = "rad-baker serve workers";
      in.chunks_drawn = gatherer.chunks_drawn();
      in.chunks_culled = gatherer.chunks_culled();
      in.bake_seconds = bake_seconds;
      json report = BakeReport(in);
      UpdateProgress(job_id, [](pb::Progress* p) { p->set_stage("write"); });
      const fs::path bake_dir = fs::path(dir) / "bake";
      fs::remove_all(bake_dir, ec);
      fs::create_directories(bake_dir, ec);
      auto outputs = WriteBakeFiles(*scene, *atlas, solve->lightmap, bake_dir.string());
      if (!outputs.ok()) return outputs.status();
      report["outputs"] = *outputs;
      report["timing"] = {{"bake_seconds", bake_seconds}};
      if (auto st = WriteReportJson(report, bake_dir.string()); !st.ok()) return st;
      std::vector<std::pair<std::string, BlobDigest>> files;
      for (const auto& e : fs::recursive_directory_iterator(bake_dir, ec)) {
        if (!e.is_regular_file()) continue;
        auto d = blobs_->PutFile(e.path().string());
        if (!d.ok()) return d.status();
        files.push_back({fs::relative(e.path(), bake_dir).generic_string(), *d});
      }
      std::sort(files.begin(), files.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      meta["bake"] = {{"files", FilesJson(files)}};
      meta["trace_cursor"] = cursor;
    }
    if (auto st = store_->SetJobMeta(job_id, meta.dump()); !st.ok()) return st;
  } else if (meta.contains("bake_cached_from")) {
    std::lock_guard<std::mutex> lock(mu_);
    progress_[job_id].bake_cached = true;
  }
  const auto bake_files = FilesFromJson(meta["bake"]["files"]);
  cursor = meta.value("trace_cursor", int64_t{0});

  // The bake's report (this job's or the cached one's).
  json report;
  for (const auto& [name, d] : bake_files)
    if (name == "report.json") {
      auto p = blobs_->PathOf(d);
      if (!p.ok()) return p.status();
      std::ifstream f(*p);
      report = json::parse(f, nullptr, false);
    }
  if (!report.is_object()) return absl::DataLossError("the bake's report.json is missing");

  std::vector<std::pair<std::string, BlobDigest>> outputs;
  for (const auto& f : bake_files)
    if (f.first != "report.json") outputs.push_back(f);
  const fs::path out_dir = fs::path(dir) / "out";
  fs::create_directories(out_dir, ec);

  // --- Trace ---
  if (!req.spec().bake_only()) {
    pb::TraceContext tctx;
    for (const auto& [name, d] : bake_files) {
      pb::SceneFile* f = tctx.add_files();
      f->set_name(name);
      *f->mutable_digest() = ToProto(d);
    }
    // The bake is done: its settings come from the bake's report (TraceSpecFromBake), and
    // probes belong to the bake stage.
    *tctx.mutable_spec() = req.spec();
    tctx.mutable_spec()->clear_bake();
    tctx.mutable_spec()->clear_probes();
    auto tctx_digest = blobs_->Put(tctx.SerializeAsString());
    if (!tctx_digest.ok()) return tctx_digest.status();
    const ImageSettings& img = settings->image;
    const int ts = settings->trace.tile_size;
    std::vector<TileRect> tiles;
    std::vector<std::string> payloads;
    for (int y = 0; y < img.height; y += ts)
      for (int x = 0; x < img.width; x += ts) {
        TileRect r{x, y, std::min(ts, img.width - x), std::min(ts, img.height - y)};
        pb::TraceTileTask t;
        *t.mutable_context() = ToProto(*tctx_digest);
        t.set_x0(r.x0);
        t.set_y0(r.y0);
        t.set_width(r.width);
        t.set_height(r.height);
        tiles.push_back(r);
        payloads.push_back(t.SerializeAsString());
      }
    UpdateProgress(job_id, [&](pb::Progress* p) {
      p->set_stage("trace");
      p->set_tiles_total(static_cast<int64_t>(tiles.size()));
      p->set_eta_seconds(-1);
      if (p->skipped_size() == 0)
        for (const std::string& s : skipped) p->add_skipped(s);
    });
    const auto t_trace = std::chrono::steady_clock::now();
    auto results = RunTaskGroup(job_id, &cursor, kTile, payloads, [&](int64_t done, int64_t) {
      UpdateProgress(job_id, [&](pb::Progress* p) { p->set_tiles_done(done); });
    });
    if (!results.ok()) return results.status();
    const double trace_seconds = Since(t_trace);
    UpdateProgress(job_id, [](pb::Progress* p) { p->set_stage("write"); });
    RgbImage image{img.width, img.height,
                   std::vector<vec3>(static_cast<size_t>(img.width) * img.height)};
    std::vector<float> variance(image.pixels.size());
    TraceStats stats;
    double worker_seconds = 0;
    for (size_t i = 0; i < tiles.size(); ++i) {
      pb::TraceTileResult m;
      if (!m.ParseFromString((*results)[i]))
        return absl::DataLossError("a tile result does not parse (worker bug)");
      auto tile = FromProto(m, tiles[i]);
      if (!tile.ok()) return tile.status();
      worker_seconds += m.seconds();
      stats.Add(tile->stats);
      rays_ += tile->stats.samples - tile->stats.untraced_samples + tile->stats.reflection_rays +
               tile->stats.shadow_rays;
      const TileRect& r = tiles[i];
      for (int y = 0; y < r.height; ++y)
        for (int x = 0; x < r.width; ++x) {
          const size_t dst = static_cast<size_t>(r.y0 + y) * img.width + r.x0 + x;
          image.pixels[dst] = tile->rgb[static_cast<size_t>(y) * r.width + x];
          variance[dst] = tile->variance[static_cast<size_t>(y) * r.width + x];
        }
    }
    if (auto st = WriteExr((out_dir / "image.exr").string(), image); !st.ok()) return st;
    if (auto st = WritePng((out_dir / "image.png").string(), image); !st.ok()) return st;
    json trace = TraceResultsJson(stats, *settings, specular, scene->HasEmitters(), image.pixels,
                                  variance, trace_seconds);
    const json all = SettingsToJson(*settings);
    trace["settings"] = {{"camera", all["camera"]},
                         {"image", all["image"]},
                         {"trace", all["trace"]},
                         {"seed", all["seed"]}};
    trace["timing"] = {{"trace_seconds", trace_seconds}, {"worker_seconds", worker_seconds}};
    trace["tiles"] = tiles.size();
    report["image"] = trace;
    for (const char* name : {"image.exr", "image.png"}) {
      auto d = blobs_->PutFile((out_dir / name).string());
      if (!d.ok()) return d.status();
      outputs.push_back({name, *d});
    }
  }
  auto final_rec = store_->GetJob(job_id);
  report["service"] = {{"job_id", job_id},
                       {"bake_cached", meta.contains("bake_cached_from")},
                       {"bake_cached_from", meta.value("bake_cached_from", "")},
                       {"gl_renderer", final_rec.ok() ? final_rec->gl_renderer : ""},
                       {"tasks", final_rec.ok() ? final_rec->tasks_total : 0},
                       {"plan_seconds_this_run", Since(t_start)},
                       {"skipped", skipped}};
  json names = json::array();
  for (const auto& o : outputs) names.push_back(o.first);
  names.push_back("report.json");
  report["outputs"] = {{"files", names}};
  if (auto st = WriteReportJson(report, out_dir.string()); !st.ok()) return st;
  auto rd = blobs_->PutFile((out_dir / "report.json").string());
  if (!rd.ok()) return rd.status();
  outputs.push_back({"report.json", *rd});
  meta["outputs"] = FilesJson(outputs);
  if (auto st = store_->SetJobMeta(job_id, meta.dump()); !st.ok()) return st;
  // The job may have been cancelled meanwhile: only a running job succeeds.
  auto now_rec = store_->GetJob(job_id);
  if (!now_rec.ok()) return now_rec.status();
  if (IsTerminal(now_rec->state)) return absl::CancelledError(JobStateName(now_rec->state));
  if (auto st = store_->SetJobState(job_id, JobState::kSucceeded, ""); !st.ok()) return st;
  UpdateProgress(job_id, [](pb::Progress* p) {
    p->set_stage("done");
    p->set_eta_seconds(0);
  });
  spdlog::info("event=job_succeeded job={} seconds={:.2f} outputs={}", job_id, Since(t_start),
               outputs.size());
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// Background: lease expiry every second, retention every minute.

void RenderService::BackgroundLoop() {
  auto last_retention = std::chrono::steady_clock::now() - std::chrono::hours(1);
  auto last_expiry = last_retention;
  while (!stopping_) {
    if (reschedule_.exchange(false)) SchedulePlanners();
    if (Since(last_expiry) >= 1.0) {
      last_expiry = std::chrono::steady_clock::now();
      if (auto n = store_->ExpireLeases(Now()); n.ok() && *n > 0) {
        expired_ += *n;
        spdlog::info("event=leases_expired count={}", *n);
        Notify();
      }
    }
    if (Since(last_retention) > 60) {
      last_retention = std::chrono::steady_clock::now();
      RunRetention();
    }
    std::unique_lock<std::mutex> lock(mu_);
    changed_.wait_for(lock, std::chrono::seconds(1),
                      [&] { return stopping_.load() || reschedule_.load(); });
  }
}

int RenderService::RunRetention() {
  const double cutoff = Now() - options_.retention_seconds;
  auto jobs = store_->ListJobs();
  if (!jobs.ok()) return 0;
  int removed = 0;
  std::set<std::string> referenced;
  for (const JobRecord& j : *jobs) {
    const bool ended = IsTerminal(j.state);
    if (ended && j.finished_unix > 0 && j.finished_unix < cutoff) {
      std::error_code ec;
      fs::remove_all(JobDir(j.id), ec);
      if (store_->DeleteJob(j.id).ok()) ++removed;
      std::lock_guard<std::mutex> lock(mu_);
      progress_.erase(j.id);
      continue;
    }
    pb::SubmitJobRequest req;
    if (req.ParseFromString(j.spec))
      for (const pb::SceneFile& f : req.files()) referenced.insert(f.digest().sha256());
    const json meta = json::parse(j.meta.empty() ? "{}" : j.meta, nullptr, false);
    if (meta.is_object()) {
      if (meta.contains("bake"))
        for (const auto& f : FilesFromJson(meta["bake"]["files"]))
          referenced.insert(f.second.sha256);
      if (meta.contains("outputs"))
        for (const auto& f : FilesFromJson(meta["outputs"])) referenced.insert(f.second.sha256);
    }
  }
  int blobs = 0;
  for (const BlobStore::Entry& e : blobs_->List())
    if (!referenced.count(e.digest.sha256) && e.mtime_unix < cutoff) {
      if (blobs_->Remove(e.digest).ok()) ++blobs;
    }
  if (removed > 0 || blobs > 0)
    spdlog::info("event=retention jobs_removed={} blobs_removed={}", removed, blobs);
  if (removed > 0) Notify();
  return removed;
}

}  // namespace rad
