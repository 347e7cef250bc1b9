// The trace stage: the image cut into the tile plan (core/trace/tiles.h), one trace_tile task
// per tile on the tracers, the tiles pasted together here and the image written.
#include <filesystem>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/scene/image_io.h"
#include "core/util/clock.h"
#include "rpc/convert.h"
#include "rpc/task_codec.h"
#include "server/planner/stage.h"
#include "server/task_kinds.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

absl::Status RunTraceStage(const StageEnv& env, JobPlan* plan, const std::string& out_dir,
                           nlohmann::json* report, std::vector<pb::OutputFile>* outputs) {
  const JobSettings& settings = plan->bake.settings;
  pb::TraceContext tctx;
  for (const pb::OutputFile& f : plan->state.bake().files()) {
    pb::SceneFile* sf = tctx.add_files();
    sf->set_name(f.name());
    *sf->mutable_digest() = f.digest();
  }
  // The bake is done: its settings come from the bake's report (TraceSpecFromBake), and
  // probes belong to the bake stage.
  *tctx.mutable_spec() = plan->req.spec();
  tctx.mutable_spec()->clear_bake();
  tctx.mutable_spec()->clear_probes();
  auto tctx_digest = env.blobs->Put(tctx.SerializeAsString());
  if (!tctx_digest.ok()) return tctx_digest.status();
  const ImageSettings& img = settings.image;
  const std::vector<TileRect> tiles = PlanTiles(img.width, img.height, settings.trace.tile_size);
  std::vector<std::string> payloads;
  for (const TileRect& r : tiles) {
    pb::TraceTileTask t;
    *t.mutable_context() = ToProto(*tctx_digest);
    t.set_x0(r.x0);
    t.set_y0(r.y0);
    t.set_width(r.width);
    t.set_height(r.height);
    payloads.push_back(t.SerializeAsString());
  }
  env.Progress(plan->job_id, [&](pb::Progress* p) {
    p->set_stage("trace");
    p->set_tiles_total(static_cast<int64_t>(tiles.size()));
    p->set_eta_seconds(-1);
    if (p->skipped_size() == 0)
      for (const std::string& s : plan->skipped) p->add_skipped(s);
  });
  const auto t_trace = std::chrono::steady_clock::now();
  auto results = RunTaskGroup(
      env, plan->job_id, &plan->cursor, kTraceTileTask, payloads, [&](int64_t done, int64_t) {
        env.Progress(plan->job_id, [&](pb::Progress* p) { p->set_tiles_done(done); });
      });
  if (!results.ok()) return results.status();
  const double trace_seconds = SecondsSince(t_trace);
  env.Progress(plan->job_id, [](pb::Progress* p) { p->set_stage("write"); });

  RenderedImage image = BlankImageFor(tiles);
  double worker_seconds = 0;
  for (size_t i = 0; i < tiles.size(); ++i) {
    pb::TraceTileResult m;
    if (!m.ParseFromString((*results)[i]))
      return absl::DataLossError("a tile result does not parse (worker bug)");
    auto tile = FromProto(m, tiles[i]);
    if (!tile.ok()) return tile.status();
    worker_seconds += m.seconds();
    env.counters->rays += tile->stats.RaysTraced();
    PasteTile(*tile, &image);
  }
  const RgbImage rgb{img.width, img.height, image.rgb};
  if (auto st = WriteExr((fs::path(out_dir) / "image.exr").string(), rgb); !st.ok()) return st;
  if (auto st = WritePng((fs::path(out_dir) / "image.png").string(), rgb); !st.ok()) return st;
  nlohmann::json trace =
      TraceResultsJson(image.stats, settings, plan->specular, plan->bake.scene.HasEmitters(),
                       image.rgb, image.variance, trace_seconds);
  for (const auto& w : trace["view"]["warnings"])
    spdlog::warn("event=view_warning job={} warning=\"{}\"", plan->job_id, w.get<std::string>());
  trace["settings"] = TraceSettingsJson(settings);
  trace["timing"] = {{"trace_seconds", trace_seconds}, {"worker_seconds", worker_seconds}};
  trace["tiles"] = tiles.size();
  (*report)["image"] = trace;
  for (const char* name : {"image.exr", "image.png"}) {
    auto d = env.blobs->PutFile((fs::path(out_dir) / name).string());
    if (!d.ok()) return d.status();
    pb::OutputFile f;
    f.set_name(name);
    *f.mutable_digest() = ToProto(*d);
    outputs->push_back(std::move(f));
  }
  return absl::OkStatus();
}

}  // namespace rad
