// What the libFuzzer targets share: a private scratch directory per process (the loaders read
// files, so inputs are written there) and a check that aborts with the values when a loader
// accepted something that breaks the scene's invariants.
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/scene/scene.h"
#include "core/scene/scene_loader.h"
#include "core/util/file_util.h"

namespace rad::fuzz {

// A 2x2 8-bit RGB PNG (75 bytes) for the textures fuzzed scenes reference.
inline constexpr char kTinyPng[] = {
    (char)0x89, (char)0x50, (char)0x4e, (char)0x47, (char)0x0d, (char)0x0a, (char)0x1a, (char)0x0a,
    (char)0x00, (char)0x00, (char)0x00, (char)0x0d, (char)0x49, (char)0x48, (char)0x44, (char)0x52,
    (char)0x00, (char)0x00, (char)0x00, (char)0x02, (char)0x00, (char)0x00, (char)0x00, (char)0x02,
    (char)0x08, (char)0x02, (char)0x00, (char)0x00, (char)0x00, (char)0xfd, (char)0xd4, (char)0x9a,
    (char)0x73, (char)0x00, (char)0x00, (char)0x00, (char)0x12, (char)0x49, (char)0x44, (char)0x41,
    (char)0x54, (char)0x78, (char)0x9c, (char)0x63, (char)0xf8, (char)0xcf, (char)0x00, (char)0x04,
    (char)0xff, (char)0x41, (char)0xe8, (char)0xff, (char)0xff, (char)0xff, (char)0x00, (char)0x1f,
    (char)0xee, (char)0x05, (char)0xfb, (char)0x6d, (char)0xdc, (char)0xce, (char)0xad, (char)0x00,
    (char)0x00, (char)0x00, (char)0x00, (char)0x49, (char)0x45, (char)0x4e, (char)0x44, (char)0xae,
    (char)0x42, (char)0x60, (char)0x82,
};

inline const std::string& ScratchDir(const char* target) {
  static const std::string dir = [&] {
    const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                    (std::string(target) + "." + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  return dir;
}

inline void Write(const std::string& path, const std::string& bytes) {
  if (!WriteFileBytes(path, bytes).ok()) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    std::abort();
  }
}

// Limits small enough that a fuzzed input cannot ask for more memory than the fuzzer allows,
// with references confined to the scene's directory (as the server loads client scenes).
inline SceneLimits FuzzLimits() {
  SceneLimits l;
  l.max_file_bytes = 1 << 20;
  l.max_triangles = 1 << 16;
  l.max_texture_pixels = 1 << 16;
  l.max_scene_texture_pixels = 1 << 18;
  l.confine_to_directory = true;
  return l;
}

#define RAD_FUZZ_CHECK(cond, ...)                            \
  do {                                                       \
    if (!(cond)) {                                           \
      std::fprintf(stderr, "invariant failed: %s: ", #cond); \
      std::fprintf(stderr, __VA_ARGS__);                     \
      std::fprintf(stderr, "\n");                            \
      std::abort();                                          \
    }                                                        \
  } while (0)

// What every loaded scene must hold, whatever the input was.
inline void CheckScene(const Scene& s) {
  const size_t tris = s.material.size();
  RAD_FUZZ_CHECK(tris > 0, "an accepted scene has no triangles");
  RAD_FUZZ_CHECK(s.positions.size() == 3 * tris, "%zu positions for %zu triangles",
                 s.positions.size(), tris);
  RAD_FUZZ_CHECK(s.normals.size() == 3 * tris && s.uv0.size() == 3 * tris,
                 "%zu normals, %zu uvs for %zu triangles", s.normals.size(), s.uv0.size(), tris);
  for (const vec3& p : s.positions)
    RAD_FUZZ_CHECK(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z),
                   "non-finite position (%g, %g, %g)", p.x, p.y, p.z);
  for (uint32_t m : s.material)
    RAD_FUZZ_CHECK(m < s.materials.size(), "material %u of %zu", m, s.materials.size());
  for (const Material& m : s.materials) {
    RAD_FUZZ_CHECK(m.kd_texture < static_cast<int>(s.textures.size()) &&
                       m.mr_texture < static_cast<int>(s.textures.size()),
                   "textures %d, %d of %zu", m.kd_texture, m.mr_texture, s.textures.size());
    for (int c = 0; c < 3; ++c)
      RAD_FUZZ_CHECK(std::isfinite(m.kd[c]) && std::isfinite(m.ke[c]) && m.ke[c] >= 0,
                     "material '%s': kd %g, ke %g", m.name.c_str(), m.kd[c], m.ke[c]);
  }
  for (const Texture& t : s.textures)
    RAD_FUZZ_CHECK(
        t.width > 0 && t.height > 0 && t.texels.size() == static_cast<size_t>(t.width) * t.height,
        "texture %dx%d with %zu texels", t.width, t.height, t.texels.size());
}

}  // namespace rad::fuzz
