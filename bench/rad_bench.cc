// rad-bench: benchmarks that measure run time against error (make bench; not in CI).
// Subcommands (docs/benchmarks.md):
//   rad-bench bake [--out DIR] [--reference EXR] [--quick]
//     Sweeps hemicube resolution x interpolation threshold x passes on the Cornell box
//     (error against a Cycles reference rendered with bench/cycles/render_cornell.py, and
//     against the closed-form direct light) and on an analytic case (the inside of a sphere,
//     closed-form mean), then measures the adaptive-sampling speed-up and the peak memory of a
//     2048 x 2048 lightmap. Writes DIR/bake.csv, DIR/bake_pareto.png, DIR/bake_summary.json.
//     It also runs bake-transport (bake_transport.csv/.png, summary "transport" and "relight").
//   rad-bench bake-transport [--out DIR] [--reference EXR] [--quick] [--gpu N]
//     re-gathering every pass vs transport rows at N = 32/64/128 and two texel sizes, and the
//     relight of the demo's bake (bench/transport_bench.h)
//   rad-bench scale [--out DIR] [--quick]   the Cornell box with a textured sphere of 2k, 25k
//     and 250k triangles: load, atlas, octree and LOD build times, hemicube rate at N = 32 and
//     the lightmap's difference with and without the gather's level of detail
//     (bench/scale_bench.h)
//   rad-bench bake-memory   one pass on a 2048 x 2048 lightmap, prints peak_memory_bytes=N
//   rad-bench trace [--out DIR] [--quick]     glossy Cornell box: image time vs error against
//     Cycles (bench/trace_sweep.cc)
//   rad-bench trace-vs-embree [--out DIR] [--quick] [--octree-*]   the octree against Embree
//     on the same rays (bench/trace_vs_embree.cc)
//   rad-bench dispatch [--out DIR] [--workers N] [--tasks N] [--batch N] [--threads N]   task
//     dispatch over gRPC with simulated workers (bench/dispatch_bench.cc)
// Protobuf (via baker.h) before OpenImageIO: OIIO's byte-swap helpers hide <byteswap.h>'s.
#include "bench/cornell_reference.h"
#include "bench/dispatch_bench.h"
#include "bench/scale_bench.h"
#include "bench/trace_sweep.h"
#include "bench/trace_vs_embree.h"
#include "bench/transport_bench.h"
#include "core/scene/image_io.h"
#include "core/util/sysinfo.h"
#include "worker/bake/baker.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/bake/probes.h"
#include "core/scene/scene_loader.h"
#include "testing/test_scenes.h"

namespace rad {
namespace {

using nlohmann::json;

struct Row {
  std::string scene;
  int n = 0;
  double threshold = 0;
  int pass = 0;
  double seconds = 0;  // cumulative bake time up to this pass
  int64_t hemicubes = 0;
  double error_reference = NAN;  // Cornell: relative L1 against Cycles; sphere: mean vs closed form
  double error_closed_form = NAN;  // Cornell pass 1: direct light probes vs form factors
  bool filled = false;             // the plot's filled marker (sweep: adaptive; transport: rows)
};

double CornellDirectError(const Scene& s, const Atlas& a, const Lightmap& lm) {
  struct C {
    dvec3 p, n;
    double f;
    vec3 kd;
  };
  const C cs[] = {{{278, 450, 559.2}, {0, 0, -1}, 0.0157380, {0.725f, 0.71f, 0.68f}},
                  {{0, 450, 279.5}, {1, 0, 0}, 0.0165890, {0.14f, 0.45f, 0.091f}},
                  {{500, 0, 100}, {0, 1, 0}, 0.0089010, {0.725f, 0.71f, 0.68f}}};
  const vec3 le(17, 12, 4);
  double err = 0;
  for (const C& c : cs) {
    const ProbeResult r = EvaluateProbe(s, a, lm, {c.p, c.n}, 10.0);
    for (int k = 0; k < 3; ++k)
      err += std::fabs(r.radiance[k] - c.kd[k] * le[k] * c.f) / (c.kd[k] * le[k] * c.f);
  }
  return err / 9;
}

struct Sweep {
  std::vector<Row> rows;
  std::string renderer;
};

// One bake with max_passes and no early stop; a row per pass.
void RunCase(const std::string& name, const Scene& s, double texel, int n, double thr, int passes,
             const std::function<void(Row*, const Atlas&, const Lightmap&)>& measure, Sweep* out) {
  BakeSettings b;
  b.texel_size = texel;
  b.hemicube_resolution = n;
  b.max_passes = passes;
  b.tolerance = 0;
  b.interpolation_threshold = thr;
  b.adaptive_step = thr > 0 ? 8 : 1;
  auto bake = PrepareBakeOf(s, b);
  if (!bake.ok()) return;
  auto g = GlGatherer::Create(bake->scene, bake->atlas, GlGathererOptions::ForBake(b));
  if (!g.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", std::string(g.status().message()).c_str());
    return;
  }
  out->renderer = (*g)->Renderer();
  SolveOptions so;
  double seconds = 0;
  int64_t hemicubes = 0;
  so.on_pass_lightmap = [&](const PassStats& p, const Lightmap& lm) {
    seconds += p.seconds;
    hemicubes += p.gathered;
    Row r{name, n, thr, p.pass, seconds, hemicubes};
    r.filled = thr > 0;
    measure(&r, bake->atlas, lm);
    std::printf(
        "%s N=%d threshold=%g pass=%d seconds=%.2f hemicubes=%lld error=%.4g "
        "closed_form_error=%.4g\n",
        name.c_str(), n, thr, p.pass, seconds, static_cast<long long>(hemicubes), r.error_reference,
        r.error_closed_form);
    std::fflush(stdout);
    out->rows.push_back(r);
  };
  auto res = SolveRadiosity(bake->scene, bake->atlas, b, g->get(), so);
  if (!res.ok())
    std::fprintf(stderr, "rad-bench: %s\n", std::string(res.status().message()).c_str());
}

// Pareto front (time ascending, error strictly falling).
std::vector<Row> Pareto(std::vector<Row> rows) {
  std::sort(rows.begin(), rows.end(),
            [](const Row& a, const Row& b) { return a.seconds < b.seconds; });
  std::vector<Row> front;
  double best = 1e300;
  for (const Row& r : rows)
    if (std::isfinite(r.error_reference) && r.error_reference < best) {
      best = r.error_reference;
      front.push_back(r);
    }
  return front;
}

void Plot(const std::vector<Row>& rows, const std::string& title, const std::string& legend,
          const std::string& path) {
  const int W = 900, H = 640, L = 90, R = 30, T = 60, B = 70;
  OIIO::ImageBuf img(OIIO::ImageSpec(W, H, 3, OIIO::TypeDesc::FLOAT));
  const float white[3] = {1, 1, 1}, black[3] = {0, 0, 0}, grey[3] = {0.8f, 0.8f, 0.8f};
  OIIO::ImageBufAlgo::fill(img, white);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Row& r : rows) {
    if (!std::isfinite(r.error_reference) || r.error_reference <= 0 || r.seconds <= 0) continue;
    x0 = std::min(x0, std::log10(r.seconds));
    x1 = std::max(x1, std::log10(r.seconds));
    y0 = std::min(y0, std::log10(r.error_reference));
    y1 = std::max(y1, std::log10(r.error_reference));
  }
  if (x0 > x1) return;
  x0 = std::floor(x0);
  x1 = std::ceil(x1);
  y0 = std::floor(y0);
  y1 = std::ceil(y1);
  auto px = [&](double s) {
    return L + static_cast<int>((std::log10(s) - x0) / (x1 - x0) * (W - L - R));
  };
  auto py = [&](double e) {
    return H - B - static_cast<int>((std::log10(e) - y0) / (y1 - y0) * (H - T - B));
  };
  const std::string font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  const bool text = std::filesystem::exists(font);
  for (double d = x0; d <= x1; d += 1) {
    const int x = L + static_cast<int>((d - x0) / (x1 - x0) * (W - L - R));
    OIIO::ImageBufAlgo::render_line(img, x, T, x, H - B, grey);
    if (text)
      OIIO::ImageBufAlgo::render_text(img, x - 20, H - B + 22, absl::StrCat("1e", d, " s"), 14,
                                      font, black);
  }
  for (double d = y0; d <= y1; d += 1) {
    const int y = H - B - static_cast<int>((d - y0) / (y1 - y0) * (H - T - B));
    OIIO::ImageBufAlgo::render_line(img, L, y, W - R, y, grey);
    if (text)
      OIIO::ImageBufAlgo::render_text(img, 10, y + 5, absl::StrCat("1e", d), 14, font, black);
  }
  OIIO::ImageBufAlgo::render_box(img, L, T, W - R, H - B, black);
  const std::map<int, std::array<float, 3>> colours = {{16, {0.9f, 0.6f, 0.0f}},
                                                       {32, {0.0f, 0.6f, 0.9f}},
                                                       {64, {0.0f, 0.6f, 0.3f}},
                                                       {128, {0.8f, 0.1f, 0.1f}},
                                                       {256, {0.5f, 0.0f, 0.6f}}};
  for (const Row& r : rows) {
    if (!std::isfinite(r.error_reference) || r.error_reference <= 0) continue;
    auto it = colours.find(r.n);
    const float* c = it != colours.end() ? it->second.data() : black;
    const int x = px(r.seconds), y = py(r.error_reference);
    OIIO::ImageBufAlgo::render_box(img, x - 4, y - 4, x + 4, y + 4, OIIO::cspan<float>(c, 3),
                                   r.filled);
  }
  const std::vector<Row> front = Pareto(rows);
  for (size_t i = 1; i < front.size(); ++i)
    OIIO::ImageBufAlgo::render_line(img, px(front[i - 1].seconds), py(front[i - 1].error_reference),
                                    px(front[i].seconds), py(front[i].error_reference), black);
  if (text) {
    OIIO::ImageBufAlgo::render_text(img, L, 24, title, 15, font, black);
    OIIO::ImageBufAlgo::render_text(
        img, L, 46,
        "x: bake time  y: relative L1 vs Cycles  colour: N (16 orange, 32 blue, 64 green, 128 red)"
        "  " +
            legend + "  line: Pareto front",
        12, font, black);
  }
  img.write(path);
}

int BakeMemory() {
  // A 2040 x 2040 world-unit receiver at texel size 1 fills one 2048 x 2048 page (the small
  // emitter above it fits beside it on a second, tiny page); one pass.
  Scene s;
  const uint32_t e = testing::AddMaterial(&s, "emitter", vec3(0.0f), vec3(1.0f));
  const uint32_t r = testing::AddMaterial(&s, "receiver", vec3(0.5f), vec3(0.0f));
  testing::AddQuadFacing(&s, {0, 0, 0}, {2040, 0, 0}, {2040, 2040, 0}, {0, 2040, 0},
                         {1020, 1020, 100}, r);
  testing::AddQuadFacing(&s, {920, 920, 400}, {1120, 920, 400}, {1120, 1120, 400}, {920, 1120, 400},
                         {1020, 1020, 0}, e);
  testing::Finish(&s);
  auto ctx = EglContext::Create({});
  if (!ctx.ok()) return 3;
  BakeSettings b;
  b.texel_size = 1;
  b.max_page_size = 2048;
  b.hemicube_resolution = 16;
  b.max_passes = 1;
  b.interpolation_threshold = 0.02;
  b.adaptive_step = 8;
  auto bake = PrepareBakeOf(std::move(s), b);
  if (!bake.ok()) return 1;
  const Atlas* atlas = &bake->atlas;
  auto g = GlGatherer::Create(bake->scene, *atlas, GlGathererOptions::ForBake(b));
  if (!g.ok()) return 3;
  const auto t0 = std::chrono::steady_clock::now();
  auto res = SolveRadiosity(bake->scene, *atlas, b, g->get(), {});
  if (!res.ok()) return 3;
  std::printf("lightmap=%dx%dx%d texels=%zu gathered=%lld interpolated=%lld seconds=%.1f\n",
              atlas->page_width, atlas->page_height, atlas->page_count, atlas->texels.size(),
              static_cast<long long>(res->total_gathered),
              static_cast<long long>(res->total_interpolated),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  std::printf("peak_memory_bytes=%lld\n", static_cast<long long>(PeakMemoryBytes()));
  return 0;
}

// The default bake with and without adaptive sampling: time ratio and probe agreement.
json AdaptiveSpeedup(const std::string& scene_path) {
  json out;
  std::map<std::string, std::vector<vec3>> probes;
  std::map<std::string, double> seconds;
  const std::vector<ProbeSpec> points = {
      {{278, 450, 559.2}, {0, 0, -1}}, {{0, 450, 279.5}, {1, 0, 0}},
      {{500, 0, 100}, {0, 1, 0}},      {{278, 548.8, 100}, {0, -1, 0}},
      {{400, 300, 559.2}, {0, 0, -1}}, {{552, 200, 300}, {-1, 0, 0}},
      {{100, 0, 450}, {0, 1, 0}},      {{185, 165, 169}, {0, 1, 0}}};
  auto ctx = EglContext::Create({});
  if (!ctx.ok()) return out;
  for (const char* mode : {"every_texel", "adaptive"}) {
    BakeJob job;
    job.scene_path = scene_path;
    if (std::string(mode) == "every_texel") job.spec.mutable_bake()->set_interpolation_threshold(0);
    for (const ProbeSpec& p : points) {
      auto* pr = job.spec.add_probes();
      for (int k = 0; k < 3; ++k) {
        pr->add_position(p.position[k]);
        pr->add_normal(p.normal[k]);
      }
    }
    auto run = RunBake(job, ctx->get());
    if (!run.ok()) {
      std::fprintf(stderr, "rad-bench: %s\n", std::string(run.status().message()).c_str());
      return out;
    }
    seconds[mode] = run->report["timing"]["bake_seconds"].get<double>();
    for (const ProbeResult& p : run->probes) probes[mode].push_back(p.radiance);
    out[mode] = {{"bake_seconds", seconds[mode]},
                 {"passes", run->solve.passes.size()},
                 {"hemicubes_rendered", run->solve.total_gathered},
                 {"texels_interpolated", run->solve.total_interpolated},
                 {"hemicubes_per_second", run->report["hemicubes"]["per_second"]}};
  }
  double worst = 0;
  for (size_t i = 0; i < points.size(); ++i)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, static_cast<double>(std::fabs(probes["adaptive"][i][c] -
                                                            probes["every_texel"][i][c]) /
                                                  probes["every_texel"][i][c]));
  out["speedup"] = seconds["every_texel"] / seconds["adaptive"];
  out["worst_probe_difference"] = worst;
  std::printf("adaptive_speedup=%.2f worst_probe_difference=%.4f\n", out["speedup"].get<double>(),
              worst);
  return out;
}

// Re-gathering vs transport rows (bench/transport_bench.h): bake_transport.csv and .png.
json Transport(const Scene& cornell, const std::vector<Block>& blocks, bool quick,
               const std::string& out_dir, const std::string& device) {
  const TransportBenchResult t = TransportBench(cornell, blocks, quick);
  std::ofstream csv(std::filesystem::path(out_dir) / "bake_transport.csv");
  csv << "device,mode,hemicube_resolution,texel_size,pass,seconds,hemicubes_rendered,"
         "error_vs_cycles\n";
  std::vector<Row> plot;
  for (const TransportBenchRow& r : t.rows) {
    csv << '"' << device << "\"," << r.mode << ',' << r.n << ',' << r.texel_size << ',' << r.pass
        << ',' << r.seconds << ',' << r.hemicubes << ',' << r.error << '\n';
    Row p{"cornell", r.n, 0, r.pass, r.seconds, r.hemicubes, r.error};
    p.filled = r.mode == "transport";
    plot.push_back(p);
  }
  Plot(plot, "rad-bench bake: re-gather vs transport, Cornell box -- " + device,
       "filled: transport rows, hollow: re-gather",
       (std::filesystem::path(out_dir) / "bake_transport.png").string());
  for (const json& c : t.summary) std::printf("transport_case %s\n", c.dump().c_str());
  return t.summary;
}

// rad-bench bake-transport: only the comparison.
int BakeTransport(const std::string& out_dir, const std::string& reference, bool quick, int gpu) {
  std::filesystem::create_directories(out_dir);
  auto cornell = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  if (!cornell.ok()) return 1;
  EglOptions egl;
  egl.gpu = gpu;
  auto ctx = EglContext::Create(egl);
  if (!ctx.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", std::string(ctx.status().message()).c_str());
    return 3;
  }
  const std::string device = absl::StrCat((*ctx)->renderer(), " on ", CpuModel());
  std::printf("device: GL_RENDERER=%s CPU=%s\n", (*ctx)->renderer().c_str(), CpuModel().c_str());
  json summary;
  summary["device"] = {{"gl_renderer", (*ctx)->renderer()}, {"cpu", CpuModel()}};
  summary["transport"] =
      Transport(*cornell, ReferenceBlocks(*cornell, reference, 8), quick, out_dir, device);
  summary["relight"] = RelightBench(*cornell);
  std::ofstream(std::filesystem::path(out_dir) / "bake_transport.json") << summary.dump(2) << "\n";
  std::printf("wrote %s/bake_transport.csv, bake_transport.png, bake_transport.json\n",
              out_dir.c_str());
  return 0;
}

int Bake(const std::string& out_dir, const std::string& reference, bool quick,
         const std::string& self) {
  std::filesystem::create_directories(out_dir);
  const std::string cornell_path =
      std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj";
  auto cornell = LoadScene(cornell_path);
  if (!cornell.ok()) return 1;
  auto ctx = EglContext::Create({});
  if (!ctx.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", std::string(ctx.status().message()).c_str());
    return 3;
  }
  const std::string device = absl::StrCat((*ctx)->renderer(), " on ", CpuModel());
  std::printf("device: GL_RENDERER=%s CPU=%s\n", (*ctx)->renderer().c_str(), CpuModel().c_str());
  const std::vector<Block> blocks = ReferenceBlocks(*cornell, reference, 8);
  std::printf("reference: %s, %zu planar 8x8 pixel blocks\n", reference.c_str(), blocks.size());
  Sweep sweep;
  const std::vector<int> ns = quick ? std::vector<int>{16, 32} : std::vector<int>{16, 32, 64, 128};
  const std::vector<double> thresholds =
      quick ? std::vector<double>{0, 0.05} : std::vector<double>{0, 0.04, 0.1};
  const int passes = quick ? 3 : 6;
  for (int n : ns)
    for (double thr : thresholds)
      RunCase(
          "cornell", *cornell, 20.0, n, thr, passes,
          [&](Row* r, const Atlas& a, const Lightmap& lm) {
            r->error_reference = blocks.empty() ? NAN : BlockError(*cornell, a, lm, blocks);
            if (r->pass == 1) r->error_closed_form = CornellDirectError(*cornell, a, lm);
          },
          &sweep);
  // Analytic: inside a sphere, the area-mean H has a closed form (docs/references.md).
  const Scene sphere = testing::SphereInterior(16, 32, 1.0f, 30.0f, 0.5f, 1.0f);
  double area = 0, cap = 0;
  for (size_t t = 0; t < sphere.TriangleCount(); ++t) {
    area += sphere.Area(t);
    if (sphere.materials[sphere.material[t]].Emissive()) cap += sphere.Area(t);
  }
  const double sphere_exact = cap / area / 0.5;
  for (int n : ns)
    for (double thr : thresholds)
      RunCase(
          "sphere", sphere, 0.1, n, thr, passes + 4,
          [&](Row* r, const Atlas& a, const Lightmap& lm) {
            std::vector<double> cov(sphere.TriangleCount(), 0.0);
            for (const Texel& t : a.texels) cov[t.triangle] += t.coverage;
            double mean = 0;
            for (const Texel& t : a.texels)
              mean += t.coverage * sphere.Area(t.triangle) / cov[t.triangle] *
                      lm.At(t.page, t.x, t.y).r;
            r->error_closed_form = std::fabs(mean / area - sphere_exact) / sphere_exact;
          },
          &sweep);
  std::ofstream csv(std::filesystem::path(out_dir) / "bake.csv");
  csv << "device,scene,hemicube_resolution,interpolation_threshold,pass,seconds,hemicubes,"
         "hemicubes_per_second,"
         "error_vs_cycles,error_vs_closed_form\n";
  for (const Row& r : sweep.rows)
    csv << '"' << device << "\"," << r.scene << ',' << r.n << ',' << r.threshold << ',' << r.pass
        << ',' << r.seconds << ',' << r.hemicubes << ','
        << (r.seconds > 0 ? r.hemicubes / r.seconds : 0) << ',' << r.error_reference << ','
        << r.error_closed_form << '\n';
  std::vector<Row> cornell_rows;
  for (const Row& r : sweep.rows)
    if (r.scene == "cornell") cornell_rows.push_back(r);
  Plot(cornell_rows, "rad-bench bake: Cornell box, time vs error against Cycles -- " + device,
       "filled: adaptive", (std::filesystem::path(out_dir) / "bake_pareto.png").string());
  json summary;
  summary["device"] = {{"gl_renderer", (*ctx)->renderer()}, {"cpu", CpuModel()}};
  json front = json::array();
  for (const Row& r : Pareto(cornell_rows))
    front.push_back({{"hemicube_resolution", r.n},
                     {"interpolation_threshold", r.threshold},
                     {"pass", r.pass},
                     {"seconds", r.seconds},
                     {"error_vs_cycles", r.error_reference}});
  summary["cornell_pareto_front"] = front;
  summary["transport"] = Transport(*cornell, blocks, quick, out_dir, device);
  summary["relight"] = RelightBench(*cornell);
  ctx->reset();
  summary["adaptive"] = AdaptiveSpeedup(cornell_path);
  // Peak memory of one pass on a 2048 x 2048 lightmap, in a fresh process.
  FILE* p = popen((self + " bake-memory").c_str(), "r");
  std::string mem_out;
  char buf[512];
  while (p && std::fgets(buf, sizeof(buf), p)) mem_out += buf;
  if (p) pclose(p);
  std::printf("%s", mem_out.c_str());
  const size_t at = mem_out.find("peak_memory_bytes=");
  if (at != std::string::npos)
    summary["lightmap_2048_peak_memory_bytes"] = std::stoll(mem_out.substr(at + 18));
  std::ofstream(std::filesystem::path(out_dir) / "bake_summary.json") << summary.dump(2) << "\n";
  std::printf("wrote %s/bake.csv, bake_pareto.png, bake_summary.json\n", out_dir.c_str());
  return 0;
}

}  // namespace
}  // namespace rad

int main(int argc, char** argv) {
  CLI::App app{"rad-bench: run time against error"};
  app.require_subcommand(1);
  auto* bake = app.add_subcommand("bake", "hemicube resolution x interpolation threshold x passes");
  std::string out = "out/bench",
              reference = std::string(RAD_SOURCE_DIR) + "/bench/cycles/cornell_reference.exr";
  bool quick = false;
  bake->add_option("--out", out, "output directory");
  bake->add_option("--reference", reference, "Cycles reference EXR of the Cornell box (128 x 128)");
  bake->add_flag("--quick", quick, "a small sweep (smoke test)");
  auto* bake_transport = app.add_subcommand(
      "bake-transport", "re-gathering every pass vs transport rows (also part of bake)");
  bake_transport->add_option("--out", out, "output directory");
  bake_transport->add_option("--reference", reference, "Cycles reference EXR of the Cornell box");
  bake_transport->add_flag("--quick", quick, "N = 32, 64 at the default texel size only");
  int gpu = -1;
  bake_transport->add_option("--gpu", gpu, "EGL device index (NVIDIA: the GPU); default: Mesa")
      ->check(CLI::NonNegativeNumber);
  auto* scale = app.add_subcommand(
      "scale", "a textured scene at 2k / 25k / 250k triangles: build times, LOD rate and error");
  scale->add_option("--out", out, "output directory (scale.json, scale_scenes/)");
  scale->add_flag("--quick", quick, "the two smaller sizes");
  std::vector<int64_t> scale_sizes;
  scale->add_option("--size", scale_sizes, "the sphere's triangles (repeat; default 2k 25k 250k)")
      ->check(CLI::Range(int64_t{100}, int64_t{20'000'000}));
  bool sample_only = false;
  scale->add_flag("--sample-only", sample_only,
                  "no bakes: ~600 gathers per size and lod_pixels against a synthetic lightmap");
  std::vector<double> scale_lods;
  scale->add_option("--lod", scale_lods, "bake.lod_pixels values besides 0 (repeat; default 0.5 1)")
      ->check(CLI::Range(0.0, 8.0));
  app.add_subcommand("bake-memory", "one pass on a 2048 x 2048 lightmap; prints peak_memory_bytes");
  auto* trace =
      app.add_subcommand("trace", "glossy Cornell box: image time vs error against Cycles");
  trace->add_option("--out", out, "output directory (trace.csv)");
  trace->add_flag("--quick", quick, "a small sweep (smoke test)");
  auto* tve = app.add_subcommand(
      "trace-vs-embree",
      "octree vs Embree rtcIntersect1 on the same rays; last line octree_vs_embree=");
  tve->add_option("--out", out, "output directory (trace_vs_embree.json)");
  tve->add_flag("--quick", quick, "smaller meshes and ray sets (smoke test)");
  rad::OctreeOptions octree;
  tve->add_option("--octree-max-depth", octree.max_depth, "octree depth limit")
      ->check(CLI::Range(0, 24));
  bool clip = false;
  tve->add_flag("--octree-clip", clip,
                "store straddling triangles in every octant they overlap (default: once)");
  tve->add_option("--octree-leaf-size", octree.max_leaf_triangles, "octree leaf size")
      ->check(CLI::Range(1, 1024));
  auto* dispatch = app.add_subcommand(
      "dispatch",
      "task dispatch over gRPC with simulated workers; last line dispatches_per_second=");
  rad::DispatchBenchOptions dopt;
  dispatch->add_option("--out", out, "output directory (dispatch.txt)");
  dispatch->add_option("--workers", dopt.workers, "simulated workers (default 200)")
      ->check(CLI::Range(1, 100000));
  dispatch->add_option("--tasks", dopt.tasks, "noop tasks (default 20000)")
      ->check(CLI::Range(1, 10000000));
  dispatch->add_option("--batch", dopt.batch, "tasks per lease / completion call (default 8)")
      ->check(CLI::Range(1, 256));
  dispatch->add_option("--threads", dopt.threads, "client threads (default 16)")
      ->check(CLI::Range(1, 1024));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  spdlog::set_level(spdlog::level::warn);
  if (dispatch->parsed()) {
    std::filesystem::create_directories(out);
    dopt.out_dir = out;
    return rad::DispatchBench(dopt);
  }
  if (app.got_subcommand("bake-memory")) return rad::BakeMemory();
  if (scale->parsed()) return rad::ScaleBench(out, quick, scale_sizes, scale_lods, sample_only);
  if (bake_transport->parsed()) return rad::BakeTransport(out, reference, quick, gpu);
  if (trace->parsed()) return rad::TraceSweep(out, quick);
  if (clip) octree.straddle = rad::OctreeOptions::Straddle::kClip;
  if (tve->parsed()) {
    std::filesystem::create_directories(out);
    return rad::TraceVsEmbree(out, quick, octree);
  }
  return rad::Bake(out, reference, quick, argv[0]);
}
