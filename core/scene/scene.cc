#include "core/scene/scene.h"

#include <algorithm>
#include <cmath>

namespace rad {

namespace {

// Bilinear lookup of at(x, y) over a width x height grid, uv in texture space (u right,
// v down): u wraps (GL_REPEAT), v wraps too or, with clamp_v, stops at the first and last rows.
template <typename T, typename At>
T Bilinear(int width, int height, vec2 uv, bool clamp_v, At at) {
  const float x = uv.x * static_cast<float>(width) - 0.5f;
  float y = uv.y * static_cast<float>(height) - 0.5f;
  if (clamp_v) y = std::clamp(y, 0.0f, static_cast<float>(height - 1));
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  auto wrap = [](long i, int n) { return static_cast<int>(((i % n) + n) % n); };
  const int x0 = wrap(static_cast<long>(fx), width), x1 = wrap(static_cast<long>(fx) + 1, width);
  const int y0 = wrap(static_cast<long>(fy), height);
  const int y1 = clamp_v ? std::min(y0 + 1, height - 1) : wrap(static_cast<long>(fy) + 1, height);
  return (1 - ty) * ((1 - tx) * at(x0, y0) + tx * at(x1, y0)) +
         ty * ((1 - tx) * at(x0, y1) + tx * at(x1, y1));
}

}  // namespace

vec3 Texture::Sample(vec2 uv) const {
  if (width == 0 || height == 0) return vec3(1.0f);
  return Bilinear<vec3>(width, height, uv, false,
                        [&](int x, int y) { return texels[static_cast<size_t>(y) * width + x]; });
}

vec3 Texture::SampleClampedV(vec2 uv) const {
  if (width == 0 || height == 0) return vec3(0.0f);
  return Bilinear<vec3>(width, height, uv, true,
                        [&](int x, int y) { return texels[static_cast<size_t>(y) * width + x]; });
}

float Texture::SampleAlpha(vec2 uv) const {
  if (alpha.empty() || width == 0 || height == 0) return 1.0f;
  return Bilinear<float>(width, height, uv, false,
                         [&](int x, int y) { return alpha[static_cast<size_t>(y) * width + x]; });
}

bool Scene::IsHole(size_t t, float b1, float b2) const {
  const Material& m = materials[material[t]];
  if (!m.Masked()) return false;
  float a = m.alpha_factor;
  if (m.alpha_texture >= 0) {
    const vec2 uv = (1 - b1 - b2) * uv0[3 * t] + b1 * uv0[3 * t + 1] + b2 * uv0[3 * t + 2];
    a *= textures[m.alpha_texture].SampleAlpha(uv);
  }
  return a < m.alpha_cutoff;
}

bool Scene::SeenAt(size_t t, float b1, float b2, bool front) const {
  if (!front && materials[material[t]].double_sided) return false;
  return !IsHole(t, b1, b2);
}

bool Scene::HasMasksOrTwoSides() const {
  for (const Material& m : materials)
    if (m.Masked() || m.double_sided) return true;
  return false;
}

vec3 Scene::GeometricNormal(size_t t) const {
  const dvec3 a(positions[3 * t]), b(positions[3 * t + 1]), c(positions[3 * t + 2]);
  return vec3(glm::normalize(glm::cross(b - a, c - a)));
}

double Scene::Area(size_t t) const {
  const dvec3 a(positions[3 * t]), b(positions[3 * t + 1]), c(positions[3 * t + 2]);
  return 0.5 * glm::length(glm::cross(b - a, c - a));
}

vec3 Scene::Albedo(size_t t, float b1, float b2) const {
  const Material& m = materials[material[t]];
  if (m.kd_texture < 0) return m.kd;
  const vec2 uv = (1 - b1 - b2) * uv0[3 * t] + b1 * uv0[3 * t + 1] + b2 * uv0[3 * t + 2];
  return m.kd * textures[m.kd_texture].Sample(uv);
}

bool Scene::HasEmitters() const {
  for (uint32_t m : material)
    if (materials[m].Emissive()) return true;
  return false;
}

bool Scene::HasLightSources() const {
  for (const PunctualLight& l : lights)
    if (l.intensity > 0 && (l.color.r > 0 || l.color.g > 0 || l.color.b > 0)) return true;
  return environment.Active() || HasEmitters();
}

vec3 Scene::MaxAlbedo() const {
  vec3 hi(0.0f);
  std::vector<bool> used(materials.size(), false);
  for (uint32_t m : material) used[m] = true;
  for (size_t i = 0; i < materials.size(); ++i) {
    if (!used[i]) continue;
    const Material& m = materials[i];
    vec3 tex_max(1.0f);
    if (m.kd_texture >= 0) {
      tex_max = vec3(0.0f);
      for (const vec3& c : textures[m.kd_texture].texels) tex_max = glm::max(tex_max, c);
    }
    hi = glm::max(hi, m.kd * tex_max);
  }
  return hi;
}

}  // namespace rad
