// Scenes for the lights, sky and material tests (tests/gl_lights_test.cc, gl_sky_test.cc,
// gl_masks_test.cc): quads, one KHR_lights_punctual light and a spec `environment` written
// as a glTF file, baked with rad-baker's pipeline and traced from the bake's scene.gltf (so
// the loader, the bake, the baked scene and the tracer are all in the path), and checks of
// every texel and pixel against a closed form.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scene/image_io.h"
#include "worker/bake/baker.h"
#include "worker/trace/tracer.h"

namespace rad::testing {

// A quad's corners, counter-clockwise seen from its front, before scaling; texture
// coordinates (0,0), (0,1), (1,1), (1,0) at c[0..3]. Material 0 is LightScene's
// floor_material, 1 its other_material.
struct QuadSpec {
  dvec3 c[4];
  int material = 0;
};

// A horizontal quad at height y spanning [-r, r]² in x and z, facing up or down.
QuadSpec Horizontal(double r, double y, bool up, int material);

// The rotation (x, y, z, w) taking -Z to the unit vector d.
std::vector<double> AimMinusZ(const dvec3& d);

struct LightScene {
  double scale = 1;
  int hemicube = 16;                                          // N
  std::vector<QuadSpec> quads = {Horizontal(1, 0, true, 0)};  // the floor
  nlohmann::json light;       // the KHR_lights_punctual light (null: none)
  dvec3 light_position{0.0};  // before scaling
  dvec3 light_direction{0, -1, 0};
  nlohmann::json environment;  // the spec's (null: none)
  RgbImage sky_map;            // written as sky.exr next to the scene when not empty
  // Lambertian (KHR_materials_specular's factor 0: no dielectric layer), albedo 0.5.
  nlohmann::json floor_material = {
      {"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.5, 0.5, 1}}, {"metallicFactor", 0}}},
      {"extensions", {{"KHR_materials_specular", {{"specularFactor", 0}}}}}};
  nlohmann::json other_material = {
      {"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0}}}};
  nlohmann::json extra;  // top-level glTF members added as they are (images, textures)
  nlohmann::json bake;   // spec `bake` fields laid over the defaults here
  // Writes more files into the scene's directory (images the extra members name).
  std::function<void(const std::string& dir)> write_files;
};

// Writes dir/scene.gltf (+ scene.bin, sky.exr, write_files').
void WriteScene(const LightScene& s, const std::string& dir);

struct Result {
  BakeRun bake;
  std::unique_ptr<Tracer> tracer;
  std::vector<vec3> image;
};

// Bakes the scene (texel 0.05 x scale) with probes at `probes` (before scaling, on the floor,
// facing up) and traces a 48 x 48 view (64 samples a pixel) from (0, 2, 0) x scale straight
// down.
Result BakeAndTrace(const LightScene& s, const std::string& name, const std::vector<dvec3>& probes);

// Checks every texel facing up at y = 0 against h(position) (relative 1e-4, or 1e-6 of `peak`
// absolute where h is 0, or `tolerance(position)` where given) and counts them;
// `skip(position)` leaves a texel out (near a shadow's edge).
int ExpectTexels(const Result& r, const std::function<double(const dvec3&)>& h, double peak,
                 const std::function<bool(const dvec3&)>& skip = nullptr,
                 const std::function<double(const dvec3&)>& tolerance = nullptr);

// Pixels whose floor points (y = 0) lie inside [-0.8, 0.8]² x scale: Kd x the mean of H over
// the pixel (8 x 8 points) within 1% (the lightmap's bilinear reconstruction and the 64
// jittered samples' error; the light changes by up to 9% across a pixel), or within `abs` x
// Kd x `peak` where H is small; `skip(point)` leaves a pixel out.
void ExpectPixels(const Result& r, double scale, const std::function<double(const dvec3&)>& h,
                  double kd, double peak, double abs,
                  const std::function<bool(const dvec3&)>& skip = nullptr);

// The form factor from a point p (unit normal n) to a polygon entirely in front of it:
// Lambert's contour integral, F = 1/(2 pi) sum_edges angle_i (n . unit(R_i x R_i+1)).
double PolygonFormFactor(const dvec3& p, const dvec3& n, const std::vector<dvec3>& poly);

// H = I cos(theta) / (pi d²) of a point light of intensity I at `light` on a floor facing +y.
std::function<double(const dvec3&)> PointLightOnFloor(const dvec3& light, double intensity);

// An 8-bit RGBA PNG (row-major from the top row, 4 bytes a pixel).
void WriteRgbaPng(const std::string& path, int width, int height,
                  const std::vector<unsigned char>& rgba);

inline constexpr double kScales[] = {1e-3, 1, 1e4};

}  // namespace rad::testing
