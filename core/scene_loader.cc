#include "core/scene_loader.h"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <tiny_gltf.h>
#include <tiny_obj_loader.h>
#include <glm/gtc/matrix_transform.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/check.h"

namespace rad {
namespace {

namespace fs = std::filesystem;

absl::Status CheckFileSize(const std::string& path, const SceneLimits& limits) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  const uint64_t size = fs::file_size(path, ec);
  if (ec) return absl::NotFoundError(absl::StrCat(path, ": ", ec.message()));
  if (size > limits.max_file_bytes)
    return absl::ResourceExhaustedError(absl::StrCat(
        path, ": ", size, " bytes is over the limit of ", limits.max_file_bytes, " bytes"));
  return absl::OkStatus();
}

float SrgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// Decodes an image with OpenImageIO, from a file or from memory (glTF buffers). 8- and 16-bit
// integer images are sRGB-encoded (as glTF and MTL colour textures are); float images linear.
absl::StatusOr<Texture> DecodeTexture(const std::string& name, const std::string& path,
                                      const std::vector<unsigned char>* bytes,
                                      const SceneLimits& limits) {
  std::unique_ptr<OIIO::ImageInput> in;
  OIIO::Filesystem::IOMemReader mem(bytes ? bytes->data() : nullptr, bytes ? bytes->size() : 0);
  if (bytes) {
    std::string ext = fs::path(path).extension().string();
    if (ext.empty()) ext = ".png";
    in = OIIO::ImageInput::open(std::string("memory") + ext, nullptr, &mem);
  } else {
    if (auto st = CheckFileSize(path, limits); !st.ok())
      return absl::NotFoundError(absl::StrCat("texture ", name, ": ", st.message()));
    in = OIIO::ImageInput::open(path);
  }
  if (!in)
    return absl::InvalidArgumentError(
        absl::StrCat("texture ", name, " (", path, "): cannot read: ", OIIO::geterror()));
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 ||
      static_cast<uint64_t>(spec.width) * spec.height > limits.max_texture_pixels)
    return absl::ResourceExhaustedError(absl::StrCat("texture ", name, ": ", spec.width, "x",
                                                     spec.height, " is over the texel limit"));
  std::vector<float> px(static_cast<size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data()))
    return absl::InvalidArgumentError(
        absl::StrCat("texture ", name, ": decode failed: ", in->geterror()));
  const bool srgb = spec.format.basetype == OIIO::TypeDesc::UINT8 ||
                    spec.format.basetype == OIIO::TypeDesc::UINT16;
  Texture t;
  t.path = path;
  t.from_srgb = srgb;
  t.width = spec.width;
  t.height = spec.height;
  t.texels.resize(static_cast<size_t>(t.width) * t.height);
  for (size_t i = 0; i < t.texels.size(); ++i) {
    vec3 c;
    for (int k = 0; k < 3; ++k) {
      const float v = px[i * spec.nchannels + std::min(k, spec.nchannels - 1)];
      c[k] = srgb ? SrgbToLinear(v) : v;
      if (!std::isfinite(c[k]) || c[k] < 0)
        return absl::InvalidArgumentError(
            absl::StrCat("texture ", name, ": non-finite or negative texel"));
    }
    t.texels[i] = c;
  }
  return t;
}

// Names of the MTL materials that use the PBR extension (a `Pr` or `Pm` line): tinyobjloader
// reads their values but not whether they were given (Pr 0 is a valid mirror).
// The material library names an OBJ file references (as written).
std::vector<std::string> MtlLibs(const std::string& obj_path) {
  std::ifstream obj(obj_path);
  std::string line;
  std::vector<std::string> libs;
  while (std::getline(obj, line)) {
    absl::string_view l = absl::StripLeadingAsciiWhitespace(line);
    if (!absl::ConsumePrefix(&l, "mtllib")) continue;
    for (absl::string_view f : absl::StrSplit(l, ' ', absl::SkipWhitespace()))
      libs.emplace_back(absl::StripTrailingAsciiWhitespace(f));
  }
  return libs;
}

std::set<std::string> PbrMaterialNames(const std::string& obj_path) {
  std::set<std::string> names;
  std::string line;
  for (const std::string& name : MtlLibs(obj_path)) {
    const std::string lib = (fs::path(obj_path).parent_path() / name).string();
    std::ifstream mtl(lib);
    std::string current;
    while (std::getline(mtl, line)) {
      absl::string_view l = absl::StripAsciiWhitespace(line);
      if (absl::ConsumePrefix(&l, "newmtl")) {
        current = std::string(absl::StripAsciiWhitespace(l));
      } else if ((absl::StartsWith(l, "Pr ") || absl::StartsWith(l, "Pm ") ||
                  absl::StartsWith(l, "Pr\t") || absl::StartsWith(l, "Pm\t")) &&
                 !current.empty()) {
        names.insert(current);
      }
    }
  }
  return names;
}

// ---------------------------------------------------------------------------------------------
// OBJ: a validating pre-scan that knows line numbers (tinyobjloader silently reads "nan" or
// garbage as 0 and does not report lines), then tinyobjloader for the actual parse and MTL.

absl::Status PrescanObj(const std::string& path, const SceneLimits& limits) {
  std::ifstream f(path);
  if (!f) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  std::string line;
  int64_t lineno = 0, nv = 0, nvt = 0, nvn = 0, nfaces = 0;
  auto err = [&](const std::string& msg) {
    return absl::InvalidArgumentError(absl::StrCat(path, ":", lineno, ": ", msg));
  };
  while (std::getline(f, line)) {
    ++lineno;
    absl::string_view s = absl::StripAsciiWhitespace(line);
    if (s.empty() || s[0] == '#') continue;
    std::vector<absl::string_view> tok =
        absl::StrSplit(s, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    const absl::string_view kw = tok[0];
    if (kw == "v" || kw == "vt" || kw == "vn") {
      const size_t need = kw == "vt" ? 2 : 3;
      if (tok.size() < need + 1) return err(absl::StrCat("'", kw, "' needs ", need, " numbers"));
      for (size_t i = 1; i <= need; ++i) {
        std::string num(tok[i]);
        char* end = nullptr;
        errno = 0;
        const double x = std::strtod(num.c_str(), &end);
        if (end == num.c_str() || *end != '\0')
          return err(absl::StrCat("'", num, "' is not a number"));
        if (!std::isfinite(x) || errno == ERANGE)
          return err(absl::StrCat("coordinate '", num, "' is not finite"));
        if (kw == "v" && std::fabs(x) > limits.max_abs_coordinate)
          return err(absl::StrCat("coordinate ", num, " is beyond +-", limits.max_abs_coordinate,
                                  " (float precision would be lost)"));
      }
      (kw == "v" ? nv : kw == "vt" ? nvt : nvn)++;
    } else if (kw == "f") {
      if (tok.size() < 4) return err("a face needs at least 3 vertices");
      for (size_t i = 1; i < tok.size(); ++i) {
        std::vector<absl::string_view> parts = absl::StrSplit(tok[i], '/');
        const int64_t counts[3] = {nv, nvt, nvn};
        for (size_t k = 0; k < parts.size() && k < 3; ++k) {
          if (parts[k].empty()) {
            if (k == 0) return err(absl::StrCat("'", tok[i], "' has no vertex index"));
            continue;
          }
          std::string num(parts[k]);
          char* end = nullptr;
          const long long idx = std::strtoll(num.c_str(), &end, 10);
          if (end == num.c_str() || *end != '\0')
            return err(absl::StrCat("'", tok[i], "' is not a vertex reference"));
          const long long resolved = idx < 0 ? counts[k] + idx + 1 : idx;
          if (idx == 0 || resolved < 1 || resolved > counts[k]) {
            static const char* kNames[3] = {"vertex", "texture coordinate", "normal"};
            return err(absl::StrCat(kNames[k], " index ", idx, " is out of range (", counts[k],
                                    " defined so far)"));
          }
        }
      }
      nfaces += static_cast<int64_t>(tok.size()) - 3;
      if (static_cast<uint64_t>(nfaces) > limits.max_triangles)
        return absl::ResourceExhaustedError(
            absl::StrCat(path, ":", lineno, ": more than ", limits.max_triangles, " triangles"));
    }
  }
  if (nfaces == 0) return absl::InvalidArgumentError(absl::StrCat(path, ": no faces"));
  return absl::OkStatus();
}

absl::Status LoadObj(const std::string& path, const SceneLimits& limits, Scene* scene) {
  if (auto st = PrescanObj(path, limits); !st.ok()) return st;
  const std::string dir = fs::path(path).parent_path().string();
  if (limits.confine_to_directory)
    for (const std::string& lib : MtlLibs(path))
      if (auto st = CheckConfined(dir, lib, absl::StrCat(path, ": mtllib")); !st.ok()) return st;
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = dir.empty() ? "./" : dir + "/";
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, config))
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", reader.Error()));
  // tinyobjloader reports a missing material library only as a warning; emitters live there.
  for (absl::string_view w : absl::StrSplit(reader.Warning(), '\n')) {
    if (w.empty()) continue;
    if (absl::StrContains(w, "not found")) return absl::NotFoundError(absl::StrCat(path, ": ", w));
    scene->warnings.push_back(absl::StrCat(path, ": ", w));
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const std::set<std::string> pbr_materials = PbrMaterialNames(path);
  for (const tinyobj::material_t& m : reader.GetMaterials()) {
    Material mat;
    mat.name = m.name;
    mat.kd = vec3(m.diffuse[0], m.diffuse[1], m.diffuse[2]);
    mat.ke = vec3(m.emission[0], m.emission[1], m.emission[2]);
    mat.ks = vec3(m.specular[0], m.specular[1], m.specular[2]);
    // PBR extension (Pr/Pm) when present: glTF's metallic-roughness, dielectric F0 = Ks or
    // 0.04. Otherwise classic MTL: F0 = Ks (none when Ks is 0), Ns maps to roughness by
    // alpha = sqrt(2 / (Ns + 2)) (Walter et al. 2007). docs/materials.md.
    if (pbr_materials.count(m.name)) {
      mat.roughness = std::clamp(m.roughness, 0.0f, 1.0f);
      mat.metallic = std::clamp(m.metallic, 0.0f, 1.0f);
      if (mat.ks.r <= 0 && mat.ks.g <= 0 && mat.ks.b <= 0) mat.ks = vec3(0.04f);
    } else {
      mat.roughness = std::sqrt(std::sqrt(2.0f / (std::max(m.shininess, 0.0f) + 2.0f)));
    }
    if (!m.diffuse_texname.empty()) {
      if (limits.confine_to_directory)
        if (auto st = CheckConfined(dir, m.diffuse_texname,
                                    absl::StrCat("map_Kd of material '", m.name, "'"));
            !st.ok())
          return st;
      const std::string tex_path = (fs::path(dir) / m.diffuse_texname).string();
      auto tex = DecodeTexture(absl::StrCat("map_Kd of material '", m.name, "'"), tex_path, nullptr,
                               limits);
      if (!tex.ok()) return tex.status();
      mat.kd_texture = static_cast<int>(scene->textures.size());
      scene->textures.push_back(*std::move(tex));
    }
    scene->materials.push_back(mat);
  }
  const uint32_t default_material = static_cast<uint32_t>(scene->materials.size());
  bool used_default = false;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const auto& mesh = shape.mesh;
    for (size_t f = 0; f < mesh.num_face_vertices.size(); ++f) {
      RAD_CHECK_EQ(static_cast<int>(mesh.num_face_vertices[f]), 3);
      bool has_normals = true;
      for (int k = 0; k < 3; ++k) {
        const tinyobj::index_t idx = mesh.indices[3 * f + k];
        scene->positions.emplace_back(attrib.vertices[3 * idx.vertex_index],
                                      attrib.vertices[3 * idx.vertex_index + 1],
                                      attrib.vertices[3 * idx.vertex_index + 2]);
        if (idx.normal_index >= 0) {
          scene->normals.emplace_back(attrib.normals[3 * idx.normal_index],
                                      attrib.normals[3 * idx.normal_index + 1],
                                      attrib.normals[3 * idx.normal_index + 2]);
        } else {
          has_normals = false;
          scene->normals.emplace_back(0.0f);
        }
        if (idx.texcoord_index >= 0) {
          // OBJ's v = 0 is the image's bottom row; ours (glTF's) is the top row.
          scene->uv0.emplace_back(attrib.texcoords[2 * idx.texcoord_index],
                                  1.0f - attrib.texcoords[2 * idx.texcoord_index + 1]);
        } else {
          scene->uv0.emplace_back(0.0f);
        }
      }
      if (!has_normals) {
        for (int k = 0; k < 3; ++k) scene->normals[scene->normals.size() - 3 + k] = vec3(0.0f);
      }
      const int mid = mesh.material_ids.empty() ? -1 : mesh.material_ids[f];
      if (mid < 0) used_default = true;
      scene->material.push_back(mid < 0 ? default_material : static_cast<uint32_t>(mid));
    }
  }
  if (used_default) {
    Material def;
    def.name = "default";
    scene->materials.push_back(def);
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// glTF 2.0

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

absl::Status LoadGltf(const std::string& path, const SceneLimits& limits, Scene* scene) {
  tinygltf::TinyGLTF loader;
  // Images are decoded by OpenImageIO below; tinygltf only hands over their bytes.
  struct ImageCtx {
    const SceneLimits* limits;
    std::vector<absl::StatusOr<Texture>> decoded;
  } ctx{&limits, {}};
  loader.SetImageLoader(
      [](tinygltf::Image* image, const int index, std::string*, std::string*, int, int,
         const unsigned char* bytes, int size, void* user) {
        auto* c = static_cast<ImageCtx*>(user);
        std::vector<unsigned char> data(bytes, bytes + size);
        std::string name = image->uri.empty() ? absl::StrCat("images[", index, "]") : image->uri;
        std::string ext = image->mimeType == "image/jpeg" ? ".jpg" : ".png";
        if (!image->uri.empty() && image->uri.rfind("data:", 0) != 0)
          ext = fs::path(image->uri).extension().string();
        if (c->decoded.size() <= static_cast<size_t>(index))
          c->decoded.resize(index + 1, absl::UnknownError("image not loaded"));
        c->decoded[index] =
            DecodeTexture(absl::StrCat("glTF images[", index, "]"),
                          name + (image->uri.empty() ? ext : ""), &data, *c->limits);
        if (c->decoded[index].ok()) c->decoded[index]->path = name;
        return true;
      },
      &ctx);
  // Confined: every external file tinygltf opens (buffers, images) must stay inside the
  // scene's directory, and names are taken literally (no shell-style expansion).
  struct FsCtx {
    std::string dir;
    std::string error;
  } fs_ctx{fs::path(path).parent_path().string(), ""};
  if (limits.confine_to_directory) {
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
    cb.user_data = &fs_ctx;
    loader.SetFsCallbacks(cb);
  }
  tinygltf::Model model;
  std::string err, warn;
  const bool binary = absl::AsciiStrToLower(fs::path(path).extension().string()) == ".glb";
  const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!fs_ctx.error.empty())
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", fs_ctx.error));
  if (!ok || !err.empty()) {
    if (absl::StrContains(err, "File not found") ||
        absl::StrContains(err, "Failed to load external"))
      return absl::NotFoundError(absl::StrCat(path, ": ", absl::StripTrailingAsciiWhitespace(err)));
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", absl::StripTrailingAsciiWhitespace(err)));
  }
  if (!warn.empty()) scene->warnings.push_back(absl::StrCat(path, ": ", warn));
  for (size_t i = 0; i < model.images.size(); ++i) {
    if (i >= ctx.decoded.size() || !ctx.decoded[i].ok()) {
      const std::string why = i < ctx.decoded.size()
                                  ? std::string(ctx.decoded[i].status().message())
                                  : absl::StrCat("cannot read '", model.images[i].uri, "'");
      return absl::NotFoundError(absl::StrCat(path, ": images[", i, "]: ", why));
    }
  }
  std::map<std::pair<int, bool>, int> texture_of_image;
  // linear: data textures (metallic-roughness) undo the sRGB decoding of 8/16-bit images.
  auto texture_for = [&](int texture_index, const std::string& where,
                         bool linear = false) -> absl::StatusOr<int> {
    if (texture_index < 0) return -1;
    if (texture_index >= static_cast<int>(model.textures.size()))
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": ", where, ": texture ", texture_index, " does not exist"));
    const int src = model.textures[texture_index].source;
    if (src < 0 || src >= static_cast<int>(ctx.decoded.size()))
      return absl::InvalidArgumentError(absl::StrCat(path, ": ", where, ": texture has no image"));
    if (!ctx.decoded[src].ok()) return ctx.decoded[src].status();
    // One scene texture per glTF image, however many materials share it.
    auto [it, inserted] =
        texture_of_image.emplace(std::pair(src, linear), static_cast<int>(scene->textures.size()));
    if (inserted) {
      Texture t = *ctx.decoded[src];
      if (linear && t.linear == false && t.from_srgb)
        for (vec3& c : t.texels)
          for (int k = 0; k < 3; ++k)
            c[k] = c[k] <= 0.0031308f ? 12.92f * c[k] : 1.055f * std::pow(c[k], 1 / 2.4f) - 0.055f;
      t.linear = linear;
      scene->textures.push_back(std::move(t));
    }
    return it->second;
  };
  for (size_t i = 0; i < model.materials.size(); ++i) {
    const tinygltf::Material& gm = model.materials[i];
    const auto& pbr = gm.pbrMetallicRoughness;
    Material m;
    m.name = gm.name.empty() ? absl::StrCat("materials[", i, "]") : gm.name;
    m.kd = vec3(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
    m.metallic = std::clamp(static_cast<float>(pbr.metallicFactor), 0.0f, 1.0f);
    m.roughness = std::clamp(static_cast<float>(pbr.roughnessFactor), 0.0f, 1.0f);
    // Dielectric F0: 0.04 (ior 1.5), or from KHR_materials_ior / KHR_materials_specular.
    float ior = 1.5f;
    if (auto it = gm.extensions.find("KHR_materials_ior"); it != gm.extensions.end()) {
      const tinygltf::Value& v = it->second.Get("ior");
      if (v.IsNumber()) ior = static_cast<float>(v.GetNumberAsDouble());
    }
    const float r = (ior - 1) / (ior + 1);
    vec3 spec_color(1.0f);
    float spec_factor = 1.0f;
    if (auto it = gm.extensions.find("KHR_materials_specular"); it != gm.extensions.end()) {
      const tinygltf::Value& f = it->second.Get("specularFactor");
      if (f.IsNumber()) spec_factor = static_cast<float>(f.GetNumberAsDouble());
      const tinygltf::Value& c = it->second.Get("specularColorFactor");
      if (c.IsArray() && c.ArrayLen() == 3)
        for (int k = 0; k < 3; ++k)
          if (c.Get(k).IsNumber()) spec_color[k] = static_cast<float>(c.Get(k).GetNumberAsDouble());
    }
    m.ks = glm::clamp(glm::min(vec3(r * r) * spec_color, vec3(1.0f)) * spec_factor, 0.0f, 1.0f);
    auto mr = texture_for(pbr.metallicRoughnessTexture.index,
                          absl::StrCat("materials[", i, "].metallicRoughnessTexture"), true);
    if (!mr.ok()) return mr.status();
    m.mr_texture = *mr;
    float strength = 1.0f;
    if (auto it = gm.extensions.find("KHR_materials_emissive_strength");
        it != gm.extensions.end()) {
      const tinygltf::Value& v = it->second.Get("emissiveStrength");
      if (v.IsNumber()) strength = static_cast<float>(v.GetNumberAsDouble());
    }
    m.ke = strength * vec3(gm.emissiveFactor[0], gm.emissiveFactor[1], gm.emissiveFactor[2]);
    auto tex = texture_for(pbr.baseColorTexture.index,
                           absl::StrCat("materials[", i, "].baseColorTexture"));
    if (!tex.ok()) return tex.status();
    m.kd_texture = *tex;
    scene->materials.push_back(m);
  }
  const uint32_t default_material = static_cast<uint32_t>(scene->materials.size());
  bool used_default = false;
  bool any_uv1 = false, all_uv1 = true;
  bool any_page = false, all_pages = true;
  std::function<absl::Status(int, const glm::dmat4&, int)> visit =
      [&](int node_index, const glm::dmat4& parent, int depth) -> absl::Status {
    if (node_index < 0 || node_index >= static_cast<int>(model.nodes.size()) || depth > 64)
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": nodes[", node_index, "] is invalid or the hierarchy is cyclic"));
    const tinygltf::Node& node = model.nodes[node_index];
    const glm::dmat4 world = parent * NodeTransform(node);
    if (node.mesh >= 0) {
      if (node.mesh >= static_cast<int>(model.meshes.size()))
        return absl::InvalidArgumentError(
            absl::StrCat(path, ": nodes[", node_index, "].mesh does not exist"));
      const glm::dmat3 normal_m = glm::transpose(glm::inverse(glm::dmat3(world)));
      const bool flip = glm::determinant(glm::dmat3(world)) < 0;
      const tinygltf::Mesh& mesh = model.meshes[node.mesh];
      for (size_t p = 0; p < mesh.primitives.size(); ++p) {
        const tinygltf::Primitive& prim = mesh.primitives[p];
        const std::string where =
            absl::StrCat(path, ": meshes[", node.mesh, "].primitives[", p, "]");
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            prim.mode != TINYGLTF_MODE_TRIANGLE_FAN && prim.mode != -1) {
          scene->warnings.push_back(
              absl::StrCat(where, ": not triangles (mode ", prim.mode, "), skipped"));
          continue;
        }
        auto pos_it = prim.attributes.find("POSITION");
        if (pos_it == prim.attributes.end())
          return absl::InvalidArgumentError(absl::StrCat(where, ": no POSITION"));
        if (auto st = ValidateAccessor(model, pos_it->second, where + ".POSITION",
                                       TINYGLTF_TYPE_VEC3, false);
            !st.ok())
          return st;
        const tinygltf::Accessor& pos = model.accessors[pos_it->second];
        auto optional_attr = [&](const char* name, int type,
                                 const tinygltf::Accessor** out) -> absl::Status {
          *out = nullptr;
          auto it = prim.attributes.find(name);
          if (it == prim.attributes.end()) return absl::OkStatus();
          if (auto st =
                  ValidateAccessor(model, it->second, absl::StrCat(where, ".", name), type, true);
              !st.ok())
            return st;
          *out = &model.accessors[it->second];
          if ((*out)->count != pos.count)
            return absl::InvalidArgumentError(
                absl::StrCat(where, ".", name, ": count differs from POSITION"));
          return absl::OkStatus();
        };
        const tinygltf::Accessor *nrm, *tc0, *tc1;
        if (auto st = optional_attr("NORMAL", TINYGLTF_TYPE_VEC3, &nrm); !st.ok()) return st;
        if (auto st = optional_attr("TEXCOORD_0", TINYGLTF_TYPE_VEC2, &tc0); !st.ok()) return st;
        if (auto st = optional_attr("TEXCOORD_1", TINYGLTF_TYPE_VEC2, &tc1); !st.ok()) return st;
        any_uv1 |= tc1 != nullptr;
        all_uv1 &= tc1 != nullptr;
        std::vector<uint32_t> idx;
        if (prim.indices >= 0) {
          if (auto st = ValidateAccessor(model, prim.indices, where + ".indices",
                                         TINYGLTF_TYPE_SCALAR, false);
              !st.ok())
            return st;
          const tinygltf::Accessor& ia = model.accessors[prim.indices];
          idx.resize(ia.count);
          for (size_t i = 0; i < ia.count; ++i) {
            idx[i] = ReadIndex(model, ia, i);
            if (idx[i] >= pos.count)
              return absl::InvalidArgumentError(absl::StrCat(where, ".indices[", i, "] = ", idx[i],
                                                             " is out of range (", pos.count,
                                                             " vertices)"));
          }
        } else {
          idx.resize(pos.count);
          for (size_t i = 0; i < pos.count; ++i) idx[i] = static_cast<uint32_t>(i);
        }
        std::vector<std::array<uint32_t, 3>> tris;
        if (prim.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
          for (size_t i = 2; i < idx.size(); ++i)
            tris.push_back(i % 2 ? std::array<uint32_t, 3>{idx[i - 1], idx[i - 2], idx[i]}
                                 : std::array<uint32_t, 3>{idx[i - 2], idx[i - 1], idx[i]});
        } else if (prim.mode == TINYGLTF_MODE_TRIANGLE_FAN) {
          for (size_t i = 2; i < idx.size(); ++i) tris.push_back({idx[0], idx[i - 1], idx[i]});
        } else {
          if (idx.size() % 3 != 0)
            return absl::InvalidArgumentError(
                absl::StrCat(where, ": ", idx.size(), " indices is not a multiple of 3"));
          for (size_t i = 0; i + 2 < idx.size(); i += 3)
            tris.push_back({idx[i], idx[i + 1], idx[i + 2]});
        }
        if (scene->TriangleCount() + tris.size() > limits.max_triangles)
          return absl::ResourceExhaustedError(
              absl::StrCat(where, ": more than ", limits.max_triangles, " triangles"));
        int mid = prim.material;
        if (mid >= static_cast<int>(model.materials.size()))
          return absl::InvalidArgumentError(
              absl::StrCat(where, ".material ", mid, " does not exist"));
        if (mid < 0) used_default = true;
        // rad-baker's own output names each primitive's lightmap page.
        int page = -1;
        if (prim.extras.IsObject() && prim.extras.Has("lightmap_page") &&
            prim.extras.Get("lightmap_page").IsInt())
          page = prim.extras.Get("lightmap_page").GetNumberAsInt();
        any_page |= page >= 0;
        all_pages &= page >= 0;
        for (auto tri : tris) {
          if (flip) std::swap(tri[1], tri[2]);
          scene->lightmap_page.push_back(page < 0 ? 0u : static_cast<uint32_t>(page));
          for (uint32_t vi : tri) {
            float v[3];
            ReadAccessor(model, pos, vi, 3, v);
            for (float c : v)
              if (!std::isfinite(c))
                return absl::InvalidArgumentError(
                    absl::StrCat(where, ".POSITION[", vi, "] is not finite"));
            const glm::dvec4 wp = world * glm::dvec4(v[0], v[1], v[2], 1.0);
            for (int k = 0; k < 3; ++k)
              if (!std::isfinite(wp[k]) || std::fabs(wp[k]) > limits.max_abs_coordinate)
                return absl::InvalidArgumentError(absl::StrCat(where, ".POSITION[", vi,
                                                               "] = ", wp[k], " is beyond +-",
                                                               limits.max_abs_coordinate));
            scene->positions.emplace_back(wp);
            vec3 n(0.0f);
            if (nrm) {
              float nv[3];
              ReadAccessor(model, *nrm, vi, 3, nv);
              const glm::dvec3 wn = normal_m * glm::dvec3(nv[0], nv[1], nv[2]);
              if (glm::length(wn) > 0 && IsFinite(vec3(wn))) n = vec3(glm::normalize(wn));
            }
            scene->normals.push_back(n);
            float uv[2] = {0, 0};
            if (tc0) ReadAccessor(model, *tc0, vi, 2, uv);
            scene->uv0.emplace_back(uv[0], uv[1]);
            if (tc1) {
              ReadAccessor(model, *tc1, vi, 2, uv);
              scene->uv1.emplace_back(uv[0], uv[1]);
            } else {
              scene->uv1.emplace_back(0.0f);
            }
          }
          scene->material.push_back(mid < 0 ? default_material : static_cast<uint32_t>(mid));
        }
      }
    }
    for (int child : node.children)
      if (auto st = visit(child, world, depth + 1); !st.ok()) return st;
    return absl::OkStatus();
  };
  std::vector<int> roots;
  if (model.defaultScene >= 0 && model.defaultScene < static_cast<int>(model.scenes.size())) {
    roots = model.scenes[model.defaultScene].nodes;
  } else if (!model.scenes.empty()) {
    roots = model.scenes[0].nodes;
  } else {
    for (size_t i = 0; i < model.nodes.size(); ++i) roots.push_back(static_cast<int>(i));
  }
  for (int r : roots)
    if (auto st = visit(r, glm::dmat4(1.0), 0); !st.ok()) return st;
  if (used_default) {
    Material def;
    def.name = "default";
    scene->materials.push_back(def);
  }
  if (!all_uv1 || !any_uv1) {
    if (any_uv1)
      scene->warnings.push_back(absl::StrCat(
          path, ": TEXCOORD_1 is on some primitives only; building a new lightmap atlas"));
    scene->uv1.clear();
  }
  if (!any_page || !all_pages || scene->uv1.empty()) {
    scene->lightmap_page.clear();
  } else if (model.extras.IsObject() && model.extras.Has("lightmaps") &&
             model.extras.Get("lightmaps").IsArray()) {
    const tinygltf::Value& files = model.extras.Get("lightmaps");
    for (size_t i = 0; i < files.ArrayLen(); ++i) {
      if (!files.Get(static_cast<int>(i)).IsString())
        return absl::InvalidArgumentError(
            absl::StrCat(path, ": extras.lightmaps[", i, "] is not a string"));
      const std::string f = files.Get(static_cast<int>(i)).Get<std::string>();
      // Lightmap files are relative names inside the bake directory, never absolute paths.
      if (f.empty() || fs::path(f).is_absolute() || absl::StrContains(f, ".."))
        return absl::InvalidArgumentError(
            absl::StrCat(path, ": extras.lightmaps[", i, "] = '", f, "' is not a relative name"));
      scene->lightmap_files.push_back((fs::path(path).parent_path() / f).string());
    }
  }
  return absl::OkStatus();
}

// Drops degenerate triangles, checks the materials, computes the bounds.
absl::Status Finalize(const SceneLimits& limits, Scene* scene) {
  const size_t n = scene->TriangleCount();
  RAD_CHECK_EQ(scene->positions.size(), 3 * n);
  size_t out = 0;
  const bool has_uv1 = !scene->uv1.empty();
  for (size_t t = 0; t < n; ++t) {
    const dvec3 a(scene->positions[3 * t]), b(scene->positions[3 * t + 1]),
        c(scene->positions[3 * t + 2]);
    const double cross = glm::length(glm::cross(b - a, c - a));
    const double longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
    // Zero area, or an area lost in float noise relative to its size: no usable normal.
    if (!(cross > 1e-12 * longest * longest)) {
      ++scene->degenerate_dropped;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      scene->positions[3 * out + k] = scene->positions[3 * t + k];
      vec3 nrm = scene->normals[3 * t + k];
      if (!(glm::length(nrm) > 0.5f) || !IsFinite(nrm))
        nrm = vec3(glm::normalize(glm::cross(b - a, c - a)));
      scene->normals[3 * out + k] = nrm;
      scene->uv0[3 * out + k] = scene->uv0[3 * t + k];
      if (has_uv1) scene->uv1[3 * out + k] = scene->uv1[3 * t + k];
    }
    scene->material[out] = scene->material[t];
    if (!scene->lightmap_page.empty()) scene->lightmap_page[out] = scene->lightmap_page[t];
    ++out;
  }
  scene->positions.resize(3 * out);
  scene->normals.resize(3 * out);
  scene->uv0.resize(3 * out);
  if (has_uv1) scene->uv1.resize(3 * out);
  scene->material.resize(out);
  if (!scene->lightmap_page.empty()) scene->lightmap_page.resize(out);
  if (scene->degenerate_dropped > 0)
    scene->warnings.push_back(absl::StrCat(scene->source_path, ": dropped ",
                                           scene->degenerate_dropped, " degenerate triangle(s)"));
  if (out == 0)
    return absl::InvalidArgumentError(absl::StrCat(scene->source_path, ": no usable triangles (",
                                                   scene->degenerate_dropped,
                                                   " degenerate dropped)"));
  if (out > limits.max_triangles)
    return absl::ResourceExhaustedError(absl::StrCat(
        scene->source_path, ": ", out, " triangles is over the limit of ", limits.max_triangles));
  for (const Material& m : scene->materials) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(m.kd[k]) || m.kd[k] < 0 || m.kd[k] > 1)
        return absl::InvalidArgumentError(absl::StrCat(scene->source_path, ": material '", m.name,
                                                       "': diffuse albedo ", m.kd[k],
                                                       " is outside [0, 1]"));
      if (!std::isfinite(m.ke[k]) || m.ke[k] < 0)
        return absl::InvalidArgumentError(absl::StrCat(scene->source_path, ": material '", m.name,
                                                       "': emission ", m.ke[k],
                                                       " must be finite and >= 0"));
    }
  }
  for (const vec3& p : scene->positions) scene->bounds.Extend(p);
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckConfined(const std::string& dir, const std::string& ref,
                           const std::string& what) {
  const fs::path r(ref);
  bool up = false;
  for (const fs::path& part : r.lexically_normal())
    if (part == "..") up = true;
  if (ref.empty() || r.is_absolute() || up)
    return absl::InvalidArgumentError(absl::StrCat(
        what, " '", ref, "' is outside the scene's directory (only relative names below it)"));
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(dir.empty() ? fs::path(".") : fs::path(dir), ec);
  const fs::path full = fs::weakly_canonical(base / r, ec);
  const fs::path rel = full.lexically_relative(base);
  if (ec || rel.empty() || *rel.begin() == "..")
    return absl::InvalidArgumentError(
        absl::StrCat(what, " '", ref, "' leads outside the scene's directory (a link?)"));
  return absl::OkStatus();
}

absl::StatusOr<Scene> LoadScene(const std::string& path, const SceneLimits& limits) {
  if (auto st = CheckFileSize(path, limits); !st.ok()) return st;
  Scene scene;
  scene.source_path = path;
  const std::string ext = absl::AsciiStrToLower(fs::path(path).extension().string());
  absl::Status st;
  if (ext == ".obj") {
    st = LoadObj(path, limits, &scene);
  } else if (ext == ".gltf" || ext == ".glb") {
    st = LoadGltf(path, limits, &scene);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": unknown scene format '", ext, "' (expected .obj, .gltf or .glb)"));
  }
  if (!st.ok()) return st;
  if (auto fs_st = Finalize(limits, &scene); !fs_st.ok()) return fs_st;
  return scene;
}

}  // namespace rad
