#include "core/scene/environment.h"

#include <algorithm>
#include <cmath>

#include "core/scene/scene.h"

namespace rad {

bool Environment::Active() const {
  if (kind == Kind::kNone || !(scale > 0)) return false;
  if (kind == Kind::kUniform) return radiance.r > 0 || radiance.g > 0 || radiance.b > 0;
  return map != nullptr;
}

vec3 Environment::Factor() const {
  switch (kind) {
    case Kind::kNone:
      return vec3(0.0f);
    case Kind::kUniform:
      return radiance * static_cast<float>(scale);
    case Kind::kMap:
      return vec3(static_cast<float>(scale));
  }
  return vec3(0.0f);
}

vec3 Environment::Basis(const vec3& d) const {
  if (kind != Kind::kMap || map == nullptr) return vec3(1.0f);
  return SampleEquirect(*map, EquirectUv(d));
}

vec3 SampleEquirect(const Texture& t, vec2 uv) {
  if (t.width == 0 || t.height == 0) return vec3(0.0f);
  const float x = uv.x * static_cast<float>(t.width) - 0.5f;
  const float y = std::clamp(uv.y * static_cast<float>(t.height) - 0.5f, 0.0f,
                             static_cast<float>(t.height - 1));
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  const int x0 = static_cast<int>(((static_cast<long>(fx) % t.width) + t.width) % t.width);
  const int x1 = (x0 + 1) % t.width;
  const int y0 = static_cast<int>(fy), y1 = std::min(y0 + 1, t.height - 1);
  auto at = [&](int xx, int yy) { return t.texels[static_cast<size_t>(yy) * t.width + xx]; };
  return (1 - ty) * ((1 - tx) * at(x0, y0) + tx * at(x1, y0)) +
         ty * ((1 - tx) * at(x0, y1) + tx * at(x1, y1));
}

vec2 EquirectUv(const vec3& d) {
  const double u = 0.5 + std::atan2(static_cast<double>(d.z), static_cast<double>(d.x)) / (2 * kPi);
  const double v = std::acos(std::clamp(static_cast<double>(d.y), -1.0, 1.0)) / kPi;
  return vec2(static_cast<float>(u), static_cast<float>(v));
}

}  // namespace rad
