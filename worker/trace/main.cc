// rad-tracer: the ray-tracing worker.
//   rad-tracer render --baked BAKE_DIR [--spec SPEC.json] --out DIR [--threads N] [--exposure EV]
//   rad-tracer render-tile --baked BAKE_DIR --tile X,Y [--spec SPEC.json] --out DIR
//   rad-tracer octree-view --baked BAKE_DIR [--spec SPEC.json] --out DIR
//   rad-tracer serve --server ADDR [--parallel N] [connection options]  (worker for rad-server)
//   rad-tracer run-task --server ADDR --task FILE                        (one saved task alone)
// Exit codes (core/util/exit_codes.h): 0 success; 1 bad input (bake directory, spec, files; the
// message names the file or field); 2 usage error; 3 internal error.
#include <algorithm>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/util/crash.h"
#include "core/util/exit_codes.h"
#include "core/util/logging.h"
#include "core/util/sysinfo.h"
#include "worker/serve/serve_cli.h"
#include "worker/trace/local_trace.h"
#include "worker/trace/trace_task.h"

int main(int argc, char** argv) {
  rad::InstallCrashHandler("rad-tracer", argc, argv);
  const std::vector<std::string> args(argv, argv + argc);

  CLI::App app{"rad-tracer: renders images of baked scenes (lightmaps + octree ray tracing)"};
  app.require_subcommand(1);
  rad::LocalTraceJob job;
  job.command_line = absl::StrJoin(args, " ");
  std::string tile;
  auto common = [&](CLI::App* c) {
    c->add_option("--baked", job.baked_dir,
                  "rad-baker output directory (report.json, scene.gltf, lightmaps/)")
        ->required();
    c->add_option("--spec", job.spec_path,
                  "job spec JSON: its camera, image, trace and seed override the bake's");
    c->add_option("--out", job.out_dir, "output directory")->required();
    c->add_option("--threads", job.threads, "worker threads (default: all cores)")
        ->check(CLI::Range(0, 4096));
  };
  auto* render =
      app.add_subcommand("render", "render every tile in this process, without a server");
  common(render);
  render->add_option("--exposure", job.exposure_stops, "PNG exposure in stops (default 0)")
      ->check(CLI::Range(-64.0, 64.0));
  auto* one =
      app.add_subcommand("render-tile", "render one tile alone (debugging): DIR/tile_X_Y.exr");
  common(one);
  one->add_option("--tile", tile, "tile corner X,Y in pixels (multiples of trace.tile_size)")
      ->required();
  auto* view =
      app.add_subcommand("octree-view", "debug image of the octree's leaf cells: DIR/octree.png");
  common(view);
  rad::ServeCommand serve;
  serve.options.program = "rad-tracer";
  serve.options.parallel = 0;  // default below: all cores
  rad::AddServeCommands(&app, &serve);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  rad::SetupLogging("rad-tracer", serve.log_format);
  if (serve.serve->parsed() || serve.run_task->parsed()) {
    const int cores = rad::UsableCores();
    if (serve.options.parallel <= 0) serve.options.parallel = cores;
    return rad::RunServeCommand(&serve,
                                [&](radiosity::v1::ConnectRequest* caps)
                                    -> absl::StatusOr<std::unique_ptr<rad::TaskHandler>> {
                                  caps->set_kind(radiosity::v1::WORKER_KIND_TRACER);
                                  caps->set_threads(serve.options.parallel);
                                  return std::make_unique<rad::TraceTaskHandler>(
                                      serve.options.cache_dir + "/work", serve.options.parallel);
                                });
  }
  if (one->parsed()) {
    std::vector<std::string> xy = absl::StrSplit(tile, ',');
    rad::TileRect t;
    if (xy.size() != 2 || !absl::SimpleAtoi(xy[0], &t.x0) || !absl::SimpleAtoi(xy[1], &t.y0)) {
      spdlog::error("--tile {}: expected X,Y", tile);
      return 2;
    }
    job.tile = t;
  }
  job.octree_view = view->parsed();
  const absl::Status st = rad::RunLocalTrace(job);
  if (!st.ok()) spdlog::error("{}", st.ToString());
  return rad::ExitCodeFor(st);
}
