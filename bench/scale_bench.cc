// Protobuf (via gl_gatherer.h) before OpenImageIO (via the scene loader).
#include "worker/bake/gl_gatherer.h"

#include "bench/scale_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/bake/bake_pipeline.h"
#include "core/bake/gather_lod.h"
#include "core/bake/lightmap.h"
#include "core/trace/octree.h"
#include "core/util/clock.h"
#include "core/util/sysinfo.h"
#include "testing/scale_scene.h"
#include "worker/bake/egl_context.h"

namespace rad {
namespace {

using nlohmann::json;

// Relative L1 of `h` against `ref` over texels valid in both, and the 99th percentile of the
// per-texel relative difference (texels over 1% of the mean only).
json Difference(const SolveResult& h, const SolveResult& ref) {
  double num = 0, den = 0, mean = 0;
  int64_t n = 0;
  for (size_t i = 0; i < ref.h.size(); ++i)
    if (ref.valid[i] && h.valid[i]) {
      mean += ref.h[i].r + ref.h[i].g + ref.h[i].b;
      ++n;
    }
  mean /= std::max<int64_t>(1, n);
  std::vector<double> rel;
  for (size_t i = 0; i < ref.h.size(); ++i) {
    if (!ref.valid[i] || !h.valid[i]) continue;
    const double a = h.h[i].r + h.h[i].g + h.h[i].b, b = ref.h[i].r + ref.h[i].g + ref.h[i].b;
    for (int k = 0; k < 3; ++k) {
      num += std::fabs(static_cast<double>(h.h[i][k]) - ref.h[i][k]);
      den += std::fabs(static_cast<double>(ref.h[i][k]));
    }
    if (b > 0.01 * mean) rel.push_back(std::fabs(a - b) / b);
  }
  std::sort(rel.begin(), rel.end());
  return {{"relative_l1", den > 0 ? num / den : 0.0},
          {"p99_texel", rel.empty() ? 0.0 : rel[rel.size() * 99 / 100]},
          {"max_texel", rel.empty() ? 0.0 : rel.back()}};
}

// Full-geometry bakes of larger scenes take hours here; their sample gathers still run.
constexpr size_t kMaxFullBakeTriangles = 100000;

// Every k-th atlas texel (about 2,400: several batches, so that the pipelined planning and row
// building are in the figure) gathered once by a fresh gatherer at each lod_pixels with `lightmap`
// as the previous pass (so direct and bounced light are both in H): hemicubes per second, and the
// relative L1 of H against the full geometry's gathers. Before the timed gather the gatherer
// gathers a batch of other texels (halfway between the sampled ones, so no kept transport row
// answers a timed one): the first draws compile llvmpipe's shader variants (~0.1-0.2 s), which
// a bake pays once.
json SampleGathers(const Scene& scene, const Atlas& atlas, BakeSettings b, const Lightmap& lightmap,
                   const std::vector<double>& lods) {
  std::vector<GatherPoint> points, warm_up;
  const size_t stride = std::max<size_t>(1, atlas.texels.size() / 2400);
  for (size_t i = 0; i < atlas.texels.size(); i += stride) {
    points.push_back({atlas.texels[i].position, atlas.texels[i].normal, static_cast<uint32_t>(i)});
    const size_t w = i + stride / 2;
    if (stride > 1 && w < atlas.texels.size() && warm_up.size() < static_cast<size_t>(b.batch_size))
      warm_up.push_back(
          {atlas.texels[w].position, atlas.texels[w].normal, static_cast<uint32_t>(w)});
  }
  json out = json::array();
  std::vector<GatherValue> full;
  for (double lp : lods) {
    b.lod_pixels = lp;
    auto g = GlGatherer::Create(scene, atlas, GlGathererOptions::ForBake(b));
    if (!g.ok() || !(*g)->SetLightmap(lightmap).ok()) return out;
    std::vector<GatherValue> values;
    if (!(*g)->Gather(warm_up, &values).ok()) return out;
    const GlGathererStats before = (*g)->stats();
    const auto t0 = std::chrono::steady_clock::now();
    if (!(*g)->Gather(points, &values).ok()) return out;
    const double seconds = SecondsSince(t0);
    const GlGathererStats& st = (*g)->stats();
    const double faces = std::max(1.0, 5.0 * static_cast<double>(st.hemicubes - before.hemicubes));
    json r = {
        {"lod_pixels", lp},
        {"points", points.size()},
        {"seconds", seconds},
        {"hemicubes_per_second", points.size() / std::max(1e-9, seconds)},
        {"triangles_per_face", (st.triangles_drawn - before.triangles_drawn) / faces},
        {"triangles_hidden_per_face", (st.triangles_hidden - before.triangles_hidden) / faces},
        {"triangles_no_pixel_per_face",
         (st.triangles_no_pixel - before.triangles_no_pixel) / faces},
        // Leaves of 64 triangles drawn whole, and stood for by a simplified mesh.
        {"leaves_full_per_face", (st.chunks_drawn - before.chunks_drawn) / faces},
        {"leaves_coarse_per_face", (st.chunks_coarse - before.chunks_coarse) / faces},
        {"capture_gl_seconds", st.capture_gl_seconds - before.capture_gl_seconds},
        {"capture_row_seconds", st.capture_row_seconds - before.capture_row_seconds},
        {"plan_seconds", st.plan_seconds - before.plan_seconds}};
    if (lp == 0) {
      full = values;
    } else if (!full.empty()) {
      double num = 0, den = 0;
      for (size_t i = 0; i < values.size(); ++i)
        for (int k = 0; k < 3; ++k) {
          num += std::fabs(static_cast<double>(values[i].h[k]) - full[i].h[k]);
          den += std::fabs(static_cast<double>(full[i].h[k]));
        }
      r["h_relative_l1_vs_full"] = den > 0 ? num / den : 0.0;
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace

// A smooth, position-dependent stand-in for a bake's lightmap (--sample-only): a lookup of the
// wrong texel shows as a wrong value, as with a real one.
Lightmap SyntheticLightmap(const Scene& scene, const Atlas& atlas) {
  const float s = std::max(1e-30f, scene.bounds.Diagonal() / 8);
  std::vector<vec3> h(atlas.texels.size());
  for (size_t i = 0; i < h.size(); ++i) {
    const vec3 p = atlas.texels[i].position / s;
    h[i] = vec3(1.0f + 0.5f * std::sin(p.x) * std::cos(p.z), 1.0f + 0.4f * std::cos(p.y + p.x),
                1.0f + 0.3f * std::sin(p.z - p.y));
  }
  return BuildLightmap(atlas, h, std::vector<uint8_t>(h.size(), 1));
}

int ScaleBench(const std::string& out_dir, bool quick, std::vector<int64_t> sizes,
               std::vector<double> lods, bool sample_only) {
  std::filesystem::create_directories(out_dir);
  auto ctx = EglContext::Create({});
  if (!ctx.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", std::string(ctx.status().message()).c_str());
    return 3;
  }
  json summary;
  summary["device"] = {{"gl_renderer", (*ctx)->renderer()}, {"cpu", CpuModel()}};
  std::printf("device: GL_RENDERER=%s CPU=%s\n", (*ctx)->renderer().c_str(), CpuModel().c_str());
  if (sizes.empty())
    sizes = quick ? std::vector<int64_t>{2000, 25000} : std::vector<int64_t>{2000, 25000, 250000};
  if (lods.empty()) lods = {0.5, 1.0};
  lods.erase(std::remove(lods.begin(), lods.end(), 0.0), lods.end());
  lods.insert(lods.begin(), 0.0);
  json cases = json::array();
  for (int64_t size : sizes) {
    auto path = testing::WriteScaleScene(out_dir + "/scale_scenes",
                                         std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box", size);
    if (!path.ok()) {
      std::fprintf(stderr, "rad-bench: %s\n", std::string(path.status().message()).c_str());
      return 1;
    }
    radiosity::v1::JobSpec spec;
    spec.mutable_bake()->set_texel_size(20);
    spec.mutable_bake()->set_hemicube_resolution(32);
    auto bake = PrepareBake(*path, spec, SceneLimits{});
    if (!bake.ok()) {
      std::fprintf(stderr, "rad-bench: %s\n", std::string(bake.status().message()).c_str());
      return 1;
    }
    const Scene& scene = bake->scene;
    json c = {{"scene", std::filesystem::path(*path).filename().string()},
              {"triangles", scene.TriangleCount()},
              {"texels", bake->atlas.texels.size()},
              {"load_seconds", bake->load_seconds},
              {"atlas_seconds", bake->atlas_seconds}};
    auto t0 = std::chrono::steady_clock::now();
    const Octree octree = Octree::Build(scene.positions, OctreeOptions{});
    c["octree_seconds"] = SecondsSince(t0);
    t0 = std::chrono::steady_clock::now();
    const GatherLod lod = BuildGatherLod(scene, bake->atlas, GatherLodOptions{});
    c["lod_seconds"] = SecondsSince(t0);
    c["lod_triangles"] = lod.lod_triangles();
    c["lod_levels"] = lod.levels;
    json runs = json::array();
    SolveResult reference;
    Lightmap last;
    for (double lp : sample_only ? std::vector<double>{} : lods) {
      if (lp == 0 && scene.TriangleCount() > kMaxFullBakeTriangles) {
        runs.push_back({{"lod_pixels", 0.0}, {"skipped", "full geometry: hours on llvmpipe"}});
        continue;
      }
      BakeSettings b = bake->settings.bake;
      b.lod_pixels = lp;
      t0 = std::chrono::steady_clock::now();
      auto g = GlGatherer::Create(scene, bake->atlas, GlGathererOptions::ForBake(b));
      if (!g.ok()) {
        std::fprintf(stderr, "rad-bench: %s\n", std::string(g.status().message()).c_str());
        return 1;
      }
      const double setup = SecondsSince(t0);
      t0 = std::chrono::steady_clock::now();
      auto solved = SolveRadiosity(scene, bake->atlas, b, g->get());
      if (!solved.ok()) {
        std::fprintf(stderr, "rad-bench: %s\n", std::string(solved.status().message()).c_str());
        return 1;
      }
      const double seconds = SecondsSince(t0);
      const GlGathererStats& st = (*g)->stats();
      const double faces = std::max<double>(1, static_cast<double>(st.hemicubes) * 5);
      json r = {{"lod_pixels", lp},
                {"gatherer_setup_seconds", setup},
                {"bake_seconds", seconds},
                {"passes", solved->passes.size()},
                {"hemicubes", st.hemicubes},
                {"capture_seconds", st.capture_seconds},
                {"capture_gl_seconds", st.capture_gl_seconds},
                {"hemicubes_per_second", st.hemicubes / std::max(1e-9, st.capture_seconds)},
                {"gl_hemicubes_per_second", st.hemicubes / std::max(1e-9, st.capture_gl_seconds)},
                {"triangles_per_face", st.triangles_drawn / faces},
                {"chunks_drawn_per_face", st.chunks_drawn / faces},
                {"chunks_coarse_per_face", st.chunks_coarse / faces},
                {"chunks_culled_per_face", st.chunks_culled / faces}};
      last = solved->lightmap;
      if (lp == 0)
        reference = *std::move(solved);
      else if (!reference.h.empty())
        r["difference_vs_full"] = Difference(*solved, reference);
      std::printf("scale %s triangles=%zu %s\n", c["scene"].get<std::string>().c_str(),
                  scene.TriangleCount(), r.dump().c_str());
      std::fflush(stdout);
      runs.push_back(r);
    }
    c["bakes"] = runs;
    if (sample_only) last = SyntheticLightmap(scene, bake->atlas);
    c["sample"] = SampleGathers(scene, bake->atlas, bake->settings.bake, last, lods);
    std::printf("scale_sample %s\n", c["sample"].dump().c_str());
    c["peak_resident_mb"] = PeakMemoryBytes() / 1048576.0;
    std::printf("scale_case %s\n", c.dump().c_str());
    cases.push_back(c);
  }
  summary["cases"] = cases;
  std::ofstream(std::filesystem::path(out_dir) / "scale.json") << summary.dump(2) << "\n";
  std::printf("wrote %s/scale.json\n", out_dir.c_str());
  return 0;
}

}  // namespace rad
