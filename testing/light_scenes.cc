#include "testing/light_scenes.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "testing/gl_fixture.h"
#include "worker/trace/local_trace.h"

namespace rad::testing {

namespace fs = std::filesystem;
using json = nlohmann::json;

QuadSpec Horizontal(double r, double y, bool up, int material) {
  QuadSpec q{{{-r, y, -r}, {-r, y, r}, {r, y, r}, {r, y, -r}}, material};
  if (!up) std::swap(q.c[1], q.c[3]);
  return q;
}

std::vector<double> AimMinusZ(const dvec3& d) {
  const dvec3 from(0, 0, -1);
  const dvec3 axis = glm::cross(from, d);
  const double s = glm::length(axis), c = glm::dot(from, d);
  if (s < 1e-12) return c > 0 ? std::vector<double>{0, 0, 0, 1} : std::vector<double>{1, 0, 0, 0};
  const double half = std::atan2(s, c) / 2;
  const dvec3 a = axis / s * std::sin(half);
  return {a.x, a.y, a.z, std::cos(half)};
}

void WriteScene(const LightScene& s, const std::string& dir) {
  fs::create_directories(dir);
  std::vector<float> pos[2], uv[2];
  const float corner_uv[4][2] = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  for (const QuadSpec& q : s.quads)
    for (int k : {0, 1, 2, 0, 2, 3}) {
      for (int a = 0; a < 3; ++a)
        pos[q.material].push_back(static_cast<float>(q.c[k][a] * s.scale));
      uv[q.material].insert(uv[q.material].end(), corner_uv[k], corner_uv[k] + 2);
    }
  std::ofstream bin(dir + "/scene.bin", std::ios::binary);
  json accessors = json::array(), views = json::array(), prims = json::array();
  size_t offset = 0;
  auto add_view = [&](const std::vector<float>& data) {
    bin.write(reinterpret_cast<const char*>(data.data()), data.size() * 4);
    views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", data.size() * 4}});
    offset += data.size() * 4;
    return views.size() - 1;
  };
  for (int m = 0; m < 2; ++m) {
    if (pos[m].empty()) continue;
    vec3 lo(1e30f), hi(-1e30f);
    for (size_t i = 0; i < pos[m].size(); i += 3) {
      lo = glm::min(lo, vec3(pos[m][i], pos[m][i + 1], pos[m][i + 2]));
      hi = glm::max(hi, vec3(pos[m][i], pos[m][i + 1], pos[m][i + 2]));
    }
    accessors.push_back({{"bufferView", add_view(pos[m])},
                         {"componentType", 5126},
                         {"count", pos[m].size() / 3},
                         {"type", "VEC3"},
                         {"min", {lo.x, lo.y, lo.z}},
                         {"max", {hi.x, hi.y, hi.z}}});
    accessors.push_back({{"bufferView", add_view(uv[m])},
                         {"componentType", 5126},
                         {"count", uv[m].size() / 2},
                         {"type", "VEC2"}});
    prims.push_back(
        {{"attributes", {{"POSITION", accessors.size() - 2}, {"TEXCOORD_0", accessors.size() - 1}}},
         {"material", m}});
  }
  bin.close();
  json doc = {{"asset", {{"version", "2.0"}}},
              {"extensionsUsed", {"KHR_materials_specular"}},
              {"scene", 0},
              {"scenes", {{{"nodes", {0}}}}},
              {"nodes", {{{"mesh", 0}}}},
              {"meshes", {{{"primitives", prims}}}},
              {"materials", {s.floor_material, s.other_material}},
              {"buffers", {{{"uri", "scene.bin"}, {"byteLength", offset}}}},
              {"bufferViews", views},
              {"accessors", accessors}};
  if (!s.light.is_null()) {
    doc["extensionsUsed"].push_back("KHR_lights_punctual");
    doc["extensions"] = {{"KHR_lights_punctual", {{"lights", {s.light}}}}};
    doc["scenes"][0]["nodes"].push_back(1);
    doc["nodes"].push_back({{"translation",
                             {s.light_position.x * s.scale, s.light_position.y * s.scale,
                              s.light_position.z * s.scale}},
                            {"rotation", AimMinusZ(glm::normalize(s.light_direction))},
                            {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  }
  if (s.extra.is_object())
    for (const auto& [key, value] : s.extra.items()) doc[key] = value;
  std::ofstream(dir + "/scene.gltf") << doc.dump(1);
  if (!s.sky_map.pixels.empty()) {
    EXPECT_TRUE(WriteExr(dir + "/sky.exr", s.sky_map).ok());
  }
  if (s.write_files) s.write_files(dir);
}

Result BakeAndTrace(const LightScene& s, const std::string& name,
                    const std::vector<dvec3>& probes) {
  Result out;
  const std::string dir = ::testing::TempDir() + "/gl_lights_test/" + name;
  fs::remove_all(dir);
  WriteScene(s, dir + "/in");
  json spec = {
      {"bake",
       {{"texel_size", 0.05 * s.scale}, {"hemicube_resolution", s.hemicube}, {"max_passes", 8}}},
      {"camera",
       {{"position", {0, 2 * s.scale, 0}},
        {"look_at", {0, 0, 0}},
        {"up", {0, 0, -1}},
        {"vertical_fov_deg", 40}}},
      {"image", {{"width", 48}, {"height", 48}, {"samples_per_pixel", 64}}},
      {"probes", json::array()}};
  if (!s.environment.is_null()) spec["environment"] = s.environment;
  if (s.bake.is_object())
    for (const auto& [key, value] : s.bake.items()) spec["bake"][key] = value;
  for (const dvec3& p : probes)
    spec["probes"].push_back(
        {{"position", {p.x * s.scale, p.y * s.scale, p.z * s.scale}}, {"normal", {0, 1, 0}}});
  auto parsed = ParseJobSpecJson(spec.dump(), "test");
  EXPECT_TRUE(parsed.ok()) << parsed.status();
  BakeJob job;
  job.scene_path = dir + "/in/scene.gltf";
  job.spec = *parsed;
  job.out_dir = dir + "/bake";
  auto run = RunBake(job, testing::SharedGl());
  EXPECT_TRUE(run.ok()) << run.status();
  if (!run.ok()) return out;
  out.bake = *std::move(run);
  auto loaded = LoadBake(job.out_dir, "", 2);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  if (!loaded.ok()) return out;
  out.tracer = std::move(loaded->tracer);
  out.image = RenderTiles(*out.tracer, out.tracer->Tiles(), 2).rgb;
  return out;
}

int ExpectTexels(const Result& r, const std::function<double(const dvec3&)>& h, double peak,
                 const std::function<bool(const dvec3&)>& skip,
                 const std::function<double(const dvec3&)>& tolerance) {
  int checked = 0, bad = 0;
  const Atlas& atlas = r.bake.bake.atlas;
  for (size_t i = 0; i < atlas.texels.size(); ++i) {
    const Texel& t = atlas.texels[i];
    const Aabb& b = r.bake.bake.scene.bounds;
    if (t.normal.y < 0.5f || t.position.y > 1e-3f * glm::length(b.hi - b.lo))
      continue;  // floor only
    const dvec3 p(t.position);
    if (skip && skip(p)) continue;
    const double want = h(p);
    const double tol = tolerance ? tolerance(p) : std::max(1e-4 * want, 1e-6 * peak);
    for (int c = 0; c < 3; ++c) {
      const double got = r.bake.solve.h[i][c];
      if (std::fabs(got - want) > tol && ++bad <= 5)
        ADD_FAILURE() << "texel " << i << " at (" << p.x << ", " << p.z << "): H = " << got
                      << ", closed form " << want;
    }
    ++checked;
  }
  EXPECT_EQ(bad, 0);
  return checked;
}

void ExpectPixels(const Result& r, double scale, const std::function<double(const dvec3&)>& h,
                  double kd, double peak, double abs,
                  const std::function<bool(const dvec3&)>& skip) {
  ASSERT_TRUE(r.tracer);
  const PinholeCamera& cam = r.tracer->camera();
  int checked = 0, bad = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double want = 0;
      bool out = false;
      for (int sy = 0; sy < 8; ++sy)
        for (int sx = 0; sx < 8; ++sx) {
          const Ray ray = cam.Generate(x + (sx + 0.5f) / 8, y + (sy + 0.5f) / 8);
          const dvec3 o(ray.origin), d(ray.dir);
          const dvec3 p = o + d * (-o.y / d.y);
          out |= std::fabs(p.x) > 0.8 * scale || std::fabs(p.z) > 0.8 * scale || (skip && skip(p));
          want += kd * h(p) / 64;
        }
      if (out) continue;
      const double got = r.image[static_cast<size_t>(y) * cam.width + x].g;
      if (std::fabs(got - want) > std::max(0.01 * want, abs * kd * peak) && ++bad <= 5)
        ADD_FAILURE() << "pixel (" << x << ", " << y << "): " << got << ", closed form " << want;
      ++checked;
    }
  EXPECT_EQ(bad, 0);
  EXPECT_GT(checked, 500);
}

double PolygonFormFactor(const dvec3& p, const dvec3& n, const std::vector<dvec3>& poly) {
  double f = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const dvec3 a = glm::normalize(poly[i] - p),
                b = glm::normalize(poly[(i + 1) % poly.size()] - p);
    const dvec3 c = glm::cross(a, b);
    const double len = glm::length(c);
    if (len > 0) f += std::atan2(len, glm::dot(a, b)) * glm::dot(n, c / len);
  }
  return std::fabs(f) / (2 * kPi);
}

std::function<double(const dvec3&)> PointLightOnFloor(const dvec3& light, double intensity) {
  return [=](const dvec3& p) {
    const dvec3 d = light - p;
    const double d2 = glm::dot(d, d);
    return intensity * (d.y / std::sqrt(d2)) / d2 / kPi;
  };
}

void WriteRgbaPng(const std::string& path, int width, int height,
                  const std::vector<unsigned char>& rgba) {
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out && out->open(path, OIIO::ImageSpec(width, height, 4, OIIO::TypeDesc::UINT8)) &&
              out->write_image(OIIO::TypeDesc::UINT8, rgba.data()) && out->close())
      << path;
}

}  // namespace rad::testing
