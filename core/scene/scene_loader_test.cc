#include "core/scene/scene_loader.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "core/scene/image_io.h"
#include "core/util/file_util.h"

namespace rad {
namespace {

namespace fs = std::filesystem;

// Each test case its own directory: ctest runs the cases as parallel processes.
std::string Dir() {
  const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(::testing::TempDir()) / "rad_scene_loader_test" / t->name();
  fs::create_directories(d);
  return d.string();
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = (fs::path(Dir()) / name).string();
  EXPECT_TRUE(WriteFileBytes(path, text).ok()) << path;
  return path;
}

// A size x size 8-bit RGB PNG whose every value is 128 (sRGB 128/255 = 0.2158605 linear).
void WriteGreyPng(const std::string& name, int size) {
  const std::string png = (fs::path(Dir()) / name).string();
  std::vector<unsigned char> px(static_cast<size_t>(size) * size * 3, 128);
  auto out = OIIO::ImageOutput::create(png);
  ASSERT_TRUE(out && out->open(png, OIIO::ImageSpec(size, size, 3, OIIO::TypeDesc::UINT8)));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()) && out->close());
}

const char* kMtl = "newmtl white\nKd 0.5 0.5 0.5\nnewmtl light\nKd 0 0 0\nKe 10 10 10\n";

std::string Obj(const std::string& body) { return "mtllib ok.mtl\nusemtl white\n" + body; }

void ExpectError(const std::string& path, absl::StatusCode code,
                 const std::vector<std::string>& parts, const SceneLimits& limits = {}) {
  auto s = LoadScene(path, limits);
  ASSERT_FALSE(s.ok()) << path;
  EXPECT_EQ(s.status().code(), code) << s.status();
  for (const std::string& p : parts)
    EXPECT_NE(s.status().message().find(p), std::string::npos) << s.status() << " lacks " << p;
}

class SceneLoader : public ::testing::Test {
 protected:
  void SetUp() override { Write("ok.mtl", kMtl); }
};

TEST_F(SceneLoader, CornellBox) {
  auto s = LoadScene(std::string(RAD_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.obj");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->TriangleCount(), 32u);
  EXPECT_TRUE(s->HasEmitters());
  bool light = false;
  for (const Material& m : s->materials)
    if (m.name == "light") {
      light = true;
      EXPECT_EQ(m.ke, vec3(17, 12, 4));
      EXPECT_EQ(m.kd, vec3(0.0f));
    }
  EXPECT_TRUE(light);
  EXPECT_NEAR(s->bounds.hi.x, 556.0f, 1e-3f);
  EXPECT_NEAR(s->MaxAlbedo().r, 0.725f, 1e-6f);
  // The light faces down (-y), the floor up.
  for (size_t t = 0; t < s->TriangleCount(); ++t) {
    if (s->materials[s->material[t]].name == "light") {
      EXPECT_NEAR(s->GeometricNormal(t).y, -1.0f, 1e-6f);
    }
  }
}

TEST_F(SceneLoader, QuadsAreTriangulated) {
  auto s = LoadScene(Write(
      "quad.obj", Obj("v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.8 0\nv -0.5 1 0\nf 1 2 3 4 5\n")));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->TriangleCount(), 3u);
}

TEST_F(SceneLoader, BadObjInputsNameFileAndLine) {
  using C = absl::StatusCode;
  ExpectError(Write("nan.obj", Obj("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")), C::kInvalidArgument,
              {"nan.obj:4:", "not finite"});
  ExpectError(Write("inf.obj", Obj("v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n")), C::kInvalidArgument,
              {"inf.obj:4:", "not finite"});
  ExpectError(Write("ovf.obj", Obj("v 0 0 1e39\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")), C::kInvalidArgument,
              {"ovf.obj:3:"});
  ExpectError(Write("big.obj", Obj("v 0 0 1e20\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")), C::kInvalidArgument,
              {"big.obj:3:", "beyond"});
  ExpectError(Write("abc.obj", Obj("v 0 abc 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")), C::kInvalidArgument,
              {"abc.obj:3:", "not a number"});
  ExpectError(Write("idx.obj", Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")), C::kInvalidArgument,
              {"idx.obj:6:", "out of range"});
  ExpectError(Write("neg.obj", Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n")), C::kInvalidArgument,
              {"neg.obj:6:", "out of range"});
  ExpectError(Write("zero.obj", Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")), C::kInvalidArgument,
              {"zero.obj:6:"});
  ExpectError(Write("vt.obj", Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n")),
              C::kInvalidArgument, {"vt.obj:6:", "texture coordinate"});
  ExpectError(Write("noface.obj", Obj("v 0 0 0\n")), C::kInvalidArgument, {"no faces"});
  ExpectError(Write("degen.obj", Obj("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n")),
              C::kInvalidArgument, {"no usable triangles", "2 degenerate"});
  ExpectError(Write("nomtl.obj", "mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
              C::kNotFound, {"missing.mtl"});
  Write("tex.mtl", "newmtl t\nKd 1 1 1\nmap_Kd nothere.png\n");
  ExpectError(Write("notex.obj", "mtllib tex.mtl\nusemtl t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
              C::kNotFound, {"map_Kd", "nothere.png"});
  Write("bright.mtl", "newmtl b\nKd 1.5 0.5 0.5\n");
  ExpectError(
      Write("bright.obj", "mtllib bright.mtl\nusemtl b\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
      C::kInvalidArgument, {"'b'", "outside [0, 1]"});
  ExpectError(Write("scene.fbx", "x"), C::kInvalidArgument, {"unknown scene format"});
  ExpectError((fs::path(Dir()) / "absent.obj").string(), C::kNotFound, {"absent.obj"});
}

// The material library tinyobjloader opens is the name it parsed (one separator after
// `mtllib`, '\' escapes), so that is the name checked: the escaped and tab forms that a scan
// of the OBJ text would have read as other names are refused under confinement, and a
// library that is not a regular file (an endless read) is refused everywhere.
TEST_F(SceneLoader, MaterialLibrariesAreCheckedUnderTheNameTheParserOpens) {
  const fs::path outside = fs::path(Dir()).parent_path() / "secret_mtllib_test.mtl";
  ASSERT_TRUE(WriteFileBytes(outside.string(), kMtl).ok());
  const std::string tri = "usemtl white\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  SceneLimits confined;
  confined.confine_to_directory = true;
  const std::string escaped = Write("escaped.obj", "mtllib ..\\/secret_mtllib_test.mtl\n" + tri);
  ExpectError(escaped, absl::StatusCode::kInvalidArgument,
              {"escaped.obj: mtllib", "outside the scene's directory"}, confined);
  EXPECT_TRUE(LoadScene(escaped).ok()) << "unconfined (local tools): the same file loads";
  ExpectError(Write("tab.obj", "mtllib\t../secret_mtllib_test.mtl\n" + tri),
              absl::StatusCode::kInvalidArgument, {"outside the scene's directory"}, confined);
  ExpectError(Write("device.obj", "mtllib /dev/zero\n" + tri), absl::StatusCode::kInvalidArgument,
              {"'/dev/zero' is not a regular file"});
  ExpectError(
      Write("device2.obj", "mtllib ..\\/..\\/..\\/..\\/..\\/..\\/..\\/..\\/dev\\/zero\n" + tri),
      absl::StatusCode::kInvalidArgument, {"outside the scene's directory"}, confined);
  // Inside the directory, with an escaped space in the name, under confinement: loads.
  Write("my lib.mtl", kMtl);
  auto ok = LoadScene(Write("spaced.obj", "mtllib my\\ lib.mtl\n" + tri), confined);
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->materials[ok->material[0]].kd, vec3(0.5f));
}

TEST_F(SceneLoader, DegenerateTrianglesAreDroppedAndCounted) {
  auto s = LoadScene(Write("somedegen.obj",
                           Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 3 3 3\n")));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->TriangleCount(), 1u);
  EXPECT_EQ(s->degenerate_dropped, 2);
  ASSERT_FALSE(s->warnings.empty());
  EXPECT_NE(s->warnings.back().find("dropped 2 degenerate"), std::string::npos);
}

TEST_F(SceneLoader, ResourceLimits) {
  const std::string path =
      Write("limits.obj", Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"));
  SceneLimits bytes;
  bytes.max_file_bytes = 10;
  ExpectError(path, absl::StatusCode::kResourceExhausted, {"bytes"}, bytes);
  SceneLimits tris;
  tris.max_triangles = 1;
  ExpectError(path, absl::StatusCode::kResourceExhausted, {"triangles"}, tris);
}

// MTL map_d: a mask at 0.5 from the image's first channel as stored (a grey 8-bit value of 128
// is 0.502: opaque; 100 is 0.39: a hole); a uniform d < 1 is warned about (drawn opaque).
TEST_F(SceneLoader, ObjMapDIsAnAlphaMask) {
  for (const auto& [name, value] : {std::pair{"opaque.png", 128}, std::pair{"hole.png", 100}}) {
    const std::string png = (fs::path(Dir()) / name).string();
    std::vector<unsigned char> px(4, static_cast<unsigned char>(value));
    auto out = OIIO::ImageOutput::create(png);
    ASSERT_TRUE(out && out->open(png, OIIO::ImageSpec(2, 2, 1, OIIO::TypeDesc::UINT8)));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()) && out->close());
  }
  Write("alpha.mtl",
        "newmtl leaf\nKd 0.2 0.6 0.2\nmap_d opaque.png\nnewmtl gap\nKd 0.2 0.6 0.2\nmap_d "
        "hole.png\nnewmtl glass\nKd 1 1 1\nd 0.3\n");
  auto s = LoadScene(Write("alpha.obj",
                           "mtllib alpha.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                           "usemtl leaf\nf 1/1 2/2 3/3\nusemtl gap\nf 1/1 3/3 2/2\n"
                           "usemtl glass\nf 1/1 2/2 3/3\n"));
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->warnings.size(), 1u);
  EXPECT_NE(s->warnings[0].find("material 'glass': d < 1"), std::string::npos) << s->warnings[0];
  EXPECT_TRUE(s->materials[s->material[0]].Masked());
  EXPECT_FALSE(s->IsHole(0, 0.3f, 0.3f));
  EXPECT_TRUE(s->IsHole(1, 0.3f, 0.3f));
  EXPECT_FALSE(s->IsHole(2, 0.3f, 0.3f));  // glass: opaque
}

TEST_F(SceneLoader, TexturesAreDecodedFromSrgb) {
  WriteGreyPng("grey.png", 4);
  Write("grey.mtl", "newmtl g\nKd 1 1 1\nmap_Kd grey.png\n");
  auto s = LoadScene(Write("grey.obj",
                           "mtllib grey.mtl\nusemtl g\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 "
                           "0\nvt 0 1\nf 1/1 2/2 3/3\n"));
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->textures.size(), 1u);
  // sRGB 128/255 = 0.2158605 linear.
  EXPECT_NEAR(s->Albedo(0, 0.3f, 0.3f).g, 0.2158605f, 1e-5f);
}

std::string Base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(k[(v >> s) & 63]);
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    out += {k[(v >> 18) & 63], k[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += {k[(v >> 18) & 63], k[(v >> 12) & 63], k[(v >> 6) & 63], '='};
  }
  return out;
}

// One triangle; positions then uint16 indices in one embedded buffer.
std::string Gltf(const float pos[9], const uint16_t idx[3], const std::string& extra_node = "") {
  std::string bin(reinterpret_cast<const char*>(pos), 36);
  bin.append(reinterpret_cast<const char*>(idx), 6);
  bin.append(2, '\0');
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"mesh": 0 )" +
         extra_node + R"(}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
    "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 0.125, 1]},
                   "emissiveFactor": [1, 0.5, 0],
                   "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 40}}}],
    "extensionsUsed": ["KHR_materials_emissive_strength"],
    "buffers": [{"byteLength": 44, "uri": "data:application/octet-stream;base64,)" +
         Base64(bin) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]},
                  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]})";
}

// Replaces the first `from` in *doc (which must hold it) by `to`.
void Edit(std::string* doc, const std::string& from, const std::string& to) {
  const size_t at = doc->find(from);
  ASSERT_NE(at, std::string::npos) << from;
  doc->replace(at, from.size(), to);
}

TEST_F(SceneLoader, GltfTransformsMaterialsAndEmissiveStrength) {
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  auto s = LoadScene(
      Write("tri.gltf", Gltf(pos, idx, R"(, "translation": [10, 0, 0], "scale": [2, 2, 2])")));
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->TriangleCount(), 1u);
  EXPECT_EQ(s->positions[1], vec3(12, 0, 0));
  const Material& m = s->materials[s->material[0]];
  EXPECT_EQ(m.kd, vec3(0.5f, 0.25f, 0.125f));
  EXPECT_EQ(m.ke, vec3(40, 20, 0));
  EXPECT_NEAR(s->GeometricNormal(0).z, 1.0f, 1e-6f);
  // A mirroring transform keeps the front face: winding is flipped back.
  auto mirrored = LoadScene(Write("mirror.gltf", Gltf(pos, idx, R"(, "scale": [-1, 1, 1])")));
  ASSERT_TRUE(mirrored.ok());
  EXPECT_NEAR(mirrored->GeometricNormal(0).z, 1.0f, 1e-6f);
}

TEST_F(SceneLoader, GltfBaseColorTextureIsDecodedOnce) {
  WriteGreyPng("tex.png", 2);
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  std::string doc = Gltf(pos, idx);
  const std::string mat = R"("materials": [)";
  doc.replace(doc.find(mat), mat.size(),
              R"("images": [{"uri": "tex.png"}], "textures": [{"source": 0}],
                 "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},)");
  auto s = LoadScene(Write("textured.gltf", doc));
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->textures.size(), 1u);
  EXPECT_EQ(s->materials[s->material[0]].kd_texture, 0);
  EXPECT_NEAR(s->Albedo(0, 0.2f, 0.2f).r, 0.2158605f, 1e-5f);  // sRGB 128 -> linear
  // A missing image file is an error naming it.
  std::string missing = doc;
  missing.replace(missing.find("tex.png"), 7, "gone.png");
  ExpectError(Write("missingtex.gltf", missing), absl::StatusCode::kNotFound, {"gone.png"});
}

// A textured triangle with TEXCOORD_0 (0,0) (1,0) (1,1); `tex_info` is the baseColorTexture
// object's text.
std::string TexturedGltf(const std::string& tex_info) {
  const float pos[9] = {0, 0, 0, 1, 0, 0, 1, 1, 0}, uv[6] = {0, 0, 1, 0, 1, 1};
  const uint16_t idx[4] = {0, 1, 2, 0};
  std::string bin(reinterpret_cast<const char*>(pos), 36);
  bin.append(reinterpret_cast<const char*>(uv), 24);
  bin.append(reinterpret_cast<const char*>(idx), 8);
  return R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
    "images": [{"uri": "tex.png"}], "textures": [{"source": 0}],
    "materials": [{"pbrMetallicRoughness": {"baseColorTexture": )" +
         tex_info + R"(}}],
    "buffers": [{"byteLength": 68, "uri": "data:application/octet-stream;base64,)" +
         Base64(bin) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 24},
                    {"buffer": 0, "byteOffset": 60, "byteLength": 6}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]},
                  {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
                  {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}]})";
}

// KHR_texture_transform against the two examples of the extension's specification: "only the
// lower left quadrant of the source image, rotated clockwise 90 degrees" (offset [0, 1],
// rotation pi/2, scale [0.5, 0.5]) and "inverts the T axis" (offset [0, 1], scale [1, -1]).
TEST_F(SceneLoader, GltfTextureTransformMatchesTheExtensionsExamples) {
  WriteGreyPng("tex.png", 2);
  auto plain = LoadScene(Write("plain_uv.gltf", TexturedGltf(R"({"index": 0})")));
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->uv0[2], vec2(1, 1));
  auto quad = LoadScene(Write("quadrant.gltf", TexturedGltf(R"({"index": 0, "extensions":
      {"KHR_texture_transform": {"offset": [0, 1], "rotation": 1.57079632679, "scale": [0.5, 0.5]}}})")));
  ASSERT_TRUE(quad.ok()) << quad.status();
  // uv (0,0) (1,0) (1,1) land at the quadrant's corners (0,1) (0,0.5) (0.5,0.5) (v down):
  // u in [0, 0.5], v in [0.5, 1] is the lower left quarter.
  const vec2 want[3] = {{0, 1}, {0, 0.5f}, {0.5f, 0.5f}};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(quad->uv0[k].x, want[k].x, 1e-6f) << k;
    EXPECT_NEAR(quad->uv0[k].y, want[k].y, 1e-6f) << k;
  }
  auto flip = LoadScene(Write("flip.gltf", TexturedGltf(R"({"index": 0, "extensions":
      {"KHR_texture_transform": {"offset": [0, 1], "scale": [1, -1]}}})")));
  ASSERT_TRUE(flip.ok()) << flip.status();
  EXPECT_EQ(flip->uv0[1], vec2(1, 1));  // (1, 0) -> (1, 1 - 0)
  EXPECT_EQ(flip->uv0[2], vec2(1, 0));
  // Bad fields name themselves; another uv set is a warning (textures use TEXCOORD_0).
  ExpectError(Write("badrot.gltf", TexturedGltf(R"({"index": 0, "extensions":
                  {"KHR_texture_transform": {"rotation": "a quarter"}}})")),
              absl::StatusCode::kInvalidArgument,
              {"materials[0].pbrMetallicRoughness.baseColorTexture.extensions."
               "KHR_texture_transform.rotation: must be a finite number"});
  ExpectError(Write("badscale.gltf", TexturedGltf(R"({"index": 0, "extensions":
                  {"KHR_texture_transform": {"scale": [1]}}})")),
              absl::StatusCode::kInvalidArgument,
              {"KHR_texture_transform.scale: must be 2 numbers"});
  auto tc1 = LoadScene(Write("tc1.gltf", TexturedGltf(R"({"index": 0, "extensions":
      {"KHR_texture_transform": {"texCoord": 1}}})")));
  ASSERT_TRUE(tc1.ok()) << tc1.status();
  ASSERT_EQ(tc1->warnings.size(), 1u);
  EXPECT_NE(tc1->warnings[0].find("baseColorTexture uses TEXCOORD_1"), std::string::npos)
      << tc1->warnings[0];
}

// glTF cameras: a node's origin is the eye, its -Z the view, +Y up (glTF's convention); the
// node's transform (with its parents') places it; yfov is radians.
TEST_F(SceneLoader, GltfCamerasComeFromTheirNodes) {
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  std::string doc = Gltf(pos, idx);
  Edit(&doc, R"("scenes": [{"nodes": [0]}],)", R"("scenes": [{"nodes": [0, 1, 2, 4]}],
      "cameras": [{"name": "front", "type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}},
                  {"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.1}},
                  {"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0, "zfar": 1}}],)");
  // Node 1: camera 0 at (0, 1, 5), looking down -z. Node 2 (named "rig", translated by x = 10)
  // holds node 3: camera 1 turned 90 degrees about +y (so it looks along -x). Node 4: ortho.
  Edit(&doc, R"("nodes": [{"mesh": 0 }],)",
       R"("nodes": [{"mesh": 0 }, {"camera": 0, "translation": [0, 1, 5]},
      {"name": "rig", "translation": [10, 0, 0], "children": [3]},
      {"name": "side", "camera": 1, "rotation": [0, 0.70710678118654752, 0, 0.70710678118654752]},
      {"camera": 2}],)");
  auto s = LoadScene(Write("cameras.gltf", doc));
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->cameras.size(), 2u);
  const SceneCamera& a = s->cameras[0];
  EXPECT_EQ(a.name, "front");
  EXPECT_EQ(a.position, dvec3(0, 1, 5));
  EXPECT_NEAR(glm::distance(a.forward, dvec3(0, 0, -1)), 0, 1e-12);
  EXPECT_NEAR(glm::distance(a.up, dvec3(0, 1, 0)), 0, 1e-12);
  EXPECT_NEAR(a.vertical_fov_deg, 0.5 * 180 / kPi, 1e-9);
  const SceneCamera& b = s->cameras[1];
  EXPECT_EQ(b.name, "side");  // no camera name: the node's
  EXPECT_NEAR(glm::distance(b.position, dvec3(10, 0, 0)), 0, 1e-12);
  EXPECT_NEAR(glm::distance(b.forward, dvec3(-1, 0, 0)), 0, 1e-12);
  EXPECT_NEAR(b.vertical_fov_deg, 180 / kPi, 1e-9);
  ASSERT_EQ(s->warnings.size(), 1u);
  EXPECT_NE(s->warnings[0].find("cameras[2] is orthographic"), std::string::npos) << s->warnings[0];
  // A yfov outside (0, pi) and a missing camera are errors naming the element.
  std::string bad = doc;
  bad.replace(bad.find(R"("yfov": 1.0)"), 11, R"("yfov": 4.0)");
  ExpectError(Write("badfov.gltf", bad), absl::StatusCode::kInvalidArgument,
              {"cameras[1].perspective.yfov = 4: must be in (0, pi)"});
  std::string missing = doc;
  missing.replace(missing.find(R"({"camera": 2})"), 13, R"({"camera": 7})");
  ExpectError(Write("nocam.gltf", missing), absl::StatusCode::kInvalidArgument,
              {"nodes[4].camera 7 does not exist"});
}

// alphaMode and doubleSided: MASK keeps its cutoff and the base colour texture as the mask,
// BLEND is MASK at 0.5 with a warning, a double-sided material's triangles are mirrored.
TEST_F(SceneLoader, GltfAlphaModesAndDoubleSided) {
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  std::string doc = Gltf(pos, idx);
  Edit(&doc, R"("emissiveFactor": [1, 0.5, 0],)",
       R"("name": "leaves", "alphaMode": "MASK", "alphaCutoff": 0.3, "doubleSided": true,
          "emissiveFactor": [1, 0.5, 0],)");
  auto s = LoadScene(Write("masked.gltf", doc));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->warnings.empty()) << s->warnings[0];
  ASSERT_EQ(s->TriangleCount(), 2u);  // the triangle and its mirrored copy
  const Material& m = s->materials[s->material[0]];
  EXPECT_FLOAT_EQ(m.alpha_cutoff, 0.3f);
  EXPECT_FLOAT_EQ(m.alpha_factor, 1.0f);
  EXPECT_TRUE(m.double_sided);
  EXPECT_EQ(s->material[1], s->material[0]);
  EXPECT_NEAR(s->GeometricNormal(0).z, 1.0f, 1e-6f);
  EXPECT_NEAR(s->GeometricNormal(1).z, -1.0f, 1e-6f);
  EXPECT_EQ(s->positions[4], s->positions[2]);  // corners 1 and 2 swapped
  // The back of either copy is not a surface; the front of both is.
  EXPECT_FALSE(s->SeenAt(0, 0.2f, 0.2f, false));
  EXPECT_TRUE(s->SeenAt(1, 0.2f, 0.2f, true));
  // Untextured: alpha is the factor's; under the cutoff every point is a hole.
  std::string faint = doc;
  Edit(&faint, R"("baseColorFactor": [0.5, 0.25, 0.125, 1])",
       R"("baseColorFactor": [0.5, 0.25, 0.125, 0.2])");
  auto f = LoadScene(Write("faint.gltf", faint));
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_TRUE(f->IsHole(0, 0.2f, 0.2f));
  std::string blend = doc;
  Edit(&blend, R"("alphaMode": "MASK", "alphaCutoff": 0.3, "doubleSided": true,)",
       R"("alphaMode": "BLEND",)");
  auto b = LoadScene(Write("blend.gltf", blend));
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->TriangleCount(), 1u);
  EXPECT_FLOAT_EQ(b->materials[b->material[0]].alpha_cutoff, 0.5f);
  ASSERT_EQ(b->warnings.size(), 1u);
  EXPECT_NE(b->warnings[0].find("alphaMode BLEND is read as MASK at 0.5"), std::string::npos)
      << b->warnings[0];
  auto plain = LoadScene(Write("plain_warn.gltf", Gltf(pos, idx)));
  ASSERT_TRUE(plain.ok());
  EXPECT_TRUE(plain->warnings.empty());
  EXPECT_FALSE(plain->HasMasksOrTwoSides());
}

// KHR_lights_punctual: the file's lights placed by the nodes that reference them (origin,
// -Z; the node's scale does not matter), the extension's defaults, and bad values as errors
// naming the element.
TEST_F(SceneLoader, GltfPunctualLightsComeFromTheirNodes) {
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  std::string doc = Gltf(pos, idx);
  Edit(&doc, R"("extensionsUsed": ["KHR_materials_emissive_strength"],)",
       R"("extensionsUsed": ["KHR_materials_emissive_strength", "KHR_lights_punctual"],
      "extensions": {"KHR_lights_punctual": {"lights": [
          {"name": "bulb", "type": "point", "intensity": 100, "color": [1, 0.5, 0.25], "range": 7},
          {"type": "spot", "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
          {"type": "directional", "intensity": 3}]}},)");
  Edit(&doc, R"("scenes": [{"nodes": [0]}],)", R"("scenes": [{"nodes": [0, 1, 2]}],)");
  // Node 1: the point light at (1, 2, 3), scaled (no effect). Node 2, translated by x = 10 and
  // turned 90 degrees about +x, holds node 3 (the spot) and node 4 (the sun).
  Edit(&doc, R"("nodes": [{"mesh": 0 }],)",
       R"("nodes": [{"mesh": 0 },
      {"translation": [1, 2, 3], "scale": [5, 5, 5], "extensions": {"KHR_lights_punctual": {"light": 0}}},
      {"translation": [10, 0, 0], "rotation": [0.70710678118654752, 0, 0, 0.70710678118654752],
       "children": [3, 4]},
      {"extensions": {"KHR_lights_punctual": {"light": 1}}},
      {"extensions": {"KHR_lights_punctual": {"light": 2}}}],)");
  auto s = LoadScene(Write("lights.gltf", doc));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->warnings.empty()) << s->warnings[0];
  ASSERT_EQ(s->lights.size(), 3u);
  const PunctualLight& point = s->lights[0];
  EXPECT_EQ(point.type, PunctualLight::Type::kPoint);
  EXPECT_EQ(point.name, "bulb");
  EXPECT_EQ(point.position, dvec3(1, 2, 3));
  EXPECT_EQ(point.color, vec3(1, 0.5f, 0.25f));
  EXPECT_EQ(point.intensity, 100);
  EXPECT_EQ(point.range, 7);
  const PunctualLight& spot = s->lights[1];
  EXPECT_EQ(spot.type, PunctualLight::Type::kSpot);
  EXPECT_EQ(spot.name, "lights[1]");
  EXPECT_NEAR(glm::distance(spot.position, dvec3(10, 0, 0)), 0, 1e-12);
  // A quarter turn about +x takes -Z to +y.
  EXPECT_NEAR(glm::distance(spot.direction, dvec3(0, 1, 0)), 0, 1e-12);
  EXPECT_EQ(spot.intensity, 1);  // the extension's default
  EXPECT_EQ(spot.color, vec3(1));
  EXPECT_EQ(spot.inner_cone, 0.2);
  EXPECT_EQ(spot.outer_cone, 0.5);
  EXPECT_EQ(s->lights[2].type, PunctualLight::Type::kDirectional);
  EXPECT_EQ(s->lights[2].intensity, 3);
  EXPECT_TRUE(s->HasLightSources());

  struct Bad {
    const char* from;
    const char* to;
    const char* message;
  };
  const Bad bad[] = {
      {R"("intensity": 100)", R"("intensity": -1)",
       "extensions.KHR_lights_punctual.lights[0].intensity = -1: must be a finite number >= 0"},
      {R"("intensity": 100)", R"("intensity": 1e999)",
       ""},  // not a JSON number tinygltf reads: the parse fails, whatever the message
      {R"("innerConeAngle": 0.2)", R"("innerConeAngle": 0.6)",
       "lights[1].spot.innerConeAngle = 0.6: must be in [0, outerConeAngle = 0.5)"},
      {R"("outerConeAngle": 0.5)", R"("outerConeAngle": 2)",
       "lights[1].spot.outerConeAngle = 2: must be in (0, pi/2]"},
      {R"("color": [1, 0.5, 0.25])", R"("color": [1, -0.5, 0.25])",
       "lights[0].color: must be 3 finite numbers >= 0"},
      {R"("range": 7)", R"("range": -7)", "lights[0].range = -7: must be a finite number > 0"},
      {R"("type": "directional")", R"("type": "area")", R"(lights[2].type "area")"},
      {R"({"light": 2})", R"({"light": 3})",
       "nodes[4].extensions.KHR_lights_punctual.light: not the index of one of the file's 3"},
  };
  for (const Bad& b : bad) {
    std::string edited = doc;
    Edit(&edited, b.from, b.to);
    auto r = LoadScene(Write("bad_light.gltf", edited));
    ASSERT_FALSE(r.ok()) << b.to;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
    EXPECT_NE(r.status().message().find(b.message), std::string::npos) << r.status();
  }
}

// The sky's map: read next to the scene (float EXR, linear), missing or corrupt files are
// errors naming environment.map, and a scene from a client cannot name one outside its
// directory.
TEST_F(SceneLoader, EnvironmentMapLoadsNextToTheScene) {
  auto scene = LoadScene(Write("tri.obj", Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")));
  ASSERT_TRUE(scene.ok()) << scene.status();
  const std::string exr = (fs::path(Dir()) / "sky.exr").string();
  RgbImage img{4, 2, std::vector<vec3>(8, vec3(0.25f, 0.5f, 2.0f))};
  img.pixels[0] = vec3(8.0f);
  ASSERT_TRUE(WriteExr(exr, img).ok());
  EnvironmentSettings e;
  e.kind = EnvironmentSettings::Kind::kMap;
  e.map = "sky.exr";
  e.scale = 3;
  ASSERT_TRUE(LoadEnvironment(e, {}, &*scene).ok());
  ASSERT_TRUE(scene->environment.map);
  EXPECT_EQ(scene->environment.map->width, 4);
  EXPECT_EQ(scene->environment.map->texels[0], vec3(8.0f));  // float: not sRGB-decoded
  EXPECT_EQ(scene->environment.Factor(), vec3(3.0f));
  EXPECT_TRUE(scene->HasLightSources());
  // Straight down reads the bottom row (no blending with the top row's 8).
  EXPECT_EQ(scene->environment.Basis(vec3(0, -1, 0)), vec3(0.25f, 0.5f, 2.0f));

  e.map = "missing.exr";
  auto missing = LoadEnvironment(e, {}, &*scene);
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound) << missing;
  EXPECT_NE(missing.message().find("environment.map 'missing.exr'"), std::string::npos) << missing;
  Write("corrupt.exr", "v\x2f\x31\x01 this is not an image");
  e.map = "corrupt.exr";
  auto corrupt = LoadEnvironment(e, {}, &*scene);
  EXPECT_FALSE(corrupt.ok());
  EXPECT_NE(corrupt.message().find("environment.map 'corrupt.exr'"), std::string::npos) << corrupt;
  SceneLimits confined;
  confined.confine_to_directory = true;
  e.map = "../sky.exr";
  auto outside = LoadEnvironment(e, confined, &*scene);
  EXPECT_EQ(outside.code(), absl::StatusCode::kInvalidArgument) << outside;
  EnvironmentSettings uniform;
  uniform.kind = EnvironmentSettings::Kind::kUniform;
  uniform.radiance = vec3(0, 0, 0);
  ASSERT_TRUE(LoadEnvironment(uniform, {}, &*scene).ok());
  EXPECT_FALSE(scene->environment.Active());  // a black sky sends nothing
}

// metallicRoughnessTexture is data: the same 8-bit image read as colour is sRGB-decoded, read
// as metallic-roughness it is not. KHR_materials_specular scales the dielectric F0.
TEST_F(SceneLoader, GltfMetallicRoughnessTextureAndSpecular) {
  WriteGreyPng("mr.png", 2);
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  std::string doc = Gltf(pos, idx);
  const std::string mat = R"("materials": [)";
  doc.replace(doc.find(mat), mat.size(),
              R"("images": [{"uri": "mr.png"}], "textures": [{"source": 0}],
                 "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                    "metallicRoughnessTexture": {"index": 0}, "metallicFactor": 1,
                    "roughnessFactor": 0.5},
                  "extensions": {"KHR_materials_specular": {"specularFactor": 0.5}}},)");
  auto s = LoadScene(Write("mr.gltf", doc));
  ASSERT_TRUE(s.ok()) << s.status();
  const Material& m = s->materials[s->material[0]];
  ASSERT_GE(m.kd_texture, 0);
  ASSERT_GE(m.mr_texture, 0);
  EXPECT_NE(m.kd_texture, m.mr_texture);
  EXPECT_NEAR(s->textures[m.kd_texture].texels[0].g, 0.2158605f, 1e-5f);       // colour: decoded
  EXPECT_NEAR(s->textures[m.mr_texture].texels[0].g, 128.0f / 255.0f, 1e-4f);  // data: raw
  EXPECT_TRUE(s->textures[m.mr_texture].linear);
  EXPECT_FLOAT_EQ(m.metallic, 1.0f);
  EXPECT_FLOAT_EQ(m.roughness, 0.5f);
  EXPECT_NEAR(m.ks.r, 0.02f, 1e-6f);  // 0.04 (ior 1.5) x specularFactor 0.5
  // Without extensions a glTF dielectric has F0 = 0.04.
  auto plain = LoadScene(Write("plain.gltf", Gltf(pos, idx)));
  ASSERT_TRUE(plain.ok());
  EXPECT_NEAR(plain->materials[0].ks.g, 0.04f, 1e-6f);
}

TEST_F(SceneLoader, BadGltfInputsNameTheElement) {
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t bad_idx[3] = {0, 1, 7};
  ExpectError(Write("badidx.gltf", Gltf(pos, bad_idx)), absl::StatusCode::kInvalidArgument,
              {"meshes[0].primitives[0].indices[2] = 7", "out of range"});
  const float nan_pos[9] = {0, 0, 0, std::nanf(""), 0, 0, 0, 1, 0};
  const uint16_t idx[3] = {0, 1, 2};
  ExpectError(Write("nan.gltf", Gltf(nan_pos, idx)), absl::StatusCode::kInvalidArgument,
              {"POSITION[1]", "not finite"});
  ExpectError(Write("garbage.gltf", "{ this is not json"), absl::StatusCode::kInvalidArgument,
              {"garbage.gltf"});
}

// "4/ 5": the prescan reads a vertex 4 and a vertex 5, tinyobjloader vertex 4 with texture
// coordinate 5 of none (found by fuzz_obj: read out of bounds). Checked as tinyobjloader
// read it.
TEST_F(SceneLoader, IndicesAreCheckedAsTinyobjloaderReadsThem) {
  ExpectError(
      Write("slash.obj", Obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 2 0\nf 1 2 3 4/ 5\n")),
      absl::StatusCode::kInvalidArgument, {"slash.obj", "index out of range", "vt 5"});
}

// A GLB whose image's bufferView reaches past the end of its buffer (found by fuzz_gltf:
// tinygltf passes the view's bytes on unchecked, and copying them read past the buffer).
TEST_F(SceneLoader, GlbImageViewOutsideItsBufferIsAnError) {
  auto bytes =
      ReadFileBytes(std::string(RAD_SOURCE_DIR) + "/fuzz/corpus/fuzz_gltf/regress-bufferview");
  ASSERT_TRUE(bytes.ok());
  auto s = LoadScene(Write("view.glb", *bytes));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("bufferView 3 does not lie inside its buffer"),
            std::string::npos)
      << s.status();
}

}  // namespace
}  // namespace rad
