#include "worker/bake/baker.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "core/util/clock.h"
#include "core/util/sysinfo.h"

namespace rad {
absl::StatusOr<BakeRun> RunBake(const BakeJob& job, EglContext* gl) {
  const auto t_start = std::chrono::steady_clock::now();
  BakeRun run;
  auto bake = PrepareBake(job.scene_path, job.spec, job.limits);
  if (!bake.ok()) return bake.status();
  run.bake = *std::move(bake);
  const PreparedBake& b = run.bake;

  auto gatherer = GlGatherer::Create(b.scene, b.atlas, GlGathererOptions::ForBake(b.settings.bake));
  if (!gatherer.ok()) return gatherer.status();
  const auto t_bake0 = std::chrono::steady_clock::now();
  SolveOptions so;
  so.shards = job.shards;
  so.on_pass = [&](const PassStats& p) {
    spdlog::info(
        "pass={} residual={:.3e} estimated_error={:.3e} gathered={} interpolated={} skipped={} "
        "seconds={:.2f}",
        p.pass, p.residual, p.estimated_error, p.gathered, p.interpolated,
        p.skipped_converged + p.skipped_invalid, p.seconds);
    if (job.on_pass) job.on_pass(p);
  };
  auto solved = SolveRadiosity(b.scene, b.atlas, b.settings.bake, gatherer->get(), so);
  if (!solved.ok()) return solved.status();
  run.solve = *std::move(solved);
  const double t_bake = SecondsSince(t_bake0);
  run.gl = (*gatherer)->stats();

  BakeFinishInputs in;
  in.scene_label = job.scene_path;
  in.renderer = {gl->renderer(), gl->version(), gl->platform(), run.gl.chunks_drawn,
                 run.gl.chunks_culled};
  in.renderer.chunks_coarse = run.gl.chunks_coarse;
  in.renderer.triangles_drawn = run.gl.triangles_drawn;
  in.renderer.triangles_hidden = run.gl.triangles_hidden;
  in.renderer.triangles_no_pixel = run.gl.triangles_no_pixel;
  in.renderer.transport_counted = true;
  in.renderer.transport_used = run.gl.transport;
  in.renderer.transport_rows_kept = run.gl.rows_kept;
  in.renderer.transport_rows_not_kept = run.gl.rows_not_kept;
  in.renderer.transport_rows_applied = run.gl.rows_applied;
  in.renderer.transport_bytes = run.gl.transport_bytes;
  in.renderer.transport_entries = run.gl.transport_entries;
  in.renderer.capture_seconds = run.gl.capture_seconds;
  in.renderer.capture_gl_seconds = run.gl.capture_gl_seconds;
  in.renderer.capture_row_seconds = run.gl.capture_row_seconds;
  in.bake_seconds = t_bake;
  in.out_dir = job.out_dir;
  in.complete_report = [&](nlohmann::json* report) {
    (*report)["timing"] = {{"load_seconds", b.load_seconds},
                           {"atlas_seconds", b.atlas_seconds},
                           {"bake_seconds", t_bake},
                           {"total_seconds", SecondsSince(t_start)}};
    (*report)["peak_memory_bytes"] = PeakMemoryBytes();
  };
  auto finished = FinishBake(b, run.solve, in);
  if (!finished.ok()) return finished.status();
  run.probes = std::move(finished->probes);
  run.report = std::move(finished->report);
  return run;
}

}  // namespace rad
