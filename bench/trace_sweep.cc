#include "bench/trace_sweep.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/scene/image_io.h"
#include "core/util/sysinfo.h"
#include "worker/bake/baker.h"
#include "worker/trace/local_trace.h"

namespace rad {

int TraceSweep(const std::string& out_dir, bool quick) {
  std::filesystem::create_directories(out_dir);
  auto ctx = EglContext::Create({});
  if (!ctx.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", std::string(ctx.status().message()).c_str());
    return 3;
  }
  auto ref = ReadImage(std::string(RAD_SOURCE_DIR) + "/bench/cycles/cornell_glossy_reference.exr");
  if (!ref.ok()) return 1;
  BakeJob job;
  job.scene_path = std::string(RAD_SOURCE_DIR) + "/scenes/cornell_glossy/cornell_glossy.obj";
  auto spec = ParseJobSpecJson(R"({
    "camera": {"position": [278, 273, -800], "look_at": [278, 273, 0], "up": [0, 1, 0],
               "vertical_fov_deg": 39.3077},
    "image": {"width": 128, "height": 128},
    "bake": {"texel_size": 7.5, "hemicube_resolution": 64}})",
                               "trace bench");
  if (!spec.ok()) return 1;
  job.spec = *spec;
  job.out_dir = out_dir + "/glossy_bake";
  auto run = RunBake(job, ctx->get());
  if (!run.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", run.status().ToString().c_str());
    return 1;
  }
  const std::string device = CpuModel();
  std::printf("device: CPU=%s (%u threads); bake GL_RENDERER=%s\n", device.c_str(),
              std::thread::hardware_concurrency(), (*ctx)->renderer().c_str());
  std::ofstream csv(std::filesystem::path(out_dir) / "trace.csv");
  csv << "glossy_rays,samples_per_pixel,seconds,rays_per_second,block_l1,pixel_l1,"
         "estimated_relative_stderr\n";
  const std::vector<int> rays = quick ? std::vector<int>{1, 16} : std::vector<int>{1, 4, 16};
  const std::vector<int> spps = quick ? std::vector<int>{4} : std::vector<int>{1, 4, 16, 64};
  for (int g : rays)
    for (int spp : spps) {
      const std::string spec_path = out_dir + "/trace_spec.json";
      std::ofstream(spec_path) << absl::StrCat(R"({"image": {"samples_per_pixel": )", spp,
                                               R"(}, "trace": {"glossy_rays": )", g, "}}");
      auto loaded = LoadBake(job.out_dir, spec_path, 0);
      if (!loaded.ok()) return 1;
      const Tracer& t = *loaded->tracer;
      const auto start = std::chrono::steady_clock::now();
      RenderedImage r = RenderTiles(t, t.Tiles(), 0);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const RgbImage img{r.rect.width, r.rect.height, r.rgb};
      const std::vector<float>& var = r.variance;
      const TraceStats& stats = r.stats;
      const double traced = static_cast<double>(stats.samples - stats.untraced_samples +
                                                stats.reflection_rays + stats.shadow_rays);
      const double block = BlockRelativeL1(img, *ref, 8, 0.02);
      const double pixel = PixelRelativeL1(img, *ref, 0.01);
      const ImageError e = EstimateImageError(img.pixels, var);
      std::printf(
          "glossy_rays=%d spp=%d seconds=%.3f rays/s=%.3g block_l1=%.4f pixel_l1=%.4f "
          "estimated_rel_stderr=%.4f\n",
          g, spp, seconds, traced / seconds, block, pixel, e.mean_relative_stderr);
      std::fflush(stdout);
      csv << g << "," << spp << "," << seconds << "," << traced / seconds << "," << block << ","
          << pixel << "," << e.mean_relative_stderr << "\n";
    }
  std::printf("wrote %s/trace.csv\n", out_dir.c_str());
  return 0;
}

}  // namespace rad
