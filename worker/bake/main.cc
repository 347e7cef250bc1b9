// rad-baker: the radiosity worker.
//   rad-baker bake SCENE [--spec SPEC.json] --out DIR [--gpu N] [--shards N]
// Exit codes: 0 success; 1 bad input (scene, spec, limits; the message names file/line or
// field); 2 usage error; 3 no usable GL (EGL/driver failure) or an internal error.
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/crash.h"
#include "core/job_spec.h"
#include "worker/bake/baker.h"
#include "worker/bake/egl_context.h"

namespace {

int ExitCodeFor(const absl::Status& st) {
  switch (st.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kResourceExhausted:
    case absl::StatusCode::kFailedPrecondition:
      return 1;
    default:
      return 3;
  }
}

}  // namespace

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
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  // key=value messages; a JSON log format for collectors comes with the container stage.
  spdlog::set_pattern("%Y-%m-%d %H:%M:%S.%e %l %v");
  spdlog::set_default_logger(spdlog::stderr_color_mt("rad-baker"));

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
