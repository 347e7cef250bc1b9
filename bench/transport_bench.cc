// Protobuf (via gl_gatherer.h) before OpenImageIO (via cornell_reference.h).
#include "worker/bake/gl_gatherer.h"

#include "bench/transport_bench.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/bake/bake_pipeline.h"
#include "core/scene/job_spec.h"
#include "core/util/clock.h"

namespace rad {
namespace {

using nlohmann::json;

// The first pass whose error is at most `target`: its cumulative seconds (null if none).
json TimeTo(const std::vector<TransportBenchRow>& rows, double target) {
  for (const TransportBenchRow& r : rows)
    if (r.error <= target) return r.seconds;
  return nullptr;
}

}  // namespace

TransportBenchResult TransportBench(const Scene& cornell, const std::vector<Block>& blocks,
                                    bool quick) {
  TransportBenchResult out;
  out.summary = json::array();
  auto resolved = ResolveJobSpec(radiosity::v1::JobSpec(), cornell.bounds);
  if (!resolved.ok()) return out;
  const double texel = resolved->bake.texel_size;
  const std::vector<int> ns = quick ? std::vector<int>{32, 64} : std::vector<int>{32, 64, 128};
  const std::vector<double> texels =
      quick ? std::vector<double>{texel} : std::vector<double>{texel, texel / 2};
  for (double ts : texels)
    for (int n : ns)
      for (const char* mode : {"regather", "transport"}) {
        BakeSettings b = resolved->bake;
        b.texel_size = ts;
        b.hemicube_resolution = n;
        b.batch_size = DefaultBatchSize(n);
        b.max_passes = 8;
        b.tolerance = 0;
        if (std::string(mode) == "regather") b.transport_memory_mb = 0;
        auto bake = PrepareBakeOf(cornell, b);
        if (!bake.ok()) continue;
        auto g = GlGatherer::Create(bake->scene, bake->atlas, GlGathererOptions::ForBake(b));
        if (!g.ok()) {
          std::fprintf(stderr, "rad-bench: %s\n", std::string(g.status().message()).c_str());
          continue;
        }
        std::vector<TransportBenchRow> rows;
        double seconds = 0;
        int64_t hemicubes = 0;
        SolveOptions so;
        so.on_pass_lightmap = [&](const PassStats& p, const Lightmap& lm) {
          seconds += p.seconds;
          hemicubes += p.rendered >= 0 ? p.rendered : p.gathered;
          rows.push_back({mode, n, ts, p.pass, seconds, hemicubes,
                          BlockError(bake->scene, bake->atlas, lm, blocks)});
          std::printf(
              "transport-vs-regather %s N=%d texel=%.3f pass=%d seconds=%.2f "
              "hemicubes=%lld error=%.4g\n",
              mode, n, ts, p.pass, seconds, static_cast<long long>(hemicubes), rows.back().error);
          std::fflush(stdout);
        };
        auto solved = SolveRadiosity(bake->scene, bake->atlas, b, g->get(), so);
        if (!solved.ok()) {
          std::fprintf(stderr, "rad-bench: %s\n", std::string(solved.status().message()).c_str());
          continue;
        }
        const GlGathererStats& st = (*g)->stats();
        const int64_t captured = st.transport ? st.rows_kept + st.rows_not_kept : 0;
        out.summary.push_back(
            {{"mode", mode},
             {"hemicube_resolution", n},
             {"texel_size", ts},
             {"texels", bake->atlas.texels.size()},
             {"seconds", seconds},
             {"hemicubes_rendered", hemicubes},
             {"final_error_vs_cycles", rows.empty() ? NAN : rows.back().error},
             {"seconds_to_1_percent", TimeTo(rows, 0.01)},
             {"seconds_to_0_5_percent", TimeTo(rows, 0.005)},
             {"transport_bytes", st.transport_bytes},
             {"entries_per_row",
              st.rows_kept > 0 ? static_cast<double>(st.transport_entries) / st.rows_kept : 0.0},
             // Captures per second of capture wall time (GL and rows overlapped), and of the
             // GL thread's draw + readback time alone.
             {"capture_hemicubes_per_second",
              st.capture_seconds > 0 ? captured / st.capture_seconds : 0.0},
             {"capture_gl_hemicubes_per_second",
              st.capture_gl_seconds > 0 ? captured / st.capture_gl_seconds : 0.0}});
        out.rows.insert(out.rows.end(), rows.begin(), rows.end());
      }
  return out;
}

json RelightBench(const Scene& cornell) {
  json out = json::array();
  auto resolved = ResolveJobSpec(radiosity::v1::JobSpec(), cornell.bounds);
  if (!resolved.ok()) return out;
  BakeSettings b = resolved->bake;
  b.hemicube_resolution = 64;
  b.tolerance = 1e-3;
  auto bake = PrepareBakeOf(cornell, b);
  if (!bake.ok()) return out;
  auto g = GlGatherer::Create(bake->scene, bake->atlas, GlGathererOptions::ForBake(b));
  if (!g.ok()) {
    std::fprintf(stderr, "rad-bench: %s\n", std::string(g.status().message()).c_str());
    return out;
  }
  Scene light = bake->scene, walls;
  for (Material& m : light.materials) m.ke = vec3(m.ke.b, m.ke.g, m.ke.r);
  walls = light;
  for (Material& m : walls.materials)
    if (m.kd.r > 2 * m.kd.g || m.kd.g > 2 * m.kd.r) m.kd = vec3(m.kd.g, m.kd.r, m.kd.b);
  struct Case {
    const char* what;
    const Scene* scene;
  };
  for (const Case& c : {Case{"bake", &bake->scene}, Case{"relight: light colour", &light},
                        Case{"relight: light colour and walls' albedo", &walls}}) {
    if (c.scene != &bake->scene)
      if (auto st = (*g)->Relight(*c.scene); !st.ok()) {
        std::fprintf(stderr, "rad-bench: %s\n", std::string(st.message()).c_str());
        return out;
      }
    const int64_t before = (*g)->stats().hemicubes;
    const auto t0 = std::chrono::steady_clock::now();
    auto solved = SolveRadiosity(*c.scene, bake->atlas, b, g->get());
    const double seconds = SecondsSince(t0);
    if (!solved.ok()) {
      std::fprintf(stderr, "rad-bench: %s\n", std::string(solved.status().message()).c_str());
      return out;
    }
    const int64_t rendered = (*g)->stats().hemicubes - before;
    std::printf("relight %s: seconds=%.3f passes=%zu hemicubes_rendered=%lld\n", c.what, seconds,
                solved->passes.size(), static_cast<long long>(rendered));
    std::fflush(stdout);
    out.push_back({{"case", c.what},
                   {"texels", bake->atlas.texels.size()},
                   {"hemicube_resolution", b.hemicube_resolution},
                   {"seconds", seconds},
                   {"passes", solved->passes.size()},
                   {"hemicubes_rendered", rendered}});
  }
  return out;
}

}  // namespace rad
