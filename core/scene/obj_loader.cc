// OBJ + MTL through tinyobjloader, after a validating pre-scan that names file and line.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <tiny_obj_loader.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/scene/loader_internal.h"
#include "core/util/check.h"

namespace rad::scene_internal {
namespace {

namespace fs = std::filesystem;

// tinyobjloader's material reader: checks the exact library name tinyobjloader parsed (its
// own splitting, one separator after `mtllib`, '\\' escapes; a scan of the OBJ text would check
// another name) before opening it: inside the scene's directory where the limits confine
// references, a regular file (not a device or a FIFO: no endless reads), at most
// limits.max_file_bytes. Keeps the texts it read (for the Pr/Pm scan) and the first error.
class CheckedMtlReader final : public tinyobj::MaterialReader {
 public:
  CheckedMtlReader(std::string obj_path, std::string dir, const SceneLimits& limits)
      : obj_path_(std::move(obj_path)), dir_(std::move(dir)), limits_(limits) {}

  bool operator()(const std::string& name, std::vector<tinyobj::material_t>* materials,
                  std::map<std::string, int>* material_map, std::string* warn,
                  std::string* err) override {
    if (!status_.ok()) return false;
    status_ = Read(name);
    if (!status_.ok()) return false;
    std::istringstream in(texts_.back());
    tinyobj::LoadMtl(material_map, materials, &in, warn, err);
    return true;
  }
  const absl::Status& status() const { return status_; }
  const std::vector<std::string>& texts() const { return texts_; }

 private:
  absl::Status Read(const std::string& name) {
    const std::string what = absl::StrCat(obj_path_, ": mtllib");
    if (limits_.confine_to_directory)
      if (auto st = CheckConfined(dir_, name, what); !st.ok()) return st;
    const fs::path path = fs::path(dir_) / name;
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st))
      return absl::NotFoundError(
          absl::StrCat(what, " '", name, "': ", path.string(), " not found"));
    if (!fs::is_regular_file(st))
      return absl::InvalidArgumentError(absl::StrCat(what, " '", name, "' is not a regular file"));
    const uintmax_t size = fs::file_size(path, ec);
    if (ec || size > limits_.max_file_bytes)
      return absl::ResourceExhaustedError(
          absl::StrCat(what, " '", name, "': larger than ", limits_.max_file_bytes, " bytes"));
    std::ifstream f(path, std::ios::binary);
    std::string text(size, '\0');
    f.read(text.data(), static_cast<std::streamsize>(size));
    if (!f) return absl::DataLossError(absl::StrCat(what, " '", name, "': read error"));
    texts_.push_back(std::move(text));
    return absl::OkStatus();
  }

  std::string obj_path_, dir_;
  SceneLimits limits_;
  absl::Status status_;
  std::vector<std::string> texts_;
};

// The materials of MTL texts that use the PBR extension (Pr or Pm): tinyobjloader reads their
// values but not whether they were given (Pr 0 is a valid mirror).
std::set<std::string> PbrMaterialNames(const std::vector<std::string>& mtl_texts) {
  std::set<std::string> names;
  std::string line;
  for (const std::string& text : mtl_texts) {
    std::istringstream mtl(text);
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

}  // namespace

absl::Status LoadObj(const std::string& path, const SceneLimits& limits, Scene* scene) {
  if (auto st = PrescanObj(path, limits); !st.ok()) return st;
  const std::string dir = fs::path(path).parent_path().string();
  std::ifstream obj(path);
  if (!obj) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  CheckedMtlReader mtl_reader(path, dir, limits);
  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string warn, err;
  const bool parsed = tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &obj, &mtl_reader,
                                       /*triangulate=*/true,
                                       /*default_vcols_fallback=*/false);
  // The library check first: tinyobjloader goes on with default materials after a refusal.
  if (!mtl_reader.status().ok()) return mtl_reader.status();
  if (!parsed) return absl::InvalidArgumentError(absl::StrCat(path, ": ", err));
  for (absl::string_view w : absl::StrSplit(warn, '\n')) {
    if (w.empty()) continue;
    if (absl::StrContains(w, "not found")) return absl::NotFoundError(absl::StrCat(path, ": ", w));
    scene->warnings.push_back(absl::StrCat(path, ": ", w));
  }
  const std::set<std::string> pbr_materials = PbrMaterialNames(mtl_reader.texts());
  uint64_t texture_texels = 0;  // decoded so far (SceneLimits::max_scene_texture_pixels)
  for (const tinyobj::material_t& m : materials) {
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
                               limits, &texture_texels);
      if (!tex.ok()) return tex.status();
      mat.kd_texture = static_cast<int>(scene->textures.size());
      scene->textures.push_back(*std::move(tex));
    }
    if (!m.alpha_texname.empty()) {
      // map_d: an alpha mask at 0.5, from the image's alpha channel, else its first channel
      // (data: an 8/16-bit file's values as stored, not sRGB-decoded).
      const std::string what = absl::StrCat("map_d of material '", m.name, "'");
      if (limits.confine_to_directory)
        if (auto st = CheckConfined(dir, m.alpha_texname, what); !st.ok()) return st;
      auto tex = DecodeTexture(what, (fs::path(dir) / m.alpha_texname).string(), nullptr, limits,
                               &texture_texels);
      if (!tex.ok()) return tex.status();
      if (tex->alpha.empty()) {
        tex->alpha.resize(tex->texels.size());
        for (size_t i = 0; i < tex->texels.size(); ++i)
          tex->alpha[i] = std::clamp(
              tex->from_srgb ? LinearToSrgb(tex->texels[i].r) : tex->texels[i].r, 0.0f, 1.0f);
      }
      mat.alpha_cutoff = 0.5f;
      mat.alpha_texture = static_cast<int>(scene->textures.size());
      scene->textures.push_back(*std::move(tex));
    } else if (m.dissolve < 1.0f) {
      scene->warnings.push_back(absl::StrCat(
          path, ": material '", m.name,
          "': d < 1 (uniform transparency) is not supported, drawn opaque (map_d masks are)"));
    }
    scene->materials.push_back(mat);
  }
  const uint32_t default_material = static_cast<uint32_t>(scene->materials.size());
  bool used_default = false;
  // The prescan checked the f lines as written; `bad` checks them as tinyobjloader read them
  // (it parses malformed ones, such as "4/", its own way): index i of n values, per a vertex.
  const auto bad = [](int i, size_t n, size_t per) {
    return i >= 0 && static_cast<size_t>(i) * per + per > n;
  };
  for (const tinyobj::shape_t& shape : shapes) {
    const auto& mesh = shape.mesh;
    for (size_t f = 0; f < mesh.num_face_vertices.size(); ++f) {
      RAD_CHECK_EQ(static_cast<int>(mesh.num_face_vertices[f]), 3);
      if (mesh.indices.size() < 3 * (f + 1))
        return absl::InvalidArgumentError(absl::StrCat(path, ": a face without its indices"));
      bool has_normals = true;
      for (int k = 0; k < 3; ++k) {
        const tinyobj::index_t idx = mesh.indices[3 * f + k];
        if (idx.vertex_index < 0 || bad(idx.vertex_index, attrib.vertices.size(), 3) ||
            bad(idx.normal_index, attrib.normals.size(), 3) ||
            bad(idx.texcoord_index, attrib.texcoords.size(), 2))
          return absl::InvalidArgumentError(
              absl::StrCat(path, ": a face of shape '", shape.name,
                           "' has an index out of range (v ", idx.vertex_index + 1, ", vt ",
                           idx.texcoord_index + 1, ", vn ", idx.normal_index + 1, ")"));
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
      const int mid = f < mesh.material_ids.size() ? mesh.material_ids[f] : -1;
      if (mid >= static_cast<int>(materials.size()))
        return absl::InvalidArgumentError(absl::StrCat(path, ": a face with material ", mid));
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

}  // namespace rad::scene_internal
