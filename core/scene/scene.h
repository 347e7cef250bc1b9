// The in-memory scene every stage works on: a flat triangle soup (3 corners per triangle),
// materials and textures. Loaded and validated once (scene_loader.h); immutable afterwards.
// Thread-safety: const access from any number of threads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/scene/environment.h"
#include "core/scene/light.h"
#include "core/util/math.h"

namespace rad {

// Linear-light RGB texture, row 0 = top row (v = 0), as glTF. sRGB 8-bit files are decoded
// to linear at load time.
struct Texture {
  std::string path;  // as referenced by the scene file, for messages
  int width = 0;
  int height = 0;
  std::vector<vec3> texels;  // width * height, row-major from the top row
  // true: data, not colour (glTF metallicRoughnessTexture): stored and written without the
  // sRGB transfer function.
  bool linear = false;
  bool from_srgb = false;  // decoded from an 8/16-bit (sRGB-encoded) file
  // The alpha channel (linear, in [0, 1]); empty: the image has none (opaque).
  std::vector<float> alpha;
  // Bilinear, wrapping (GL_REPEAT), uv in texture space (u right, v down).
  vec3 Sample(vec2 uv) const;
  float SampleAlpha(vec2 uv) const;  // as Sample; 1 without an alpha channel
  // As Sample, but clamped in v (latitude-longitude maps: the poles do not blend with each
  // other); 0 for an empty texture.
  vec3 SampleClampedV(vec2 uv) const;
};

struct Material {
  std::string name;
  vec3 kd{0.8f};        // diffuse albedo (glTF base colour), linear, each channel in [0, 1)
  vec3 ke{0.0f};        // emitted radiance from the front face, scene units, >= 0
  int kd_texture = -1;  // index into Scene::textures, multiplies kd
  // Specular parameters (used by the tracer; the baker treats every surface as Lambertian
  // with albedo kd). docs/materials.md has the MTL and glTF mappings.
  vec3 ks{0.0f};           // F0 of the dielectric layer; 0 (and metallic 0): no specular
  float roughness = 1.0f;  // perceptual roughness in [0, 1] (alpha = roughness^2)
  float metallic = 0.0f;   // in [0, 1]; F0 = mix(ks, base colour, metallic)
  int mr_texture = -1;     // glTF metallicRoughnessTexture (G: roughness, B: metallic factors)
  // Alpha mask (glTF alphaMode MASK, and BLEND read as MASK at 0.5; MTL map_d): a point whose
  // alpha = alpha_factor x (alpha_texture's alpha there, or 1) is under alpha_cutoff is a hole
  // for the hemicube, the octree and the tracer. alpha_cutoff < 0: opaque.
  float alpha_cutoff = -1.0f;
  float alpha_factor = 1.0f;  // glTF baseColorFactor's alpha
  int alpha_texture = -1;     // a texture with an alpha channel (glTF: the base colour's)
  // Both sides face outwards (glTF doubleSided): each triangle has a mirrored copy (opposite
  // winding, its own lightmap texels), and a back face of either is not seen (the copy is).
  bool double_sided = false;
  bool Masked() const { return alpha_cutoff >= 0; }
  bool Specular() const { return metallic > 0 || ks.r > 0 || ks.g > 0 || ks.b > 0; }
  bool Emissive() const { return ke.r > 0 || ke.g > 0 || ke.b > 0; }
};

// A camera of the scene file (glTF perspective camera nodes): where the file is meant to be
// seen from. A job spec's `camera.name` picks one; by default a scene's first camera is used.
struct SceneCamera {
  std::string name;  // glTF camera name, else its node's, else "cameras[i]"
  dvec3 position{0.0};
  dvec3 forward{0.0, 0.0, -1.0};  // unit: the view direction
  dvec3 up{0.0, 1.0, 0.0};        // unit, perpendicular to forward
  double vertical_fov_deg = 39.3077;
};

struct Scene {
  std::string source_path;
  // 3 entries per triangle, corners in counter-clockwise order seen from the front face.
  std::vector<vec3> positions;
  std::vector<vec3> normals;  // shading normals (geometric where the file has none)
  std::vector<vec2> uv0;      // texture coordinates (v = 0 at the image's top row)
  std::vector<vec2> uv1;      // lightmap coordinates from the file (glTF TEXCOORD_1); may be empty
  std::vector<uint32_t> material;  // one per triangle
  std::vector<Material> materials;
  std::vector<Texture> textures;
  Aabb bounds;
  // From a baked scene (rad-baker's scene.gltf): the lightmap page of every triangle and the
  // page files (absolute paths); empty for other scenes.
  std::vector<uint32_t> lightmap_page;
  std::vector<std::string> lightmap_files;
  std::vector<SceneCamera> cameras;  // in node order (depth first from the scene's roots)
  // glTF KHR_lights_punctual lights, placed by their nodes, in node order (a light that two
  // nodes reference is there twice).
  std::vector<PunctualLight> lights;
  // The sky (job spec `environment`, set by LoadEnvironment; a baked scene carries its bake's).
  Environment environment;
  std::vector<std::string> warnings;
  int64_t degenerate_dropped = 0;

  size_t TriangleCount() const { return material.size(); }
  vec3 GeometricNormal(size_t t) const;  // unit length (validated non-degenerate)
  double Area(size_t t) const;
  // Diffuse albedo at a corner-interpolated point (barycentrics b1, b2), texture applied.
  vec3 Albedo(size_t t, float b1, float b2) const;
  // Whether the point (barycentrics b1, b2) of triangle t is a hole of an alpha mask.
  bool IsHole(size_t t, float b1, float b2) const;
  // Whether a ray hit there (front or back face) is a surface at all: not a hole, not the
  // back of a double-sided triangle (its mirrored copy is hit instead). For the octree's
  // hit filter.
  bool SeenAt(size_t t, float b1, float b2, bool front) const;
  // Some material has an alpha mask or two sides (the tracer and the baker's shadow rays
  // then filter their hits).
  bool HasMasksOrTwoSides() const;
  bool HasEmitters() const;  // emissive triangles
  // Anything that sends light: emissive triangles, punctual lights with some intensity, or
  // the sky.
  bool HasLightSources() const;
  // Largest albedo channel over all materials and texels, per channel: the bound on how fast
  // diffuse bounces decay (used by the convergence estimate).
  vec3 MaxAlbedo() const;
};

}  // namespace rad
