#include "worker/trace/tracer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/trace/light_rays.h"
#include "core/util/check.h"
#include "core/util/sysinfo.h"

namespace rad {

// ---------------------------------------------------------------------------------------------
// Camera

PinholeCamera PinholeCamera::Make(const CameraSettings& c, const ImageSettings& img) {
  PinholeCamera cam;
  cam.position = vec3(c.position);
  cam.forward = vec3(glm::normalize(c.look_at - c.position));
  // The camera's right is the image's right: right = forward x up.
  cam.right = vec3(glm::normalize(glm::cross(c.look_at - c.position, c.up)));
  cam.up = glm::cross(cam.right, cam.forward);
  cam.tan_half_fov = static_cast<float>(std::tan(0.5 * c.vertical_fov_deg * kPi / 180.0));
  cam.width = img.width;
  cam.height = img.height;
  cam.aspect = static_cast<float>(img.width) / static_cast<float>(img.height);
  return cam;
}

Ray PinholeCamera::Generate(float x, float y) const {
  const float sx = (2.0f * x / static_cast<float>(width) - 1.0f) * tan_half_fov * aspect;
  const float sy = (1.0f - 2.0f * y / static_cast<float>(height)) * tan_half_fov;
  Ray r;
  r.origin = position;
  r.dir = glm::normalize(forward + sx * right + sy * up);
  return r;
}

bool PinholeCamera::ProjectBox(const Aabb& box, float* x0, float* y0, float* x1, float* y1) const {
  *x0 = *y0 = std::numeric_limits<float>::max();
  *x1 = *y1 = -std::numeric_limits<float>::max();
  int behind = 0;
  for (int i = 0; i < 8; ++i) {
    const vec3 p((i & 1) ? box.hi.x : box.lo.x, (i & 2) ? box.hi.y : box.lo.y,
                 (i & 4) ? box.hi.z : box.lo.z);
    behind += glm::dot(p - position, forward) <= 0;
  }
  if (behind == 8) return true;  // entirely behind the camera: the empty rectangle
  for (int i = 0; i < 8; ++i) {
    const vec3 p((i & 1) ? box.hi.x : box.lo.x, (i & 2) ? box.hi.y : box.lo.y,
                 (i & 4) ? box.hi.z : box.lo.z);
    const vec3 d = p - position;
    const float z = glm::dot(d, forward);
    if (!(z > 1e-6f * (glm::length(d) + 1e-30f))) return false;
    const float sx = glm::dot(d, right) / (z * tan_half_fov * aspect);
    const float sy = glm::dot(d, up) / (z * tan_half_fov);
    const float px = 0.5f * (sx + 1.0f) * static_cast<float>(width);
    const float py = 0.5f * (1.0f - sy) * static_cast<float>(height);
    *x0 = std::min(*x0, px);
    *x1 = std::max(*x1, px);
    *y0 = std::min(*y0, py);
    *y1 = std::max(*y1, py);
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Random numbers: a counter-based stream per pixel (SplitMix64), so results do not depend
// on which thread or tile renders the pixel.

class Tracer::Rng {
 public:
  Rng(uint64_t seed, uint64_t x, uint64_t y) {
    state_ = Mix(seed ^ Mix(x * 0x9E3779B97F4A7C15ull + Mix(y + 0x632BE59BD9B4E019ull)));
  }
  float Uniform() {  // [0, 1)
    return static_cast<float>(Next() >> 40) * 0x1p-24f;
  }
  uint64_t Next() { return Mix(state_ += 0x9E3779B97F4A7C15ull); }

 private:
  static uint64_t Mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint64_t state_;
};

namespace {

// n stratified points in [0, 1)^2: a jittered k x k grid when n = k^2, else Latin hypercube
// (each axis stratified into n, rows shuffled), both unbiased.
template <typename RngT>
void Stratified2D(int n, RngT& rng, std::vector<vec2>* out) {
  out->resize(n);
  const int k = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n))));
  if (k * k == n) {
    for (int i = 0; i < n; ++i)
      (*out)[i] = vec2((static_cast<float>(i % k) + rng.Uniform()) / static_cast<float>(k),
                       (static_cast<float>(i / k) + rng.Uniform()) / static_cast<float>(k));
    return;
  }
  for (int i = 0; i < n; ++i)
    (*out)[i] = vec2((static_cast<float>(i) + rng.Uniform()) / static_cast<float>(n),
                     (static_cast<float>(i) + rng.Uniform()) / static_cast<float>(n));
  for (int i = n - 1; i > 0; --i) {
    const int j = static_cast<int>(rng.Next() % static_cast<uint64_t>(i + 1));
    std::swap((*out)[i].y, (*out)[j].y);
  }
  for (vec2& p : *out) p = glm::min(p, vec2(1.0f - 0x1p-24f));
}

float PowerHeuristic(float a, float b) {
  const float a2 = a * a, b2 = b * b;
  return a2 + b2 > 0 ? a2 / (a2 + b2) : 0.0f;
}

vec3 ToLocal(const vec3& v, const vec3& t, const vec3& b, const vec3& n) {
  return vec3(glm::dot(v, t), glm::dot(v, b), glm::dot(v, n));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Set-up

absl::StatusOr<std::unique_ptr<Tracer>> Tracer::Create(Scene scene, Lightmap lightmap,
                                                       const JobSettings& settings,
                                                       const OctreeOptions& octree,
                                                       int build_threads) {
  const size_t n = scene.TriangleCount();
  if (scene.uv1.size() != 3 * n || scene.lightmap_page.size() != n)
    return absl::InvalidArgumentError(
        absl::StrCat(scene.source_path,
                     ": not a baked scene (no lightmap UVs and pages; bake it with rad-baker)"));
  for (uint32_t p : scene.lightmap_page)
    if (static_cast<int>(p) >= lightmap.pages)
      return absl::InvalidArgumentError(absl::StrCat(scene.source_path, ": lightmap page ", p,
                                                     " but the bake has ", lightmap.pages));
  std::unique_ptr<Tracer> t(new Tracer());
  t->settings_ = settings;
  t->camera_ = PinholeCamera::Make(settings.camera, settings.image);
  t->normals_.resize(n);
  for (size_t i = 0; i < n; ++i) t->normals_[i] = scene.GeometricNormal(i);
  t->scene_scale_ = SceneScale(scene.bounds);
  t->sky_ = scene.environment.Active();
  for (const Material& m : scene.materials) t->has_specular_ |= m.Specular() && !m.Emissive();
  // Emitter sampling by power.
  double total = 0;
  std::vector<double> power;
  t->light_area_pdf_.assign(n, 0.0f);
  for (size_t i = 0; i < n; ++i) {
    const Material& m = scene.materials[scene.material[i]];
    if (!m.Emissive()) continue;
    const double p = scene.Area(i) * std::max(1e-6f, Luminance(m.ke));
    t->light_tris_.push_back(static_cast<uint32_t>(i));
    power.push_back(p);
    total += p;
  }
  double acc = 0;
  for (size_t k = 0; k < power.size(); ++k) {
    acc += power[k];
    t->light_cdf_.push_back(static_cast<float>(acc / total));
    const uint32_t tri = t->light_tris_[k];
    t->light_area_pdf_[tri] =
        static_cast<float>(power[k] / total) / static_cast<float>(scene.Area(tri));
  }
  if (!t->light_cdf_.empty()) t->light_cdf_.back() = 1.0f;
  t->octree_ = Octree::Build(scene.positions, octree, build_threads);
  if (t->has_specular_) SpecularAlbedo(vec3(0.04f), 0.5f, 0.5f);  // tabulate now, not in a tile
  t->scene_ = std::move(scene);
  if (t->scene_.HasMasksOrTwoSides()) t->octree_.SetHitFilter(SceneHitFilter(t->scene_));
  t->lightmap_ = std::move(lightmap);
  return t;
}

std::vector<TileRect> Tracer::Tiles() const {
  return PlanTiles(camera_.width, camera_.height, settings_.trace.tile_size);
}

SurfaceBsdf Tracer::BsdfAt(uint32_t tri, float b1, float b2) const {
  const Material& m = scene_.materials[scene_.material[tri]];
  const vec3 base = scene_.Albedo(tri, b1, b2);
  float metallic = m.metallic, roughness = m.roughness;
  if (m.mr_texture >= 0) {
    const vec2 uv = (1 - b1 - b2) * scene_.uv0[3 * tri] + b1 * scene_.uv0[3 * tri + 1] +
                    b2 * scene_.uv0[3 * tri + 2];
    const vec3 mr = scene_.textures[m.mr_texture].Sample(uv);
    roughness *= mr.g;
    metallic *= mr.b;
  }
  SurfaceBsdf b;
  b.specular = metallic > 0 || m.ks.r > 0 || m.ks.g > 0 || m.ks.b > 0;
  b.alpha = roughness * roughness;
  b.dielectric_f0 = m.ks;
  b.f0 = glm::mix(m.ks, base, metallic);
  b.diffuse_albedo = (1.0f - metallic) * base;
  return b;
}

float Tracer::LightPdf(uint32_t tri, float dist2, float cos_light) const {
  if (!(cos_light > 0)) return 0.0f;
  return light_area_pdf_[tri] * dist2 / cos_light;
}

bool Tracer::SampleLight(float u0, float u1, float u2, uint32_t* tri, vec3* point) const {
  if (light_tris_.empty()) return false;
  const size_t k = std::min<size_t>(
      std::lower_bound(light_cdf_.begin(), light_cdf_.end(), u0) - light_cdf_.begin(),
      light_tris_.size() - 1);
  *tri = light_tris_[k];
  const float s = std::sqrt(u1);
  const float b1 = s * (1 - u2), b2 = s * u2;
  const vec3* p = &scene_.positions[3 * static_cast<size_t>(*tri)];
  *point = (1 - s) * p[0] + b1 * p[1] + b2 * p[2];
  return true;
}

// ---------------------------------------------------------------------------------------------
// Paths

// Returns the radiance along `ray` except the emission of the surface it hits, which goes to
// *emitted (so the caller can weight it by MIS); *light_pdf is the solid-angle pdf with which
// light sampling would have chosen that point (0 when it is not an emitter's front face).
vec3 Tracer::Trace(const Ray& ray, int depth, bool branched, Rng& rng, TraceStats& stats,
                   vec3* emitted, float* light_pdf) const {
  *emitted = vec3(0.0f);
  *light_pdf = 0.0f;
  const Hit hit = octree_.Intersect(ray);
  if (!hit.Valid()) {
    if (depth == 0) ++stats.background_samples;
    return sky_ ? scene_.environment.Radiance(glm::normalize(ray.dir)) : vec3(0.0f);
  }
  if (!hit.front) {
    ++stats.back_face_hits;
    if (depth == 0) ++stats.primary_back_faces;
    return vec3(0.0f);
  }
  const uint32_t tri = hit.triangle;
  const Material& mat = scene_.materials[scene_.material[tri]];
  const vec3 wo = -glm::normalize(ray.dir);
  const vec3& ng = normals_[tri];
  const float b0 = 1 - hit.b1 - hit.b2;
  const vec3 h_baked =
      lightmap_.Sample(static_cast<int>(scene_.lightmap_page[tri]),
                       b0 * scene_.uv1[3 * tri] + hit.b1 * scene_.uv1[3 * tri + 1] +
                           hit.b2 * scene_.uv1[3 * tri + 2]);
  if (mat.Emissive()) {
    // Emitters need no shading: emission plus their own lightmapped diffuse reflection.
    ++stats.emitter_hits;
    *emitted = mat.ke;
    const float dist2 = hit.t * hit.t * glm::dot(ray.dir, ray.dir);
    *light_pdf = LightPdf(tri, dist2, glm::dot(ng, wo));
    return scene_.Albedo(tri, hit.b1, hit.b2) * h_baked;
  }
  const SurfaceBsdf bsdf = BsdfAt(tri, hit.b1, hit.b2);
  vec3 ns = glm::normalize(b0 * scene_.normals[3 * tri] + hit.b1 * scene_.normals[3 * tri + 1] +
                           hit.b2 * scene_.normals[3 * tri + 2]);
  if (!IsFinite(ns) || glm::dot(ns, wo) <= 1e-4f) ns = ng;  // silhouettes of smoothed meshes
  const float cos_o = std::clamp(glm::dot(ns, wo), 1e-6f, 1.0f);
  vec3 radiance = bsdf.LayeredDiffuse(cos_o) * h_baked;
  if (!bsdf.specular) return radiance;
  if (depth >= settings_.trace.max_depth) {
    ++stats.depth_limited;
    return radiance;
  }
  const vec3 p = b0 * scene_.positions[3 * tri] + hit.b1 * scene_.positions[3 * tri + 1] +
                 hit.b2 * scene_.positions[3 * tri + 2];
  const vec3 origin = OffsetRayOrigin(p, ng, scene_scale_);
  vec3 tb, bb;
  OrthonormalBasis(ns, &tb, &bb);
  const vec3 wo_l = ToLocal(wo, tb, bb, ns);

  if (bsdf.Delta()) {
    ++stats.mirror_bounces;
    const vec3 wi = 2.0f * glm::dot(wo, ns) * ns - wo;
    if (glm::dot(wi, ng) <= 0) return radiance;  // reflected into the surface
    ++stats.reflection_rays;
    vec3 sub_e;
    float sub_pdf;
    const vec3 sub = Trace(Ray{origin, wi}, depth + 1, branched, rng, stats, &sub_e, &sub_pdf);
    return radiance + Schlick(bsdf.f0, cos_o) * (sub + sub_e);
  }

  // Glossy: trace.glossy_rays stratified VNDF samples at the first glossy hit, one deeper.
  const int n = branched ? 1 : settings_.trace.glossy_rays;
  if (!branched) ++stats.glossy_branches;
  std::vector<vec2> local;
  Stratified2D(n, rng, &local);
  vec3 acc(0.0f);
  for (int i = 0; i < n; ++i) {
    const vec3 h = SampleGgxVisibleNormal(wo_l, bsdf.alpha, local[i].x, local[i].y);
    const float oh = glm::dot(wo_l, h);
    const vec3 wi_l = 2.0f * oh * h - wo_l;
    if (wi_l.z <= 0 || oh <= 0) continue;
    const vec3 wi = wi_l.x * tb + wi_l.y * bb + wi_l.z * ns;
    if (glm::dot(wi, ng) <= 0) continue;
    const double g = SmithG2(wo_l.z, wi_l.z, bsdf.alpha) / SmithG1(wo_l.z, bsdf.alpha);
    const vec3 weight = Schlick(bsdf.f0, oh) * static_cast<float>(g);
    ++stats.reflection_rays;
    vec3 sub_e;
    float sub_light_pdf;
    const vec3 sub = Trace(Ray{origin, wi}, depth + 1, true, rng, stats, &sub_e, &sub_light_pdf);
    float w = 1.0f;
    if (sub_light_pdf > 0) {
      const float pdf_b = static_cast<float>(SpecularPdf(wo_l, wi_l, bsdf.alpha));
      w = PowerHeuristic(pdf_b, sub_light_pdf);
    }
    acc += weight * (sub + w * sub_e);
  }
  radiance += acc / static_cast<float>(n);

  // Highlights: the same number of samples on the emitters' area, MIS-weighted.
  if (!light_tris_.empty()) {
    vec3 acc_l(0.0f);
    for (int i = 0; i < n; ++i) {
      uint32_t ltri;
      vec3 q;
      if (!SampleLight(rng.Uniform(), local[i].x, local[i].y, &ltri, &q)) break;
      const vec3 d = q - origin;
      const float dist2 = glm::dot(d, d);
      if (!(dist2 > 0)) continue;
      const vec3 wi = d / std::sqrt(dist2);
      const vec3& nl = normals_[ltri];
      const float cos_l = -glm::dot(nl, wi);
      if (cos_l <= 0 || glm::dot(wi, ng) <= 0) continue;
      const vec3 wi_l = ToLocal(wi, tb, bb, ns);
      if (wi_l.z <= 0) continue;
      const vec3 f = SpecularBrdf(wo_l, wi_l, bsdf.alpha, bsdf.f0);
      if (f == vec3(0.0f)) continue;
      const float pdf_l = LightPdf(ltri, dist2, cos_l);
      if (!(pdf_l > 0)) continue;
      ++stats.shadow_rays;
      const vec3 target = OffsetRayOrigin(q, nl, scene_scale_);
      if (octree_.Occluded(Ray{origin, target - origin, 1.0f})) continue;
      const float pdf_b = static_cast<float>(SpecularPdf(wo_l, wi_l, bsdf.alpha));
      const vec3 le = scene_.materials[scene_.material[ltri]].ke;
      acc_l += f * wi_l.z * le * (PowerHeuristic(pdf_l, pdf_b) / pdf_l);
    }
    radiance += acc_l / static_cast<float>(n);
  }

  // Punctual lights: a highlight from a direction with no extent, which no sampled ray can
  // hit, so it is added here once per light with one shadow ray (their diffuse light is in
  // the lightmap).
  for (const PunctualLight& l : scene_.lights) {
    const LightArrival a = ArriveAt(l, dvec3(p));
    if (a.normal_illuminance == dvec3(0.0)) continue;
    const vec3 wi(a.to_light);
    if (glm::dot(wi, ng) <= 0) continue;
    const vec3 wi_l = ToLocal(wi, tb, bb, ns);
    if (wi_l.z <= 0) continue;
    const vec3 f = SpecularBrdf(wo_l, wi_l, bsdf.alpha, bsdf.f0);
    if (f == vec3(0.0f)) continue;
    ++stats.shadow_rays;
    if (LightVisible(octree_, l, a, origin)) radiance += f * wi_l.z * vec3(a.normal_illuminance);
  }
  return radiance;
}

TileResult Tracer::RenderTile(const TileRect& tile) const {
  TileResult out;
  out.rect = tile;
  const size_t pixels = static_cast<size_t>(tile.width) * tile.height;
  out.rgb.assign(pixels, vec3(0.0f));
  out.variance.assign(pixels, 0.0f);
  const int spp = settings_.image.samples_per_pixel;
  // Fast path: a tile outside the scene's projected bounds sees only background (black, or a
  // uniform sky; a sky map is traced, so every pixel reads the map the same way).
  float bx0, by0, bx1, by1;
  const bool uniform_background = scene_.environment.kind != Environment::Kind::kMap || !sky_;
  if (uniform_background && camera_.ProjectBox(octree_.bounds(), &bx0, &by0, &bx1, &by1) &&
      (static_cast<float>(tile.x0) > bx1 + 1 ||
       static_cast<float>(tile.x0 + tile.width) < bx0 - 1 ||
       static_cast<float>(tile.y0) > by1 + 1 ||
       static_cast<float>(tile.y0 + tile.height) < by0 - 1)) {
    ++out.stats.background_tiles;
    out.stats.samples += static_cast<int64_t>(pixels) * spp;
    out.stats.background_samples += static_cast<int64_t>(pixels) * spp;
    out.stats.untraced_samples += static_cast<int64_t>(pixels) * spp;
    if (sky_) out.rgb.assign(pixels, scene_.environment.Factor());
    return out;
  }
  std::vector<vec2> jitter;
  for (int py = 0; py < tile.height; ++py)
    for (int px = 0; px < tile.width; ++px) {
      const int x = tile.x0 + px, y = tile.y0 + py;
      Rng rng(settings_.seed, static_cast<uint64_t>(x), static_cast<uint64_t>(y));
      Stratified2D(spp, rng, &jitter);
      dvec3 sum(0.0);
      double lsum = 0, lsum2 = 0;
      for (int s = 0; s < spp; ++s) {
        const Ray r = camera_.Generate(static_cast<float>(x) + jitter[s].x,
                                       static_cast<float>(y) + jitter[s].y);
        vec3 e;
        float lp;
        vec3 l = Trace(r, 0, false, rng, out.stats, &e, &lp);
        l += e;
        if (!IsFinite(l)) {
          ++out.stats.non_finite_samples;
          l = vec3(0.0f);
        }
        sum += dvec3(l);
        const double lum = Luminance(l);
        lsum += lum;
        lsum2 += lum * lum;
      }
      out.stats.samples += spp;
      const size_t i = static_cast<size_t>(py) * tile.width + px;
      out.rgb[i] = vec3(sum / static_cast<double>(spp));
      if (spp > 1) {
        const double mean = lsum / spp;
        const double var = std::max(0.0, (lsum2 - spp * mean * mean) / (spp - 1));
        out.variance[i] = static_cast<float>(var / spp);
      }
    }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Octree debug view

std::vector<vec3> Tracer::RenderOctreeView() const {
  const int w = camera_.width, h = camera_.height;
  std::vector<vec3> img(static_cast<size_t>(w) * h, vec3(0.0f));
  const std::vector<Octree::Cell>& cells = octree_.LeafCells();
  int max_depth = 1;
  for (const auto& c : cells) max_depth = std::max(max_depth, c.depth);
  const float pixel_angle = 2.0f * camera_.tan_half_fov / static_cast<float>(h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Ray r = camera_.Generate(static_cast<float>(x) + 0.5f, static_cast<float>(y) + 0.5f);
      const Hit hit = octree_.Intersect(r);
      if (!hit.Valid()) continue;
      const uint32_t tri = hit.triangle;
      const vec3* p = &scene_.positions[3 * static_cast<size_t>(tri)];
      const vec3 q = (1 - hit.b1 - hit.b2) * p[0] + hit.b1 * p[1] + hit.b2 * p[2];
      const vec3 ng = normals_[tri];
      const float facing = std::fabs(glm::dot(ng, r.dir));
      Octree::Cell cell;
      float line = 0;
      if (octree_.LocateLeaf(q, &cell)) {
        // Distance to the cell's faces, ignoring the axis the surface is most aligned with.
        int skip = 0;
        for (int k = 1; k < 3; ++k)
          if (std::fabs(ng[k]) > std::fabs(ng[skip])) skip = k;
        float d = std::numeric_limits<float>::max();
        for (int k = 0; k < 3; ++k) {
          if (k == skip) continue;
          d = std::min({d, q[k] - cell.box.lo[k], cell.box.hi[k] - q[k]});
        }
        const float footprint = hit.t * pixel_angle;
        line = d < footprint ? 1.0f : 0.0f;
      }
      const float s = static_cast<float>(cell.depth) / static_cast<float>(max_depth);
      const vec3 tint = glm::mix(vec3(0.2f, 0.4f, 1.0f), vec3(1.0f, 0.35f, 0.1f), s);
      img[static_cast<size_t>(y) * w + x] = (1.0f - 0.85f * line) * (0.25f + 0.75f * facing) * tint;
    }
  return img;
}

RenderedImage RenderTiles(const Tracer& tracer, const std::vector<TileRect>& tiles, int threads,
                          const std::function<void(size_t, size_t)>& progress) {
  RenderedImage out = BlankImageFor(tiles);
  std::mutex mu;
  std::atomic<size_t> next{0};
  size_t done = 0;
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(1)) < tiles.size();) {
      const TileResult r = tracer.RenderTile(tiles[i]);
      std::lock_guard<std::mutex> lock(mu);
      PasteTile(r, &out);
      ++done;
      if (progress) progress(done, tiles.size());
    }
  };
  const int n = threads > 0 ? threads : UsableCores();
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace rad
