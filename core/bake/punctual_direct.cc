#include "core/bake/punctual_direct.h"

#include <algorithm>
#include <atomic>
#include <thread>

#include "core/trace/light_rays.h"
#include "core/util/sysinfo.h"

namespace rad {

std::unique_ptr<PunctualDirect> PunctualDirect::Create(const Scene& scene, size_t atlas_texels,
                                                       int64_t memo_bytes) {
  if (scene.lights.empty()) return nullptr;
  std::unique_ptr<PunctualDirect> d(new PunctualDirect());
  d->octree_ = Octree::Build(scene.positions, OctreeOptions{});
  if (scene.HasMasksOrTwoSides()) {
    d->masks_.materials = scene.materials;
    d->masks_.material = scene.material;
    d->masks_.uv0 = scene.uv0;
    for (const Texture& t : scene.textures) {
      Texture& a = d->masks_.textures.emplace_back();
      a.width = t.width;
      a.height = t.height;
      a.alpha = t.alpha;
    }
    d->octree_.SetHitFilter(SceneHitFilter(d->masks_));
  }
  d->scene_scale_ = SceneScale(scene.bounds);
  d->atlas_texels_ = atlas_texels;
  d->memo_bytes_ = memo_bytes;
  d->SetLights(scene.lights);
  return d;
}

void PunctualDirect::SetLights(const std::vector<PunctualLight>& lights) {
  bool same = lights.size() == lights_.size();
  for (size_t i = 0; same && i < lights.size(); ++i)
    same = lights[i].type == lights_[i].type && lights[i].position == lights_[i].position &&
           lights[i].direction == lights_[i].direction;
  lights_ = lights;
  if (same && !memo_.empty()) return;
  const double bytes = static_cast<double>(atlas_texels_) * static_cast<double>(lights_.size());
  memo_.clear();
  if (bytes <= static_cast<double>(memo_bytes_)) memo_.assign(static_cast<size_t>(bytes), 0);
}

dvec3 PunctualDirect::At(const GatherPoint& p, int64_t* rays) {
  const dvec3 x(p.position), n(p.normal);
  const vec3 origin = OffsetRayOrigin(p.position, p.normal, scene_scale_);
  const bool memo = !memo_.empty() && p.texel != GatherPoint::kNoTexel && p.texel < atlas_texels_;
  dvec3 h(0.0);
  for (size_t l = 0; l < lights_.size(); ++l) {
    const LightArrival a = ArriveAt(lights_[l], x);
    const double c = glm::dot(n, a.to_light);
    if (!(c > 0) || a.normal_illuminance == dvec3(0.0)) continue;
    uint8_t* known = memo ? &memo_[static_cast<size_t>(p.texel) * lights_.size() + l] : nullptr;
    if (known == nullptr || *known == 0) {
      ++*rays;
      const uint8_t v = LightVisible(octree_, lights_[l], a, origin) ? 1 : 2;
      if (known != nullptr) *known = v;
      if (v == 2) continue;
    } else if (*known == 2) {
      continue;
    }
    h += a.normal_illuminance * (c / kPi);
  }
  return h;
}

template <typename Value>
void PunctualDirect::AddEach(const std::vector<GatherPoint>& points, Value at) {
  const size_t n = points.size();
  const int threads = static_cast<int>(std::min<size_t>(UsableCores(), (n + 255) / 256));
  std::atomic<size_t> next{0};
  std::atomic<int64_t> rays{0};
  auto work = [&] {
    int64_t my_rays = 0;
    for (size_t b; (b = next.fetch_add(256)) < n;)
      for (size_t i = b; i < std::min(n, b + 256); ++i) {
        const dvec3 h = At(points[i], &my_rays);
        vec3& v = at(i);
        v = vec3(dvec3(v) + h);
      }
    rays += my_rays;
  };
  if (threads <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  shadow_rays_ += rays;
}

void PunctualDirect::Add(const std::vector<GatherPoint>& points, std::vector<GatherValue>* out) {
  AddEach(points, [out](size_t i) -> vec3& { return (*out)[i].h; });
}

void PunctualDirect::Add(const std::vector<GatherPoint>& points, std::vector<vec3>* h) {
  AddEach(points, [h](size_t i) -> vec3& { return (*h)[i]; });
}

}  // namespace rad
