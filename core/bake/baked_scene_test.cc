// The baked glTF writer against the scene loader: materials survive the round trip.
#include "core/bake/baked_scene.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "core/bake/atlas.h"
#include "core/scene/scene_loader.h"
#include "core/util/file_util.h"

namespace rad {
namespace {

namespace fs = std::filesystem;

std::string Dir() {
  const fs::path d = fs::path(::testing::TempDir()) / "rad_baked_scene_test";
  fs::create_directories(d);
  return d.string();
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = (fs::path(Dir()) / name).string();
  EXPECT_TRUE(WriteFileBytes(path, text).ok()) << path;
  return path;
}

// Materials: classic MTL (Ks/Ns), the PBR extension (Pr/Pm, also Pr 0), and the round trip
// through the baked glTF (KHR_materials_specular, lightmap pages).
TEST(Materials, MtlClassicAndPbrExtension) {
  Write("mat.mtl",
        "newmtl matte\nKd 0.5 0.5 0.5\n"
        "newmtl plastic\nKd 0.5 0.1 0.1\nKs 0.05 0.05 0.05\nNs 98\n"
        "newmtl chrome\nKd 0.9 0.9 0.9\nPm 1\nPr 0\n"
        "newmtl rough\nKd 0.2 0.4 0.6\nPr 0.5\n");
  const std::string obj = Write("mat.obj",
                                "mtllib mat.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                "usemtl matte\nf 1 2 3\nusemtl plastic\nf 1 2 3\n"
                                "usemtl chrome\nf 1 2 3\nusemtl rough\nf 1 2 3\n");
  auto s = LoadScene(obj);
  ASSERT_TRUE(s.ok()) << s.status();
  std::map<std::string, Material> m;
  for (const Material& x : s->materials) m[x.name] = x;
  EXPECT_FALSE(m["matte"].Specular());
  EXPECT_TRUE(m["plastic"].Specular());
  EXPECT_FLOAT_EQ(m["plastic"].ks.r, 0.05f);
  // Ns 98: alpha = sqrt(2 / 100) (Walter et al. 2007), roughness = sqrt(alpha).
  EXPECT_NEAR(m["plastic"].roughness * m["plastic"].roughness, std::sqrt(0.02f), 1e-6f);
  EXPECT_FLOAT_EQ(m["chrome"].metallic, 1.0f);
  EXPECT_FLOAT_EQ(m["chrome"].roughness, 0.0f);  // Pr 0 is a mirror, not "absent"
  EXPECT_FLOAT_EQ(m["rough"].roughness, 0.5f);
  EXPECT_FLOAT_EQ(m["rough"].metallic, 0.0f);
  EXPECT_FLOAT_EQ(m["rough"].ks.g, 0.04f);  // PBR dielectric default F0

  // Through rad-baker's glTF and back: the same materials, plus lightmap pages and files.
  AtlasOptions ao;
  ao.texel_size = 0.1;
  auto atlas = BuildAtlas(*s, ao);
  ASSERT_TRUE(atlas.ok()) << atlas.status();
  const std::string dir = Dir() + "/baked_materials";
  ASSERT_TRUE(WriteBakedGltf(*s, *atlas, {"page_000.exr"}, dir).ok());
  auto back = LoadScene(dir + "/scene.gltf");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->lightmap_page.size(), back->TriangleCount());
  ASSERT_EQ(back->lightmap_files.size(), 1u);
  EXPECT_EQ(back->lightmap_files[0], dir + "/lightmaps/page_000.exr");
  ASSERT_EQ(back->uv1.size(), 3 * back->TriangleCount());
  std::map<std::string, Material> b;
  for (const Material& x : back->materials) b[x.name] = x;
  for (const char* name : {"matte", "plastic", "chrome", "rough"}) {
    EXPECT_EQ(b[name].Specular(), m[name].Specular()) << name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(b[name].ks[k], m[name].ks[k], 1e-6f) << name;
      EXPECT_NEAR(b[name].kd[k], m[name].kd[k], 1e-6f) << name;
    }
    EXPECT_NEAR(b[name].metallic, m[name].metallic, 1e-6f) << name;
    EXPECT_NEAR(b[name].roughness, m[name].roughness, 1e-6f) << name;
  }
}

// The scene's cameras survive rad-baker's glTF (so an image stage can name one).
TEST(BakedScene, CamerasRoundTrip) {
  const std::string obj = Write("cam.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  auto s = LoadScene(obj);
  ASSERT_TRUE(s.ok()) << s.status();
  SceneCamera c;
  c.name = "tilted";
  c.position = dvec3(1, 2, 3);
  c.forward = glm::normalize(dvec3(-1, -1, -2));
  c.up = glm::normalize(glm::cross(glm::cross(c.forward, dvec3(0, 1, 0)), c.forward));
  c.vertical_fov_deg = 50;
  s->cameras = {c};
  AtlasOptions ao;
  ao.texel_size = 0.1;
  auto atlas = BuildAtlas(*s, ao);
  ASSERT_TRUE(atlas.ok());
  const std::string dir = Dir() + "/baked_cameras";
  ASSERT_TRUE(WriteBakedGltf(*s, *atlas, {"page_000.exr"}, dir).ok());
  auto back = LoadScene(dir + "/scene.gltf");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->cameras.size(), 1u);
  const SceneCamera& b = back->cameras[0];
  EXPECT_EQ(b.name, "tilted");
  EXPECT_NEAR(glm::distance(b.position, c.position), 0, 1e-12);
  EXPECT_NEAR(glm::distance(b.forward, c.forward), 0, 1e-12);
  EXPECT_NEAR(glm::distance(b.up, c.up), 0, 1e-12);
  EXPECT_NEAR(b.vertical_fov_deg, 50, 1e-9);
}

}  // namespace
}  // namespace rad
