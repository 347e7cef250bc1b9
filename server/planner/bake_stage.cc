// The bake stage: reuse a finished bake with the same bake key, or run the bake pipeline
// (core/bake/bake_pipeline.h) with a Gatherer whose hemicubes are gather tasks on the bakers.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/bake/bake_report.h"
#include "core/bake/baked_scene.h"
#include "core/bake/direct_light.h"
#include "core/bake/lightmap.h"
#include "core/bake/transport.h"
#include "core/scene/job_spec.h"
#include "core/util/clock.h"
#include "core/util/file_util.h"
#include "rpc/convert.h"
#include "rpc/task_codec.h"
#include "server/planner/planner_state.h"
#include "server/planner/stage.h"
#include "server/task_kinds.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

// Points per gather task: at least two tasks per baker that was connected when the bake
// started, otherwise tasks of about 1024 points (fewer, larger GL batches; a task that
// applies kept rows costs less than its round trip), never under 32
// points nor over 256 tasks per list. Depends only on the list's length and that recorded
// worker count (persisted with the job), so a replay after a restart makes the same tasks.
size_t GatherChunk(size_t n, int bakers) {
  const size_t by_size = (n + 1023) / 1024;
  const size_t most = std::max<size_t>(1, std::min<size_t>(256, (n + 31) / 32));
  const size_t tasks =
      std::clamp<size_t>(std::max<size_t>(by_size, 2 * std::max(0, bakers)), 1, most);
  return (n + tasks - 1) / tasks;
}

// The solve's Gatherer on the server: each gather list becomes tasks on baker workers. The
// exact direct term is evaluated here (the same code the GL gatherer uses: analytic emitters,
// the punctual lights' shadow rays through an octree of the scene).
class TaskGatherer final : public Gatherer {
 public:
  TaskGatherer(const StageEnv& env, std::string job, BlobDigest context, const Scene& scene,
               int bakers, int64_t* cursor)
      : env_(env),
        job_(std::move(job)),
        context_(std::move(context)),
        direct_(scene, 4096),
        lights_(PunctualDirect::Create(scene, 0, 0)),
        bakers_(bakers),
        cursor_(cursor) {}

  absl::Status SetLightmap(const Lightmap& h) override {
    auto d = env_.blobs->Put(PackLightmap(h));
    if (!d.ok()) return d.status();
    lightmap_ = *d;
    return absl::OkStatus();
  }

  absl::Status Gather(const std::vector<GatherPoint>& points,
                      std::vector<GatherValue>* out) override {
    const size_t chunk = GatherChunk(points.size(), bakers_);
    std::vector<std::string> payloads;
    std::vector<size_t> counts;
    TaskAffinity affinity;
    for (size_t first = 0; first < points.size(); first += chunk) {
      const size_t n = std::min(chunk, points.size() - first);
      affinity.prefer.push_back(Holder(points, first, n));
      pb::GatherTask t;
      *t.mutable_context() = ToProto(context_);
      *t.mutable_lightmap() = ToProto(lightmap_);
      t.set_points(PackPoints(points, first, n));
      payloads.push_back(t.SerializeAsString());
      counts.push_back(n);
    }
    const int64_t total = static_cast<int64_t>(points.size());
    auto results = RunTaskGroup(
        env_, job_, cursor_, kGatherTask, payloads,
        [&](int64_t done, int64_t) {
          int64_t texels = 0;
          for (int64_t i = 0; i < done && i < static_cast<int64_t>(counts.size()); ++i)
            texels += static_cast<int64_t>(counts[i]);
          env_.Progress(job_, [&](pb::Progress* p) {
            p->set_texels_done(texels);
            p->set_texels_total(total);
          });
        },
        &affinity);
    if (!results.ok()) return results.status();
    // The worker that gathered a point keeps its row: later tasks of it wait for that worker.
    for (size_t i = 0, first = 0; i < affinity.done_by.size(); first += counts[i], ++i)
      for (size_t k = first; k < first + counts[i]; ++k)
        if (points[k].texel != GatherPoint::kNoTexel && !affinity.done_by[i].empty())
          holders_.Set(points[k].texel, affinity.done_by[i]);
    out->clear();
    out->reserve(points.size());
    for (size_t i = 0; i < results->size(); ++i) {
      pb::GatherResult r;
      if (!r.ParseFromString((*results)[i]))
        return absl::DataLossError("a gather result does not parse (worker bug)");
      auto v = UnpackValues(r.values(), counts[i]);
      if (!v.ok()) return v.status();
      env_.counters->hemicubes += static_cast<int64_t>(counts[i]);
      out->insert(out->end(), v->begin(), v->end());
      counted_.chunks_drawn += r.chunks_drawn();
      counted_.chunks_culled += r.chunks_culled();
      counted_.chunks_coarse += r.chunks_coarse();
      counted_.triangles_drawn += r.triangles_drawn();
      counted_.triangles_hidden += r.triangles_hidden();
      counted_.triangles_no_pixel += r.triangles_no_pixel();
      rendered_ += r.hemicubes_rendered();
      // Transport over all bakers: the tasks' own counts summed (exact, also on replay).
      counted_.transport_used = counted_.transport_used || r.transport_used();
      counted_.transport_rows_kept += r.rows_kept();
      counted_.transport_rows_not_kept += r.rows_not_kept();
      counted_.transport_rows_applied += r.rows_applied();
      counted_.transport_bytes += r.transport_bytes();
      counted_.transport_entries += r.transport_entries();
      counted_.capture_seconds += r.capture_seconds();
      counted_.capture_gl_seconds += r.capture_gl_seconds();
      counted_.capture_row_seconds += r.capture_row_seconds();
      if (counted_.transport_reused_from.empty())
        counted_.transport_reused_from = r.transport_reused_from();
    }
    return absl::OkStatus();
  }

  std::string Renderer() const override { return "rad-baker serve workers"; }
  bool ExactDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) override {
    return direct_.Evaluate(points, lights_.get(), out);
  }
  int64_t hemicubes_rendered() const override { return rendered_; }
  // What the bakers counted (chunks, transport rows), summed over the tasks; GL names empty;
  // the first task's (in task order) transport_reused_from.
  const BakeRendererInfo& counted() const { return counted_; }
  // Relight: the bakers that held an earlier bake's rows of the same transport key, so the
  // first pass's tasks go to them.
  void SeedHolders(TexelHolders h) { holders_ = std::move(h); }
  // Who holds which rows now, for later bakes of the same transport key.
  TexelHolders TakeHolders() { return std::move(holders_); }

 private:
  // The worker holding the rows of most of points[first, first + n) ("" when none is known).
  std::string Holder(const std::vector<GatherPoint>& points, size_t first, size_t n) const {
    std::map<std::string, size_t> votes;
    for (size_t k = first; k < first + n; ++k)
      if (const std::string* w = holders_.At(points[k].texel)) ++votes[*w];
    std::string best;
    size_t most = 0;
    for (const auto& [worker, count] : votes)
      if (count > most) {
        best = worker;
        most = count;
      }
    return best;
  }

  const StageEnv& env_;
  std::string job_;
  BlobDigest context_, lightmap_;
  AnalyticDirectLight direct_;
  std::unique_ptr<PunctualDirect> lights_;  // null without punctual lights; no memo (one call)
  int bakers_;
  int64_t* cursor_;
  int64_t rendered_ = 0;
  BakeRendererInfo counted_{.transport_counted = true};
  // Per atlas texel: the worker that last gathered it (soft state: lost on a restart, which
  // costs captures, never values).
  TexelHolders holders_;
};

// A finished bake with the same key whose files are all still stored.
bool ReuseCachedBake(const StageEnv& env, JobPlan* plan) {
  auto rec = env.store->GetJob(plan->job_id);
  if (!rec.ok()) return false;
  auto cached = env.store->FindBakeJob(rec->bake_key);
  if (!cached.ok() || cached->id == plan->job_id) return false;
  auto cstate = ParsePlannerState(cached->meta);
  if (!cstate.ok() || !cstate->has_bake()) return false;
  for (const pb::OutputFile& f : cstate->bake().files())
    if (!env.blobs->Contains(FromProto(f.digest()))) return false;
  *plan->state.mutable_bake() = cstate->bake();
  plan->state.set_bake_cached_from(cached->id);
  plan->state.set_trace_cursor(0);
  plan->skipped.push_back(
      absl::StrCat("bake: reused from job ", cached->id, " (same scene files and bake settings)"));
  env.board->Update(plan->job_id, [](JobProgressBoard::Entry* e) { e->bake_cached = true; });
  spdlog::info("event=bake_cached job={} from={}", plan->job_id, cached->id);
  return true;
}

// The skip note of a relit bake (`rendered` < 0: not known, after a restart).
std::string RelightNote(const std::string& from, int64_t rendered) {
  std::string note = absl::StrCat("bake: transport reused from job ", from,
                                  " (same geometry, atlas and gather settings; other materials)");
  if (rendered >= 0) absl::StrAppend(&note, ": ", rendered, " hemicubes rendered");
  return note;
}

// The solve's progress after each pass: pass, residual, estimated error, ETA.
void ReportPass(const StageEnv& env, const std::string& job_id, const BakeSettings& bs,
                const PassStats& ps, std::vector<double>* pass_seconds) {
  pass_seconds->push_back(ps.seconds);
  double eta = -1;
  const double tol = bs.tolerance;
  const float ratio = std::max({ps.ratio.x, ps.ratio.y, ps.ratio.z});
  const int left_max = bs.max_passes - ps.pass;
  double seconds = 0;  // since the solve started
  for (double s : *pass_seconds) seconds += s;
  const double mean = seconds / static_cast<double>(pass_seconds->size());
  if (left_max <= 0 || (tol > 0 && ps.estimated_error <= tol)) {
    eta = 0;
  } else if (tol <= 0) {  // every pass runs
    eta = left_max * mean;
  } else if (ps.ratio_measured && ratio > 0 && ratio < 1) {
    const double passes = std::ceil(std::log(tol / ps.estimated_error) / std::log(ratio));
    eta = std::min<double>(left_max, std::max(1.0, passes)) * mean;
  }
  spdlog::info("event=pass job={} pass={} residual={:.3e} estimated_error={:.3e}", job_id, ps.pass,
               ps.residual, ps.estimated_error);
  env.Progress(job_id, [&](pb::Progress* p) {
    if (p->passes_size() >= ps.pass)
      p->mutable_passes()->DeleteSubrange(ps.pass - 1, p->passes_size() - ps.pass + 1);
    pb::PassSummary* s = p->add_passes();
    s->set_pass(static_cast<uint32_t>(ps.pass));
    s->set_residual(ps.residual);
    s->set_estimated_error(ps.estimated_error);
    s->set_seconds(seconds);
    s->set_gathered(ps.gathered);
    s->set_interpolated(ps.interpolated);
    s->set_skipped_converged(ps.skipped_converged);
    s->set_rendered(ps.rendered);
    p->set_pass(static_cast<uint32_t>(ps.pass + 1));
    p->set_passes_done(static_cast<uint32_t>(ps.pass));
    p->set_residual(ps.residual);
    p->set_estimated_error(ps.estimated_error);
    p->set_eta_seconds(eta);
  });
}

// The web UI's view of a running bake (ServiceOptions::live_lightmaps): DIR/live/scene.gltf
// (+ scene.bin, base colour textures) and settings.json at the start, then each pass's
// lightmaps in DIR/live/passes/<N>/lightmaps/ (written to a temporary name, then renamed, so a
// reader sees a whole pass or none). Failures are logged and cost the bake nothing.
class LiveBakeFiles {
 public:
  LiveBakeFiles(const StageEnv& env, const JobPlan& plan)
      : env_(env), job_(plan.job_id), dir_(fs::path(plan.dir) / "live") {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    fs::create_directories(dir_ / "passes", ec);
    std::vector<std::string> names;
    for (int p = 0; p < plan.bake.atlas.page_count; ++p)
      names.push_back(absl::StrFormat("page_%03d.exr", p));
    absl::Status st = WriteBakedGltf(plan.bake.scene, plan.bake.atlas, names, dir_.string());
    if (st.ok())
      st = WriteFileBytes((dir_ / "settings.json").string(),
                          SettingsToJson(plan.bake.settings).dump(2) + "\n");
    if (!st.ok())
      spdlog::warn("event=live_files job={} error=\"{}\"", job_, std::string(st.message()));
    ok_ = st.ok();
  }
  void Pass(int pass, const Lightmap& lm) {
    if (!ok_) return;
    const fs::path tmp = dir_ / "passes" / absl::StrCat(pass, ".tmp");
    const fs::path final_dir = dir_ / "passes" / absl::StrCat(pass);
    std::error_code ec;
    fs::remove_all(tmp, ec);
    auto files = WriteLightmapExr(lm, (tmp / "lightmaps").string());
    if (files.ok()) {
      fs::remove_all(final_dir, ec);
      fs::rename(tmp, final_dir, ec);
    }
    if (!files.ok() || ec) {
      spdlog::warn("event=live_files job={} pass={} error=\"{}\"", job_, pass,
                   files.ok() ? ec.message() : std::string(files.status().message()));
      return;
    }
    env_.Progress(job_,
                  [&](pb::Progress* p) { p->set_lightmap_pass(static_cast<uint32_t>(pass)); });
  }

 private:
  const StageEnv& env_;
  std::string job_;
  fs::path dir_;
  bool ok_ = false;
};

// Bakes with gather tasks; the bake's files become blobs named in plan->state.bake.
absl::Status Bake(const StageEnv& env, JobPlan* plan) {
  PreparedBake& bake = plan->bake;
  const BakeSettings& bs = bake.settings.bake;
  env.Progress(plan->job_id, [&](pb::Progress* p) {
    p->set_stage("bake");
    p->set_max_passes(static_cast<uint32_t>(bs.max_passes));
    for (const std::string& s : plan->skipped) p->add_skipped(s);
  });
  if (auto st = BuildBakeAtlas(&bake, env.max_texels); !st.ok()) return st;
  pb::BakeContext ctx;
  *ctx.mutable_files() = plan->req.files();
  ctx.set_scene(plan->req.scene());
  *ctx.mutable_spec() = plan->req.spec();
  auto ctx_digest = env.blobs->Put(ctx.SerializeAsString());
  if (!ctx_digest.ok()) return ctx_digest.status();
  if (!plan->state.has_gather_bakers()) {
    plan->state.set_gather_bakers(env.workers->Count(pb::WORKER_KIND_BAKER));
    if (auto st = env.Save(plan->job_id, plan->state); !st.ok()) return st;
  }
  TaskGatherer gatherer(env, plan->job_id, *ctx_digest, bake.scene, plan->state.gather_bakers(),
                        &plan->cursor);
  // Relight: an earlier bake with this transport key left rows on some bakers.
  const std::string transport_key =
      bs.transport_memory_mb > 0 ? TransportKey(bake.scene, bake.atlas, bs) : "";
  if (!transport_key.empty())
    if (auto held = env.transport->Find(transport_key)) {
      spdlog::info("event=transport_holders job={} from={}", plan->job_id, held->job);
      gatherer.SeedHolders(*std::move(held));
    }
  SolveOptions so;
  std::vector<double> pass_seconds;
  so.on_pass = [&](const PassStats& ps) { ReportPass(env, plan->job_id, bs, ps, &pass_seconds); };
  std::optional<LiveBakeFiles> live;
  if (env.live_lightmaps) {
    live.emplace(env, *plan);
    so.on_pass_lightmap = [&](const PassStats& ps, const Lightmap& lm) { live->Pass(ps.pass, lm); };
  }
  env.Progress(plan->job_id, [](pb::Progress* p) { p->set_pass(1); });
  const auto t_bake = std::chrono::steady_clock::now();
  auto solve = SolveRadiosity(bake.scene, bake.atlas, bs, &gatherer, so);
  if (!solve.ok()) return solve.status();
  const double bake_seconds = SecondsSince(t_bake);
  if (!transport_key.empty()) {
    TexelHolders holders = gatherer.TakeHolders();
    holders.job = plan->job_id;
    env.transport->Put(transport_key, std::move(holders));
  }
  const std::string& reused = gatherer.counted().transport_reused_from;
  if (!reused.empty()) {
    plan->state.set_transport_reused_from(reused);
    plan->skipped.push_back(RelightNote(reused, solve->total_rendered));
    env.Progress(plan->job_id, [&](pb::Progress* p) { p->add_skipped(plan->skipped.back()); });
  }
  env.Progress(plan->job_id, [](pb::Progress* p) { p->set_stage("write"); });

  const fs::path bake_dir = fs::path(plan->dir) / "bake";
  std::error_code ec;
  fs::remove_all(bake_dir, ec);
  fs::create_directories(bake_dir, ec);
  auto rec = env.store->GetJob(plan->job_id);
  const GlRendererParts gl = SplitGlRendererId(rec.ok() ? rec->gl_renderer : "");
  BakeFinishInputs in;
  in.scene_label = plan->req.scene();
  in.renderer = gatherer.counted();
  in.renderer.gl_renderer = gl.renderer;
  in.renderer.gl_version = gl.version;
  in.renderer.gl_platform = "rad-baker serve workers";
  in.bake_seconds = bake_seconds;
  in.out_dir = bake_dir.string();
  in.complete_report = [&](nlohmann::json* report) {
    (*report)["timing"] = {{"bake_seconds", bake_seconds}};
  };
  auto finished = FinishBake(bake, *solve, in);
  if (!finished.ok()) return finished.status();

  std::vector<pb::OutputFile> files;
  for (const auto& e : fs::recursive_directory_iterator(bake_dir, ec)) {
    if (!e.is_regular_file()) continue;
    auto d = env.blobs->PutFile(e.path().string());
    if (!d.ok()) return d.status();
    pb::OutputFile f;
    f.set_name(fs::relative(e.path(), bake_dir).generic_string());
    *f.mutable_digest() = ToProto(*d);
    files.push_back(std::move(f));
  }
  std::sort(files.begin(), files.end(),
            [](const pb::OutputFile& a, const pb::OutputFile& b) { return a.name() < b.name(); });
  plan->state.mutable_bake()->mutable_files()->Assign(files.begin(), files.end());
  plan->state.set_trace_cursor(plan->cursor);
  return absl::OkStatus();
}

}  // namespace

absl::Status RunBakeStage(const StageEnv& env, JobPlan* plan) {
  if (plan->state.has_bake()) {  // done before a restart
    if (!plan->state.bake_cached_from().empty())
      env.board->Update(plan->job_id, [](JobProgressBoard::Entry* e) { e->bake_cached = true; });
    if (!plan->state.transport_reused_from().empty())
      plan->skipped.push_back(RelightNote(plan->state.transport_reused_from(), -1));
  } else {
    if (!ReuseCachedBake(env, plan))
      if (auto st = Bake(env, plan); !st.ok()) return st;
    if (auto st = env.Save(plan->job_id, plan->state); !st.ok()) return st;
  }
  plan->cursor = plan->state.trace_cursor();
  return absl::OkStatus();
}

}  // namespace rad
