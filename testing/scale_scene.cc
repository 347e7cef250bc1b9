#include "testing/scale_scene.h"

#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/file_util.h"
#include "core/util/math.h"
#include "testing/procedural.h"

namespace rad::testing {
namespace {

absl::Status WriteChecker(const std::string& path) {
  constexpr int kSize = 256, kCell = 16;
  std::vector<unsigned char> rgb(3 * kSize * kSize);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const bool odd = ((x / kCell) + (y / kCell)) % 2 != 0;
      const unsigned char c[3] = {static_cast<unsigned char>(odd ? 230 : 200),
                                  static_cast<unsigned char>(odd ? 140 : 200),
                                  static_cast<unsigned char>(odd ? 40 : 190)};
      for (int k = 0; k < 3; ++k) rgb[3 * (y * kSize + x) + k] = c[k];
    }
  auto out = OIIO::ImageOutput::create(path);
  if (!out || !out->open(path, OIIO::ImageSpec(kSize, kSize, 3, OIIO::TypeDesc::UINT8)) ||
      !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !out->close())
    return absl::InternalError(absl::StrCat(path, ": cannot write"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::string> WriteScaleScene(const std::string& dir, const std::string& cornell_dir,
                                            int64_t sphere_triangles) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  auto obj = ReadFileBytes(cornell_dir + "/cornell_box.obj");
  if (!obj.ok()) return obj.status();
  auto mtl = ReadFileBytes(cornell_dir + "/cornell_box.mtl");
  if (!mtl.ok()) return mtl.status();
  std::string text = *obj;
  const size_t lib = text.find("mtllib cornell_box.mtl");
  if (lib == std::string::npos)
    return absl::InvalidArgumentError(absl::StrCat(cornell_dir, "/cornell_box.obj: no mtllib"));
  text.replace(lib, 22, "mtllib scale.mtl");
  int64_t vertices = 0;
  for (size_t p = 0; (p = text.find("\nv ", p)) != std::string::npos; ++p) ++vertices;

  // BumpySphere's latitude-longitude grid (testing/procedural.h) of radius 90 mm, resting on
  // the floor in the box's free front corner, with texture coordinates.
  const int rows = BumpySphereRows(sphere_triangles);
  const int cols = 2 * rows;
  std::ostringstream s;
  s.precision(9);
  s << "o sphere\nusemtl checker\n";
  for (int i = 0; i <= rows; ++i)
    for (int j = 0; j <= cols; ++j) {
      const vec3 p = BumpySpherePoint(rows, i, j, 90.0f, vec3(420, 100, 130));
      s << "v " << p.x << " " << p.y << " " << p.z << "\n";
      s << "vt " << static_cast<double>(j) / cols << " " << 1.0 - static_cast<double>(i) / rows
        << "\n";
    }
  int64_t vts = 0;
  for (size_t p = 0; (p = text.find("\nvt ", p)) != std::string::npos; ++p) ++vts;
  auto id = [&](int i, int j) { return int64_t{1} + i * (cols + 1) + j; };
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const int64_t a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      auto corner = [&](int64_t v) { return absl::StrCat(vertices + v, "/", vts + v); };
      // Outward counter-clockwise seen from outside: (a, d, b) and (d, c, b).
      if (i != 0) s << "f " << corner(a) << " " << corner(d) << " " << corner(b) << "\n";
      if (i != rows - 1) s << "f " << corner(d) << " " << corner(c) << " " << corner(b) << "\n";
    }
  text += s.str();
  const int64_t triangles = 32 + 2 * static_cast<int64_t>(rows) * cols - 2 * cols;
  const std::string path = absl::StrCat(dir, "/scale_", triangles, ".obj");
  std::ofstream(path) << text;
  std::ofstream(dir + "/scale.mtl")
      << *mtl << "\nnewmtl checker\nKd 1 1 1\nKs 0 0 0\nmap_Kd checker.png\n";
  if (auto st = WriteChecker(dir + "/checker.png"); !st.ok()) return st;
  if (!std::filesystem::exists(path))
    return absl::InternalError(absl::StrCat(path, ": not written"));
  return path;
}

}  // namespace rad::testing
