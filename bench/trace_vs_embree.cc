// rad-bench trace-vs-embree: the same rays through the project's octree and through Embree
// (rtcIntersect1, single rays), in one run on the same machine.
//
// Meshes: the Cornell box, a 21k-triangle closed blob (like the seed's test mesh) and a
// procedural ~1M-triangle blob. Rays: coherent primary rays (a pinhole camera's pixel grid)
// and incoherent diffuse-direction rays (cosine-distributed about the normal from points on
// the surface: the rays a path tracer's bounces shoot). Both structures get identical ray
// arrays; hits are cross-checked. Output: one line per (mesh, ray kind, threads) as CSV, and
// last `octree_vs_embree=<octree rays/s / Embree rays/s>` for the incoherent rays on the
// ~1M-triangle mesh with all threads.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "bench/trace_vs_embree.h"
#include "core/scene/scene_loader.h"
#include "core/trace/octree.h"
#include "core/util/sysinfo.h"
#include "testing/embree_oracle.h"
#include "testing/procedural.h"

namespace rad {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::vector<Ray> PrimaryRays(const Aabb& b, int w, int h) {
  const vec3 c = b.Center();
  const float r = 0.5f * b.Diagonal();
  const vec3 eye = c + vec3(0.3f, 0.4f, -1.0f) * (2.2f * r);
  const vec3 f = glm::normalize(c - eye);
  const vec3 right = glm::normalize(glm::cross(f, vec3(0, 1, 0)));
  const vec3 up = glm::cross(right, f);
  std::vector<Ray> rays;
  rays.reserve(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float sx = (2.0f * (x + 0.5f) / w - 1.0f) * 0.45f,
                  sy = (1.0f - 2.0f * (y + 0.5f) / h) * 0.45f;
      rays.push_back(Ray{eye, glm::normalize(f + sx * right + sy * up)});
    }
  return rays;
}

// Diffuse bounce rays: from the hit points of the primary rays (where they hit), cosine-
// distributed about the geometric normal on the side the primary ray came from.
std::vector<Ray> DiffuseRays(const std::vector<vec3>& p, const Octree& tree,
                             const std::vector<Ray>& primary, size_t count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<Ray> rays;
  rays.reserve(count);
  const float scale = std::max(glm::length(tree.bounds().lo), glm::length(tree.bounds().hi));
  size_t i = 0, misses = 0;
  while (rays.size() < count && misses < 10 * count) {
    const Ray& pr = primary[(i++ * 7919) % primary.size()];
    const Hit h = tree.Intersect(pr);
    if (!h.Valid()) {
      ++misses;
      continue;
    }
    const vec3* t = &p[3 * static_cast<size_t>(h.triangle)];
    vec3 n = glm::normalize(glm::cross(t[1] - t[0], t[2] - t[0]));
    if (glm::dot(n, pr.dir) > 0) n = -n;
    const vec3 q = (1 - h.b1 - h.b2) * t[0] + h.b1 * t[1] + h.b2 * t[2];
    vec3 tb, bb;
    OrthonormalBasis(n, &tb, &bb);
    const float r = std::sqrt(u(rng)), phi = 6.2831853f * u(rng);
    const vec3 d =
        r * std::cos(phi) * tb + r * std::sin(phi) * bb + std::sqrt(std::max(0.0f, 1 - r * r)) * n;
    rays.push_back(Ray{OffsetRayOrigin(q, n, scale), d});
  }
  return rays;
}

template <typename F>
double RaysPerSecond(const std::vector<Ray>& rays, int threads, F intersect, int64_t* hits) {
  // Repeat until at least 0.3 s of work, take the best of 3 batches (noisy shared machine).
  double best = 0;
  for (int rep = 0; rep < 3; ++rep) {
    std::atomic<int64_t> hit_count{0};
    const double t0 = Now();
    int rounds = 0;
    do {
      std::atomic<size_t> next{0};
      auto work = [&] {
        int64_t local = 0;
        constexpr size_t kChunk = 4096;
        for (size_t s; (s = next.fetch_add(kChunk)) < rays.size();)
          for (size_t k = s, e = std::min(rays.size(), s + kChunk); k < e; ++k)
            local += intersect(rays[k]).Valid();
        hit_count += local;
      };
      std::vector<std::thread> pool;
      for (int t = 1; t < threads; ++t) pool.emplace_back(work);
      work();
      for (auto& th : pool) th.join();
      ++rounds;
    } while (Now() - t0 < 0.3);
    best = std::max(best, static_cast<double>(rays.size()) * rounds / (Now() - t0));
    *hits = hit_count / rounds;
  }
  return best;
}

std::atomic<int64_t> g_embree_bytes{0};
bool EmbreeMemory(void*, ssize_t bytes, bool) {
  g_embree_bytes += bytes;
  return true;
}

}  // namespace

int TraceVsEmbree(const std::string& out_dir, bool quick, const OctreeOptions& octree) {
  struct MeshCase {
    std::string name;
    std::vector<vec3> positions;
  };
  std::vector<MeshCase> meshes;
  auto cornell = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  if (!cornell.ok()) {
    std::fprintf(stderr, "%s\n", cornell.status().ToString().c_str());
    return 1;
  }
  meshes.push_back({"cornell_box", cornell->positions});
  meshes.push_back({"blob_21k", BumpySphere(21000, 1.0f)});
  meshes.push_back({"blob_1m", BumpySphere(quick ? 200000 : 1050000, 1.0f)});
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int res = quick ? 256 : 512;
  const size_t diffuse_count = quick ? 100000 : 400000;
  std::printf("# device: %s, %d hardware threads\n", CpuModel().c_str(), hw);
  std::printf(
      "mesh,triangles,rays,threads,octree_build_s,embree_build_s,octree_bytes,embree_bytes,"
      "octree_rays_per_s,embree_rays_per_s,ratio,hit_agreement\n");
  nlohmann::json results = nlohmann::json::array();
  double final_ratio = 0;
  for (const MeshCase& m : meshes) {
    double t0 = Now();
    const Octree tree = Octree::Build(m.positions, octree, hw);
    std::printf(
        "# %s octree: %lld leaves, %.2f refs/triangle, mean leaf depth %.1f, max depth %d\n",
        m.name.c_str(), static_cast<long long>(tree.stats().leaves),
        static_cast<double>(tree.stats().triangle_refs) / tree.stats().triangles,
        tree.stats().mean_leaf_depth, tree.stats().max_depth_reached);
    const double octree_build = Now() - t0;
    g_embree_bytes = 0;
    t0 = Now();
    const EmbreeScene embree(m.positions, /*robust=*/false, &EmbreeMemory);
    const double embree_build = Now() - t0;
    const std::vector<Ray> primary = PrimaryRays(tree.bounds(), res, res);
    const std::vector<Ray> diffuse = DiffuseRays(m.positions, tree, primary, diffuse_count, 17);
    for (const auto& [kind, rays] :
         {std::pair<std::string, const std::vector<Ray>*>{"primary", &primary},
          {"diffuse", &diffuse}}) {
      // Cross-check: the two agree on hit/miss for (nearly) every ray.
      int64_t agree = 0;
      for (size_t i = 0; i < rays->size(); i += 16)
        agree += tree.Intersect((*rays)[i]).Valid() == embree.Intersect((*rays)[i]).Valid();
      const double agreement = static_cast<double>(agree) / ((rays->size() + 15) / 16);
      for (int threads : {1, hw}) {
        int64_t ho = 0, he = 0;
        const double ro = RaysPerSecond(
            *rays, threads, [&](const Ray& r) { return tree.Intersect(r); }, &ho);
        const double re = RaysPerSecond(
            *rays, threads, [&](const Ray& r) { return embree.Intersect(r); }, &he);
        std::printf("%s,%zu,%s,%d,%.4f,%.4f,%lld,%lld,%.4g,%.4g,%.3f,%.5f\n", m.name.c_str(),
                    m.positions.size() / 3, kind.c_str(), threads, octree_build, embree_build,
                    static_cast<long long>(tree.stats().memory_bytes),
                    static_cast<long long>(g_embree_bytes.load()), ro, re, ro / re, agreement);
        std::fflush(stdout);
        results.push_back({{"mesh", m.name},
                           {"triangles", m.positions.size() / 3},
                           {"rays", kind},
                           {"threads", threads},
                           {"octree_build_s", octree_build},
                           {"embree_build_s", embree_build},
                           {"octree_bytes", tree.stats().memory_bytes},
                           {"embree_bytes", g_embree_bytes.load()},
                           {"octree_rays_per_s", ro},
                           {"embree_rays_per_s", re},
                           {"ratio", ro / re},
                           {"hit_agreement", agreement}});
        if (m.name == "blob_1m" && kind == "diffuse" && threads == hw) final_ratio = ro / re;
        if (hw == 1) break;
      }
    }
  }
  if (!out_dir.empty()) {
    std::ofstream f(out_dir + "/trace_vs_embree.json");
    f << nlohmann::json{{"device", CpuModel()}, {"threads", hw}, {"results", results}}.dump(2)
      << "\n";
  }
  std::printf("octree_vs_embree=%.3f\n", final_ratio);
  return 0;
}

}  // namespace rad
