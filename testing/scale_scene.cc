#include "testing/scale_scene.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/math.h"

namespace rad::testing {
namespace {

absl::StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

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
  auto obj = ReadText(cornell_dir + "/cornell_box.obj");
  if (!obj.ok()) return obj.status();
  auto mtl = ReadText(cornell_dir + "/cornell_box.mtl");
  if (!mtl.ok()) return mtl.status();
  std::string text = *obj;
  const size_t lib = text.find("mtllib cornell_box.mtl");
  if (lib == std::string::npos)
    return absl::InvalidArgumentError(absl::StrCat(cornell_dir, "/cornell_box.obj: no mtllib"));
  text.replace(lib, 22, "mtllib scale.mtl");
  int64_t vertices = 0;
  for (size_t p = 0; (p = text.find("\nv ", p)) != std::string::npos; ++p) ++vertices;

  // A latitude-longitude grid (rows x 2 rows quads, fans at the poles) of radius 90 mm with
  // smooth bumps, resting on the floor in the box's free front corner.
  const int rows = std::max(4, static_cast<int>(std::sqrt(sphere_triangles / 4.0)));
  const int cols = 2 * rows;
  const dvec3 centre(420, 100, 130);
  std::ostringstream s;
  s.precision(9);
  s << "o sphere\nusemtl checker\n";
  for (int i = 0; i <= rows; ++i)
    for (int j = 0; j <= cols; ++j) {
      const double th = kPi * i / rows, ph = 2 * kPi * (j % cols) / cols;
      const double bump = 1.0 + 0.08 * std::sin(7 * th) * std::cos(5 * ph) +
                          0.03 * std::sin(23 * th + 1.0) * std::sin(19 * ph);
      dvec3 p = centre +
                90.0 * bump *
                    dvec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
      if (i == 0 || i == rows) p = centre + dvec3(0, i == 0 ? 90.0 : -90.0, 0);
      // Poles and the seam column share positions bit for bit (the same expression).
      s << "v " << static_cast<float>(p.x) << " " << static_cast<float>(p.y) << " "
        << static_cast<float>(p.z) << "\n";
      s << "vt " << static_cast<double>(j) / cols << " " << 1.0 - static_cast<double>(i) / rows
        << "\n";
    }
  int64_t vts = 0;
  for (size_t p = 0; (p = text.find("\nvt ", p)) != std::string::npos; ++p) ++vts;
  auto id = [&](int i, int j, int64_t base) { return base + 1 + i * (cols + 1) + j; };
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const int64_t a = id(i, j, 0), b = id(i + 1, j, 0), c = id(i + 1, j + 1, 0),
                    d = id(i, j + 1, 0);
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
