// glTF 2.0 (.gltf with external or embedded buffers, .glb) through tinygltf: materials
// (metallic-roughness, KHR_materials_ior/specular/emissive_strength, KHR_texture_transform on
// the base colour), the node hierarchy with its transforms, perspective cameras
// (gltf_camera.h), triangle primitives, TEXCOORD_1 lightmap UVs and the lightmap pages of
// rad-baker's own output. Every element is validated; errors name it
// ("meshes[2].primitives[0].indices[7]").
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include <tiny_gltf.h>
#include <glm/gtc/matrix_transform.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/scene/gltf_alpha.h"
#include "core/scene/gltf_baked.h"
#include "core/scene/gltf_camera.h"
#include "core/scene/gltf_lights.h"
#include "core/scene/gltf_texture_transform.h"
#include "core/scene/loader_internal.h"

namespace rad::scene_internal {
namespace {

namespace fs = std::filesystem;

// Reads element `i` of an accessor as `n` floats (normalised integers are converted as glTF
// specifies). Bounds were checked by ValidateAccessor.
void ReadAccessor(const tinygltf::Model& model, const tinygltf::Accessor& acc, size_t i, int n,
                  float* out) {
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  const tinygltf::Buffer& buf = model.buffers[view.buffer];
  const int comp_size = tinygltf::GetComponentSizeInBytes(acc.componentType);
  const size_t stride = acc.ByteStride(view) > 0 ? acc.ByteStride(view) : comp_size * n;
  const unsigned char* p = buf.data.data() + view.byteOffset + acc.byteOffset + i * stride;
  for (int k = 0; k < n; ++k) {
    const unsigned char* q = p + k * comp_size;
    switch (acc.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        std::memcpy(&out[k], q, 4);
        break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        out[k] = *q / 255.0f;
        break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t v;
        std::memcpy(&v, q, 2);
        out[k] = v / 65535.0f;
        break;
      }
      default:
        out[k] = 0;
        break;
    }
  }
}

uint32_t ReadIndex(const tinygltf::Model& model, const tinygltf::Accessor& acc, size_t i) {
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  const tinygltf::Buffer& buf = model.buffers[view.buffer];
  const int comp_size = tinygltf::GetComponentSizeInBytes(acc.componentType);
  const size_t stride = acc.ByteStride(view) > 0 ? acc.ByteStride(view) : comp_size;
  const unsigned char* p = buf.data.data() + view.byteOffset + acc.byteOffset + i * stride;
  switch (acc.componentType) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return *p;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    default: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

absl::Status ValidateAccessor(const tinygltf::Model& model, int index, const std::string& where,
                              int want_type, bool allow_normalized) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    return absl::InvalidArgumentError(absl::StrCat(where, ": accessor ", index, " does not exist"));
  const tinygltf::Accessor& acc = model.accessors[index];
  const std::string w = absl::StrCat(where, " (accessor ", index, ")");
  if (acc.sparse.isSparse)
    return absl::InvalidArgumentError(absl::StrCat(w, ": sparse accessors are not supported"));
  if (want_type != -1 && acc.type != want_type)
    return absl::InvalidArgumentError(absl::StrCat(w, ": wrong element type"));
  const bool is_float = acc.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
  const bool is_index = want_type == TINYGLTF_TYPE_SCALAR;
  if (!is_float && !is_index &&
      !(allow_normalized && acc.normalized &&
        (acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
         acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)))
    return absl::InvalidArgumentError(absl::StrCat(w, ": unsupported component type"));
  if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(model.bufferViews.size()))
    return absl::InvalidArgumentError(absl::StrCat(w, ": no buffer view"));
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
    return absl::InvalidArgumentError(absl::StrCat(w, ": buffer view names no buffer"));
  const int comp = tinygltf::GetComponentSizeInBytes(acc.componentType);
  const int n = tinygltf::GetNumComponentsInType(acc.type);
  if (comp <= 0 || n <= 0) return absl::InvalidArgumentError(absl::StrCat(w, ": bad type"));
  const size_t stride = acc.ByteStride(view) > 0 ? acc.ByteStride(view) : comp * n;
  const size_t need =
      acc.count == 0 ? 0 : view.byteOffset + acc.byteOffset + (acc.count - 1) * stride + comp * n;
  if (need > model.buffers[view.buffer].data.size() ||
      acc.byteOffset + (acc.count == 0 ? 0 : (acc.count - 1) * stride + comp * n) > view.byteLength)
    return absl::InvalidArgumentError(absl::StrCat(w, ": reads past the end of its buffer"));
  return absl::OkStatus();
}

glm::dmat4 NodeTransform(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) {
    glm::dmat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = node.matrix[4 * c + r];
    return m;
  }
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (node.translation.size() == 3) {
    t[3] = glm::dvec4(node.translation[0], node.translation[1], node.translation[2], 1.0);
  }
  if (node.rotation.size() == 4) {
    const double x = node.rotation[0], y = node.rotation[1], z = node.rotation[2],
                 w = node.rotation[3];
    r = glm::dmat4(glm::dmat3(1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),
                              2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
                              2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)));
  }
  if (node.scale.size() == 3)
    s = glm::scale(glm::dmat4(1.0), glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
  return t * r * s;
}
// Triangles of a primitive's index list in its mode (list, strip, fan).
absl::Status TriangleIndices(int mode, const std::vector<uint32_t>& idx, const std::string& where,
                             std::vector<std::array<uint32_t, 3>>* tris) {
  if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t i = 2; i < idx.size(); ++i)
      tris->push_back(i % 2 ? std::array<uint32_t, 3>{idx[i - 1], idx[i - 2], idx[i]}
                            : std::array<uint32_t, 3>{idx[i - 2], idx[i - 1], idx[i]});
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
    for (size_t i = 2; i < idx.size(); ++i) tris->push_back({idx[0], idx[i - 1], idx[i]});
  } else {
    if (idx.size() % 3 != 0)
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": ", idx.size(), " indices is not a multiple of 3"));
    for (size_t i = 0; i + 2 < idx.size(); i += 3)
      tris->push_back({idx[i], idx[i + 1], idx[i + 2]});
  }
  return absl::OkStatus();
}

// A number from a material extension's object, or `fallback`.
float ExtensionNumber(const tinygltf::Material& gm, const char* extension, const char* key,
                      float fallback) {
  auto it = gm.extensions.find(extension);
  if (it == gm.extensions.end()) return fallback;
  const tinygltf::Value& v = it->second.Get(key);
  return v.IsNumber() ? static_cast<float>(v.GetNumberAsDouble()) : fallback;
}

// One glTF file read into a Scene. Lives for one LoadGltf call.
class GltfReader {
 public:
  GltfReader(const std::string& path, const SceneLimits& limits, Scene* scene)
      : path_(path), limits_(limits), scene_(scene) {}

  absl::Status Read() {
    if (auto st = ReadModel(); !st.ok()) return st;
    if (auto st = CheckImages(); !st.ok()) return st;
    if (auto st = ReadMaterials(); !st.ok()) return st;
    if (auto st = CheckLights(model_, path_); !st.ok()) return st;
    default_material_ = static_cast<uint32_t>(scene_->materials.size());
    std::vector<int> roots;
    if (model_.defaultScene >= 0 && model_.defaultScene < static_cast<int>(model_.scenes.size())) {
      roots = model_.scenes[model_.defaultScene].nodes;
    } else if (!model_.scenes.empty()) {
      roots = model_.scenes[0].nodes;
    } else {
      for (size_t i = 0; i < model_.nodes.size(); ++i) roots.push_back(static_cast<int>(i));
    }
    for (int r : roots)
      if (auto st = VisitNode(r, glm::dmat4(1.0), 0); !st.ok()) return st;
    return Finish();
  }

 private:
  // tinygltf decodes nothing itself: images go to DecodeTexture, and (confined) every external
  // file it opens must stay inside the scene's directory, names taken literally.
  absl::Status ReadModel();
  absl::Status CheckImages();
  // The scene texture of a glTF texture index (-1: none). `linear`: data textures
  // (metallic-roughness) undo the sRGB decoding of 8/16-bit images.
  absl::StatusOr<int> TextureFor(int texture_index, const std::string& where, bool linear = false);
  absl::Status ReadMaterials();
  absl::Status VisitNode(int node_index, const glm::dmat4& parent, int depth);
  absl::Status ReadPrimitive(const tinygltf::Primitive& prim, const std::string& where,
                             const glm::dmat4& world);
  // An optional vertex attribute with as many elements as POSITION (*out null when absent).
  absl::Status OptionalAttribute(const tinygltf::Primitive& prim, const std::string& where,
                                 const char* name, int type, size_t count,
                                 const tinygltf::Accessor** out);
  absl::Status ReadIndices(const tinygltf::Primitive& prim, const std::string& where,
                           size_t vertices, std::vector<uint32_t>* idx);
  // The default material, and lightmap UVs and pages only when every primitive has them.
  absl::Status Finish();

  struct ImageCtx {
    const SceneLimits* limits;
    const tinygltf::Model* model;  // as far as tinygltf has read it (buffers come first)
    std::vector<absl::StatusOr<Texture>> decoded;
    uint64_t texels = 0;  // decoded so far (SceneLimits::max_scene_texture_pixels)
  };
  struct FsCtx {
    std::string dir;
    std::string error;
  };

  const std::string& path_;
  const SceneLimits& limits_;
  std::vector<bool> mirror_;  // per material: double-sided, its triangles to be mirrored
  Scene* scene_;
  tinygltf::Model model_;
  ImageCtx images_{&limits_, &model_, {}};
  FsCtx fs_{fs::path(path_).parent_path().string(), ""};
  std::map<std::pair<int, bool>, int> texture_of_image_;
  std::vector<UvTransform> uv_transform_;  // per material: its base colour's, on TEXCOORD_0
  uint32_t default_material_ = 0;
  bool used_default_ = false;
  bool any_uv1_ = false, all_uv1_ = true;
  bool any_page_ = false, all_pages_ = true;
};

absl::Status GltfReader::ReadModel() {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(
      [](tinygltf::Image* image, const int index, std::string*, std::string*, int, int,
         const unsigned char* bytes, int size, void* user) {
        auto* c = static_cast<ImageCtx*>(user);
        if (c->decoded.size() <= static_cast<size_t>(index))
          c->decoded.resize(index + 1, absl::UnknownError("image not loaded"));
        // tinygltf hands over a bufferView's bytes without checking that the view lies inside
        // its buffer: check it here, before reading them.
        if (image->bufferView >= 0) {
          const auto& views = c->model->bufferViews;
          const bool inside =
              static_cast<size_t>(image->bufferView) < views.size() &&
              views[image->bufferView].buffer >= 0 &&
              static_cast<size_t>(views[image->bufferView].buffer) < c->model->buffers.size() &&
              views[image->bufferView].byteOffset + static_cast<uint64_t>(std::max(size, 0)) <=
                  c->model->buffers[views[image->bufferView].buffer].data.size();
          if (!inside || size < 0) {
            c->decoded[index] = absl::InvalidArgumentError(
                absl::StrCat("glTF images[", index, "]: bufferView ", image->bufferView,
                             " does not lie inside its buffer"));
            return true;
          }
        }
        std::vector<unsigned char> data(bytes, bytes + size);
        std::string name = image->uri.empty() ? absl::StrCat("images[", index, "]") : image->uri;
        std::string ext = image->mimeType == "image/jpeg" ? ".jpg" : ".png";
        if (!image->uri.empty() && image->uri.rfind("data:", 0) != 0)
          ext = fs::path(image->uri).extension().string();
        c->decoded[index] =
            DecodeTexture(absl::StrCat("glTF images[", index, "]"),
                          name + (image->uri.empty() ? ext : ""), &data, *c->limits, &c->texels);
        if (c->decoded[index].ok()) c->decoded[index]->path = name;
        return true;
      },
      &images_);
  if (limits_.confine_to_directory) {
    tinygltf::FsCallbacks cb;
    cb.FileExists = &tinygltf::FileExists;
    cb.ExpandFilePath = [](const std::string& p, void*) { return p; };
    cb.ReadWholeFile = [](std::vector<unsigned char>* out, std::string* err,
                          const std::string& file, void* user) {
      auto* c = static_cast<FsCtx*>(user);
      const fs::path rel = fs::path(file).lexically_relative(c->dir.empty() ? "." : c->dir);
      if (auto st = CheckConfined(c->dir, rel.string(), "glTF external file"); !st.ok()) {
        c->error = std::string(st.message());
        if (err) *err = c->error;
        return false;
      }
      return tinygltf::ReadWholeFile(out, err, file, nullptr);
    };
    cb.WriteWholeFile = &tinygltf::WriteWholeFile;
    cb.user_data = &fs_;
    loader.SetFsCallbacks(cb);
  }
  std::string err, warn;
  const bool binary = absl::AsciiStrToLower(fs::path(path_).extension().string()) == ".glb";
  bool ok = false;
  try {  // tinygltf indexes with .at() in places: a malformed file can throw
    ok = binary ? loader.LoadBinaryFromFile(&model_, &err, &warn, path_)
                : loader.LoadASCIIFromFile(&model_, &err, &warn, path_);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path_, ": malformed glTF (", e.what(), ")"));
  }
  if (!fs_.error.empty()) return absl::InvalidArgumentError(absl::StrCat(path_, ": ", fs_.error));
  if (!ok || !err.empty()) {
    if (absl::StrContains(err, "File not found") ||
        absl::StrContains(err, "Failed to load external"))
      return absl::NotFoundError(
          absl::StrCat(path_, ": ", absl::StripTrailingAsciiWhitespace(err)));
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": ", absl::StripTrailingAsciiWhitespace(err)));
  }
  if (!warn.empty()) scene_->warnings.push_back(absl::StrCat(path_, ": ", warn));
  return absl::OkStatus();
}

absl::Status GltfReader::CheckImages() {
  for (size_t i = 0; i < model_.images.size(); ++i) {
    if (i >= images_.decoded.size() || !images_.decoded[i].ok()) {
      const std::string why = i < images_.decoded.size()
                                  ? std::string(images_.decoded[i].status().message())
                                  : absl::StrCat("cannot read '", model_.images[i].uri, "'");
      return absl::NotFoundError(absl::StrCat(path_, ": images[", i, "]: ", why));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<int> GltfReader::TextureFor(int texture_index, const std::string& where,
                                           bool linear) {
  if (texture_index < 0) return -1;
  if (texture_index >= static_cast<int>(model_.textures.size()))
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": ", where, ": texture ", texture_index, " does not exist"));
  const int src = model_.textures[texture_index].source;
  if (src < 0 || src >= static_cast<int>(images_.decoded.size()))
    return absl::InvalidArgumentError(absl::StrCat(path_, ": ", where, ": texture has no image"));
  if (!images_.decoded[src].ok()) return images_.decoded[src].status();
  // One scene texture per glTF image, however many materials share it.
  auto [it, inserted] =
      texture_of_image_.emplace(std::pair(src, linear), static_cast<int>(scene_->textures.size()));
  if (inserted) {
    Texture t = *images_.decoded[src];
    if (linear && t.linear == false && t.from_srgb)
      for (vec3& c : t.texels)
        for (int k = 0; k < 3; ++k) c[k] = LinearToSrgb(c[k]);
    t.linear = linear;
    scene_->textures.push_back(std::move(t));
  }
  return it->second;
}

absl::Status GltfReader::ReadMaterials() {
  for (size_t i = 0; i < model_.materials.size(); ++i) {
    const tinygltf::Material& gm = model_.materials[i];
    const auto& pbr = gm.pbrMetallicRoughness;
    Material m;
    m.name = gm.name.empty() ? absl::StrCat("materials[", i, "]") : gm.name;
    m.kd = vec3(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
    m.metallic = std::clamp(static_cast<float>(pbr.metallicFactor), 0.0f, 1.0f);
    m.roughness = std::clamp(static_cast<float>(pbr.roughnessFactor), 0.0f, 1.0f);
    // Dielectric F0: 0.04 (ior 1.5), or from KHR_materials_ior / KHR_materials_specular.
    const float ior = ExtensionNumber(gm, "KHR_materials_ior", "ior", 1.5f);
    const float r = (ior - 1) / (ior + 1);
    vec3 spec_color(1.0f);
    const float spec_factor = ExtensionNumber(gm, "KHR_materials_specular", "specularFactor", 1.0f);
    if (auto it = gm.extensions.find("KHR_materials_specular"); it != gm.extensions.end()) {
      const tinygltf::Value& c = it->second.Get("specularColorFactor");
      if (c.IsArray() && c.ArrayLen() == 3)
        for (int k = 0; k < 3; ++k)
          if (c.Get(k).IsNumber()) spec_color[k] = static_cast<float>(c.Get(k).GetNumberAsDouble());
    }
    m.ks = glm::clamp(glm::min(vec3(r * r) * spec_color, vec3(1.0f)) * spec_factor, 0.0f, 1.0f);
    auto mr = TextureFor(pbr.metallicRoughnessTexture.index,
                         absl::StrCat("materials[", i, "].metallicRoughnessTexture"), true);
    if (!mr.ok()) return mr.status();
    m.mr_texture = *mr;
    const float strength =
        ExtensionNumber(gm, "KHR_materials_emissive_strength", "emissiveStrength", 1.0f);
    m.ke = strength * vec3(gm.emissiveFactor[0], gm.emissiveFactor[1], gm.emissiveFactor[2]);
    auto tex =
        TextureFor(pbr.baseColorTexture.index, absl::StrCat("materials[", i, "].baseColorTexture"));
    if (!tex.ok()) return tex.status();
    m.kd_texture = *tex;
    // The scene has one uv set: the base colour's transform (else the metallic-roughness
    // texture's) moves TEXCOORD_0 for every texture of the material (said when they differ).
    auto xf = ReadTextureTransform(
        pbr.baseColorTexture.extensions,
        absl::StrCat("materials[", i, "].pbrMetallicRoughness.baseColorTexture"));
    auto mr_xf = ReadTextureTransform(
        pbr.metallicRoughnessTexture.extensions,
        absl::StrCat("materials[", i, "].pbrMetallicRoughness.metallicRoughnessTexture"));
    for (const auto* st : {&xf, &mr_xf})
      if (!st->ok())
        return absl::InvalidArgumentError(absl::StrCat(path_, ": ", st->status().message()));
    if (m.kd_texture >= 0 && m.mr_texture >= 0 && mr_xf->m != xf->m)
      scene_->warnings.push_back(absl::StrCat(
          path_, ": materials[", i, "]: the metallic-roughness texture's KHR_texture_transform ",
          "differs from the base colour's, whose transform both use"));
    for (const auto& [info, t, name] :
         {std::tuple{&pbr.baseColorTexture, &*xf, "baseColorTexture"},
          std::tuple{&pbr.metallicRoughnessTexture, &*mr_xf, "metallicRoughnessTexture"}}) {
      const int tc = t->tex_coord >= 0 ? t->tex_coord : info->texCoord;
      if (info->index >= 0 && tc != 0)
        scene_->warnings.push_back(absl::StrCat(path_, ": materials[", i, "].", name,
                                                " uses TEXCOORD_", tc,
                                                "; textures are read with TEXCOORD_0"));
    }
    uv_transform_.push_back(m.kd_texture >= 0 ? *xf : m.mr_texture >= 0 ? *mr_xf : UvTransform());
    bool copies = false;
    ReadAlphaAndSides(gm, i, path_, &m, &copies, &scene_->warnings);
    // rad-baker's scene.gltf: an MTL map_d's mask as its own texture.
    if (m.Masked() && gm.extras.IsObject() && gm.extras.Has("rad_alpha_texture")) {
      const tinygltf::Value& v = gm.extras.Get("rad_alpha_texture");
      auto at = TextureFor(v.IsInt() ? v.GetNumberAsInt() : -2,
                           absl::StrCat("materials[", i, "].extras.rad_alpha_texture"), true);
      if (!at.ok()) return at.status();
      m.alpha_texture = *at;
    }
    mirror_.push_back(copies);
    scene_->materials.push_back(m);
  }
  return absl::OkStatus();
}

absl::Status GltfReader::VisitNode(int node_index, const glm::dmat4& parent, int depth) {
  if (node_index < 0 || node_index >= static_cast<int>(model_.nodes.size()) || depth > 64)
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": nodes[", node_index, "] is invalid or the hierarchy is cyclic"));
  const tinygltf::Node& node = model_.nodes[node_index];
  const glm::dmat4 world = parent * NodeTransform(node);
  if (node.camera >= 0) {
    auto cam = CameraOfNode(model_, node_index, world, path_, &scene_->warnings);
    if (!cam.ok()) return cam.status();
    if (cam->has_value()) scene_->cameras.push_back(**cam);
  }
  auto light = LightOfNode(model_, node_index, world, path_);
  if (!light.ok()) return light.status();
  if (light->has_value()) scene_->lights.push_back(**light);
  if (node.mesh >= 0) {
    if (node.mesh >= static_cast<int>(model_.meshes.size()))
      return absl::InvalidArgumentError(
          absl::StrCat(path_, ": nodes[", node_index, "].mesh does not exist"));
    const tinygltf::Mesh& mesh = model_.meshes[node.mesh];
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const std::string where =
          absl::StrCat(path_, ": meshes[", node.mesh, "].primitives[", p, "]");
      if (auto st = ReadPrimitive(mesh.primitives[p], where, world); !st.ok()) return st;
    }
  }
  for (int child : node.children)
    if (auto st = VisitNode(child, world, depth + 1); !st.ok()) return st;
  return absl::OkStatus();
}

absl::Status GltfReader::OptionalAttribute(const tinygltf::Primitive& prim,
                                           const std::string& where, const char* name, int type,
                                           size_t count, const tinygltf::Accessor** out) {
  *out = nullptr;
  auto it = prim.attributes.find(name);
  if (it == prim.attributes.end()) return absl::OkStatus();
  if (auto st = ValidateAccessor(model_, it->second, absl::StrCat(where, ".", name), type, true);
      !st.ok())
    return st;
  *out = &model_.accessors[it->second];
  if ((*out)->count != count)
    return absl::InvalidArgumentError(
        absl::StrCat(where, ".", name, ": count differs from POSITION"));
  return absl::OkStatus();
}

absl::Status GltfReader::ReadIndices(const tinygltf::Primitive& prim, const std::string& where,
                                     size_t vertices, std::vector<uint32_t>* idx) {
  if (prim.indices < 0) {
    idx->resize(vertices);
    for (size_t i = 0; i < vertices; ++i) (*idx)[i] = static_cast<uint32_t>(i);
    return absl::OkStatus();
  }
  if (auto st =
          ValidateAccessor(model_, prim.indices, where + ".indices", TINYGLTF_TYPE_SCALAR, false);
      !st.ok())
    return st;
  const tinygltf::Accessor& ia = model_.accessors[prim.indices];
  idx->resize(ia.count);
  for (size_t i = 0; i < ia.count; ++i) {
    (*idx)[i] = ReadIndex(model_, ia, i);
    if ((*idx)[i] >= vertices)
      return absl::InvalidArgumentError(absl::StrCat(where, ".indices[", i, "] = ", (*idx)[i],
                                                     " is out of range (", vertices, " vertices)"));
  }
  return absl::OkStatus();
}

absl::Status GltfReader::ReadPrimitive(const tinygltf::Primitive& prim, const std::string& where,
                                       const glm::dmat4& world) {
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      prim.mode != TINYGLTF_MODE_TRIANGLE_FAN && prim.mode != -1) {
    scene_->warnings.push_back(
        absl::StrCat(where, ": not triangles (mode ", prim.mode, "), skipped"));
    return absl::OkStatus();
  }
  auto pos_it = prim.attributes.find("POSITION");
  if (pos_it == prim.attributes.end())
    return absl::InvalidArgumentError(absl::StrCat(where, ": no POSITION"));
  if (auto st =
          ValidateAccessor(model_, pos_it->second, where + ".POSITION", TINYGLTF_TYPE_VEC3, false);
      !st.ok())
    return st;
  const tinygltf::Accessor& pos = model_.accessors[pos_it->second];
  const tinygltf::Accessor *nrm, *tc0, *tc1;
  for (auto [name, type, out] : {std::tuple{"NORMAL", TINYGLTF_TYPE_VEC3, &nrm},
                                 std::tuple{"TEXCOORD_0", TINYGLTF_TYPE_VEC2, &tc0},
                                 std::tuple{"TEXCOORD_1", TINYGLTF_TYPE_VEC2, &tc1}})
    if (auto st = OptionalAttribute(prim, where, name, type, pos.count, out); !st.ok()) return st;
  any_uv1_ |= tc1 != nullptr;
  all_uv1_ &= tc1 != nullptr;
  std::vector<uint32_t> idx;
  if (auto st = ReadIndices(prim, where, pos.count, &idx); !st.ok()) return st;
  std::vector<std::array<uint32_t, 3>> tris;
  if (auto st = TriangleIndices(prim.mode, idx, where, &tris); !st.ok()) return st;
  if (scene_->TriangleCount() + tris.size() > limits_.max_triangles)
    return absl::ResourceExhaustedError(
        absl::StrCat(where, ": more than ", limits_.max_triangles, " triangles"));
  const int mid = prim.material;
  if (mid >= static_cast<int>(model_.materials.size()))
    return absl::InvalidArgumentError(absl::StrCat(where, ".material ", mid, " does not exist"));
  if (mid < 0) used_default_ = true;
  // rad-baker's own output names each primitive's lightmap page.
  int page = -1;
  if (prim.extras.IsObject() && prim.extras.Has("lightmap_page") &&
      prim.extras.Get("lightmap_page").IsInt())
    page = prim.extras.Get("lightmap_page").GetNumberAsInt();
  any_page_ |= page >= 0;
  all_pages_ &= page >= 0;
  const UvTransform* xf =
      mid >= 0 && !uv_transform_[mid].Identity() ? &uv_transform_[mid] : nullptr;
  const glm::dmat3 normal_m = glm::transpose(glm::inverse(glm::dmat3(world)));
  const bool flip = glm::determinant(glm::dmat3(world)) < 0;
  for (auto tri : tris) {
    if (flip) std::swap(tri[1], tri[2]);
    scene_->lightmap_page.push_back(page < 0 ? 0u : static_cast<uint32_t>(page));
    for (uint32_t vi : tri) {
      float v[3];
      ReadAccessor(model_, pos, vi, 3, v);
      for (float c : v)
        if (!std::isfinite(c))
          return absl::InvalidArgumentError(
              absl::StrCat(where, ".POSITION[", vi, "] is not finite"));
      const glm::dvec4 wp = world * glm::dvec4(v[0], v[1], v[2], 1.0);
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(wp[k]) || std::fabs(wp[k]) > limits_.max_abs_coordinate)
          return absl::InvalidArgumentError(absl::StrCat(
              where, ".POSITION[", vi, "] = ", wp[k], " is beyond +-", limits_.max_abs_coordinate));
      scene_->positions.emplace_back(wp);
      vec3 n(0.0f);
      if (nrm) {
        float nv[3];
        ReadAccessor(model_, *nrm, vi, 3, nv);
        const glm::dvec3 wn = normal_m * glm::dvec3(nv[0], nv[1], nv[2]);
        if (glm::length(wn) > 0 && IsFinite(vec3(wn))) n = vec3(glm::normalize(wn));
      }
      scene_->normals.push_back(n);
      float uv[2] = {0, 0};
      if (tc0) ReadAccessor(model_, *tc0, vi, 2, uv);
      scene_->uv0.push_back(xf ? xf->Apply(vec2(uv[0], uv[1])) : vec2(uv[0], uv[1]));
      if (tc1) {
        ReadAccessor(model_, *tc1, vi, 2, uv);
        scene_->uv1.emplace_back(uv[0], uv[1]);
      } else {
        scene_->uv1.emplace_back(0.0f);
      }
    }
    scene_->material.push_back(mid < 0 ? default_material_ : static_cast<uint32_t>(mid));
  }
  return absl::OkStatus();
}

absl::Status GltfReader::Finish() {
  if (used_default_) {
    Material def;
    def.name = "default";
    scene_->materials.push_back(def);
  }
  if (!all_uv1_ || !any_uv1_) {
    if (any_uv1_)
      scene_->warnings.push_back(absl::StrCat(
          path_, ": TEXCOORD_1 is on some primitives only; building a new lightmap atlas"));
    scene_->uv1.clear();
  }
  MirrorTwoSided(mirror_, path_, scene_);  // drops file lightmap coordinates if it copies
  if (scene_->TriangleCount() > limits_.max_triangles)
    return absl::ResourceExhaustedError(
        absl::StrCat(path_, ": more than ", limits_.max_triangles,
                     " triangles with the double-sided materials' mirrored copies"));
  if (!any_page_ || !all_pages_ || scene_->uv1.empty()) {
    scene_->lightmap_page.clear();
    return absl::OkStatus();
  }
  return ReadBakedExtras(model_, path_, limits_, scene_);
}

}  // namespace

absl::Status LoadGltf(const std::string& path, const SceneLimits& limits, Scene* scene) {
  return GltfReader(path, limits, scene).Read();
}

}  // namespace rad::scene_internal
