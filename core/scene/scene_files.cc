#include "core/scene/scene_files.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/util/file_util.h"

namespace rad {
namespace fs = std::filesystem;

absl::Status ValidateSceneFileName(const std::string& name, const std::string& field) {
  auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat(field, " '", name, "': ", why));
  };
  if (name.empty() || name.size() > 255) return bad("must be 1 to 255 characters");
  const std::vector<std::string> parts = absl::StrSplit(name, '/');
  if (parts.size() > 16) return bad("more than 16 path components");
  for (const std::string& p : parts) {
    if (p.empty()) return bad("empty path component (absolute, or '//')");
    if (p[0] == '.') return bad("a component starts with '.' (no '..', no hidden files)");
    for (char c : p)
      if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-')
        return bad("only letters, digits, '.', '_' and '-' are allowed in names");
  }
  return absl::OkStatus();
}

namespace {

// Resolves a reference found in `from` (a file at relative name from_name) to a relative name.
absl::StatusOr<std::string> Resolve(const std::string& from_name, const std::string& ref,
                                    const std::string& what) {
  fs::path rel = (fs::path(from_name).parent_path() / ref).lexically_normal();
  const std::string name = rel.generic_string();
  if (fs::path(ref).is_absolute() || absl::StartsWith(name, ".."))
    return absl::InvalidArgumentError(absl::StrCat(
        from_name, ": ", what, " '", ref,
        "' is outside the scene's directory; move it below the scene file's directory"));
  if (auto st = ValidateSceneFileName(name, absl::StrCat(from_name, ": ", what)); !st.ok())
    return st;
  return name;
}

std::vector<std::string> GltfUris(const nlohmann::json& j) {
  std::vector<std::string> out;
  for (const char* key : {"buffers", "images"}) {
    if (!j.contains(key) || !j[key].is_array()) continue;
    for (const auto& e : j[key])
      if (e.is_object() && e.contains("uri") && e["uri"].is_string()) {
        const std::string u = e["uri"].get<std::string>();
        if (!absl::StartsWith(u, "data:")) out.push_back(u);
      }
  }
  return out;
}

}  // namespace

absl::StatusOr<std::vector<SceneFileRef>> SceneFiles(const std::string& scene_path) {
  const fs::path root = fs::path(scene_path).parent_path();
  std::vector<SceneFileRef> out;
  std::set<std::string> seen;
  std::vector<std::string> todo;
  const std::string first = fs::path(scene_path).filename().string();
  if (auto st = ValidateSceneFileName(first, "scene file name"); !st.ok()) return st;
  todo.push_back(first);
  while (!todo.empty()) {
    const std::string name = todo.back();
    todo.pop_back();
    if (!seen.insert(name).second) continue;
    const fs::path path = root / name;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
      return absl::NotFoundError(absl::StrCat(path.string(), ": no such file"));
    out.push_back({name, path.string()});
    const std::string ext = absl::AsciiStrToLower(path.extension().string());
    std::vector<std::pair<std::string, std::string>> refs;  // (reference, what)
    if (ext == ".obj" || ext == ".mtl") {
      std::ifstream f(path);
      std::string line;
      while (std::getline(f, line)) {
        absl::string_view l = absl::StripAsciiWhitespace(line);
        if (ext == ".obj" && absl::ConsumePrefix(&l, "mtllib")) {
          for (absl::string_view r : absl::StrSplit(l, ' ', absl::SkipWhitespace()))
            refs.emplace_back(std::string(r), "mtllib");
        } else if (ext == ".mtl" && (absl::StartsWith(l, "map_") || absl::StartsWith(l, "bump") ||
                                     absl::StartsWith(l, "disp") || absl::StartsWith(l, "norm"))) {
          // The file name is the last token (options such as -s come first).
          std::vector<absl::string_view> toks = absl::StrSplit(l, ' ', absl::SkipWhitespace());
          if (toks.size() >= 2) refs.emplace_back(std::string(toks.back()), "texture");
        }
      }
    } else if (ext == ".gltf" || ext == ".glb") {
      auto read = ReadFileBytes(path.string());
      if (!read.ok()) return read.status();
      const std::string& bytes = *read;
      std::string text = bytes;
      if (ext == ".glb") {
        // 12-byte header, then chunk 0 (JSON): length, type, data.
        uint32_t len = 0;
        if (bytes.size() < 20)
          return absl::InvalidArgumentError(absl::StrCat(path.string(), ": not a GLB file"));
        std::memcpy(&len, bytes.data() + 12, 4);
        if (20 + static_cast<size_t>(len) > bytes.size())
          return absl::InvalidArgumentError(absl::StrCat(path.string(), ": truncated GLB"));
        text = bytes.substr(20, len);
      }
      auto j = nlohmann::json::parse(text, nullptr, false);
      if (j.is_discarded())
        return absl::InvalidArgumentError(absl::StrCat(path.string(), ": not valid glTF JSON"));
      for (const std::string& u : GltfUris(j)) refs.emplace_back(u, "uri");
    }
    for (const auto& [ref, what] : refs) {
      auto r = Resolve(name, ref, what);
      if (!r.ok()) return r.status();
      todo.push_back(*r);
    }
  }
  return out;
}

}  // namespace rad
