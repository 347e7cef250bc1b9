// rad-baker: the radiosity worker.
//   rad-baker bake SCENE [--spec SPEC.json] --out DIR [--gpu N] [--shards N]
//   rad-baker serve --server ADDR [--gpu N] [connection options]   (worker for rad-server)
//   rad-baker run-task --server ADDR --task FILE [--gpu N]          (one saved task alone)
// Exit codes (core/util/exit_codes.h): 0 success; 1 bad input (scene, spec, limits, files; the
// message names file/line or field); 2 usage error; 3 no usable GL (EGL/driver failure) or
// an internal error.
#include <string>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/scene/job_spec.h"
#include "core/util/crash.h"
#include "core/util/exit_codes.h"
#include "core/util/logging.h"
#include "rpc/convert.h"
#include "worker/bake/bake_task.h"
#include "worker/bake/baker.h"
#include "worker/bake/egl_context.h"
#include "worker/serve/serve_cli.h"

using rad::ExitCodeFor;

int main(int argc, char** argv) {
  rad::InstallCrashHandler("rad-baker", argc, argv);

  CLI::App app{"rad-baker: bakes radiosity lightmaps with hemicubes on headless OpenGL (EGL)"};
  app.require_subcommand(1);
  auto* bake = app.add_subcommand("bake", "bake one scene in this process, without a server");
  std::string scene, spec_path, out;
  int gpu = -1, shards = 1;
  bake->add_option("SCENE", scene, "scene file (.obj, .gltf, .glb)")->required();
  bake->add_option("--spec", spec_path,
                   "job spec JSON (radiosity.v1.JobSpec); defaults apply without it");
  bake->add_option("--out", out, "output directory (lightmaps/, scene.gltf, report.json)")
      ->required();
  bake->add_option("--gpu", gpu, "EGL device index (NVIDIA: the GPU); default: Mesa surfaceless")
      ->check(CLI::NonNegativeNumber);
  bake->add_option("--shards", shards,
                   "split every gather list into N parts (results are identical)")
      ->check(CLI::Range(1, 4096));
  rad::ServeCommand serve;
  serve.options.program = "rad-baker";
  rad::AddServeCommands(&app, &serve);
  for (CLI::App* c : {serve.serve, serve.run_task})
    c->add_option("--gpu", gpu, "EGL device index (NVIDIA: the GPU); default: Mesa surfaceless")
        ->check(CLI::NonNegativeNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  // key=value messages; serve --log-format json for log collectors.
  rad::SetupLogging("rad-baker", serve.log_format);

  if (serve.serve->parsed() || serve.run_task->parsed()) {
    std::unique_ptr<rad::EglContext> ctx;
    return rad::RunServeCommand(
        &serve,
        [&](radiosity::v1::ConnectRequest* caps)
            -> absl::StatusOr<std::unique_ptr<rad::TaskHandler>> {
          if (serve.options.parallel != 1)  // tasks run on the thread whose context is current
            return absl::InvalidArgumentError(
                "--parallel: a baker computes one task at a time (one GL context); start one "
                "baker per GPU instead");
          auto c = rad::EglContext::Create({gpu});
          if (!c.ok())
            return absl::InternalError(
                absl::StrCat("no OpenGL 4.5 context: ", c.status().message()));
          ctx = *std::move(c);
          caps->set_kind(radiosity::v1::WORKER_KIND_BAKER);
          // Bit-identical bakes need the same renderer and driver version.
          caps->set_gl_renderer(rad::GlRendererId(ctx->renderer(), ctx->version()));
          caps->set_threads(1);
          spdlog::info("gl_renderer=\"{}\" gl_version=\"{}\" egl_platform={}", ctx->renderer(),
                       ctx->version(), ctx->platform());
          return std::make_unique<rad::BakeTaskHandler>(ctx.get(),
                                                        serve.options.cache_dir + "/work");
        });
  }
  rad::BakeJob job;
  job.scene_path = scene;
  job.out_dir = out;
  job.shards = shards;
  if (!spec_path.empty()) {
    auto spec = rad::ReadJobSpecFile(spec_path);
    if (!spec.ok()) {
      std::fprintf(stderr, "rad-baker: %s\n", std::string(spec.status().message()).c_str());
      return 1;
    }
    job.spec = *spec;
  }
  auto ctx = rad::EglContext::Create({gpu});
  if (!ctx.ok()) {
    std::fprintf(stderr, "rad-baker: no OpenGL 4.5 context: %s\n",
                 std::string(ctx.status().message()).c_str());
    return ExitCodeFor(ctx.status()) == 1 ? 1 : 3;
  }
  spdlog::info("gl_renderer=\"{}\" gl_version=\"{}\" egl_platform={}", (*ctx)->renderer(),
               (*ctx)->version(), (*ctx)->platform());
  auto run = rad::RunBake(job, ctx->get());
  if (!run.ok()) {
    std::fprintf(stderr, "rad-baker: %s\n", std::string(run.status().message()).c_str());
    return ExitCodeFor(run.status());
  }
  spdlog::info("done out={} passes={} stop={} estimated_error={:.3e}", out,
               run->solve.passes.size(), run->solve.stop_reason,
               run->report["estimated_remaining_error"].get<double>());
  return 0;
}
