#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "absl/strings/str_cat.h"
#include "core/scene/loader_internal.h"

namespace rad::scene_internal {
namespace {

float SrgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// The OpenImageIO format that reads an image starting with `head`, or "" for any other.
std::string SniffFormat(const unsigned char* head, size_t n) {
  auto starts = [&](const char* magic, size_t m) {
    return n >= m && std::memcmp(head, magic, m) == 0;
  };
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "png";
  if (starts("\xff\xd8\xff", 3)) return "jpeg";
  if (starts("\x76\x2f\x31\x01", 4)) return "openexr";
  if (starts("#?RADIANCE", 10) || starts("#?RGBE", 6)) return "hdr";
  return "";
}

// A texture's longest side (the offset tables OpenEXR allocates while opening grow with the
// rows and tiles; no GPU takes textures this large anyway).
constexpr int64_t kMaxSide = 65536;
// Most chunks (scanline blocks or tiles of the first level) an OpenEXR file may have: 8 MB of
// offset table.
constexpr int64_t kMaxExrChunks = 1 << 20;

// OpenEXR allocates from its header (line offset tables, chunk counts) while it opens a file,
// before the size can be checked: every header's dataWindow, tiles and chunkCount are checked
// here first, from the bytes. Returns the largest dataWindow's texel count, or an error for a
// header that is malformed, too large for its tables, or does not end within `head`.
absl::StatusOr<uint64_t> ExrHeaderTexels(const std::string& head, const std::string& where) {
  auto bad = [&](const char* why) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": malformed OpenEXR header (", why, ")"));
  };
  if (head.size() < 8) return bad("too short");
  const uint32_t flags = static_cast<uint8_t>(head[5]) | static_cast<uint8_t>(head[6]) << 8 |
                         static_cast<uint8_t>(head[7]) << 16;
  const bool multipart = flags & 0x1000;
  size_t pos = 8;
  auto cstr = [&](std::string* out) {
    const size_t end = head.find('\0', pos);
    if (end == std::string::npos || end - pos > 255) return false;
    *out = head.substr(pos, end - pos);
    pos = end + 1;
    return true;
  };
  auto i32 = [&](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, head.data() + at, 4);
    return static_cast<int32_t>(v);
  };
  uint64_t most = 0;
  for (int part = 0;; ++part) {
    bool window = false;
    int64_t w = 0, h = 0, tile_x = 0, tile_y = 0;
    while (true) {
      std::string name, type;
      if (!cstr(&name)) return bad("an attribute name");
      if (name.empty()) break;  // the end of this header
      if (!cstr(&type) || pos + 4 > head.size()) return bad("an attribute type");
      const int32_t size = i32(pos);
      pos += 4;
      if (size < 0 || pos + static_cast<size_t>(size) > head.size()) return bad("a size");
      if (name == "dataWindow") {
        if (type != "box2i" || size != 16) return bad("dataWindow");
        w = int64_t{i32(pos + 8)} - i32(pos) + 1;
        h = int64_t{i32(pos + 12)} - i32(pos + 4) + 1;
        if (w < 1 || h < 1) return bad("an empty dataWindow");
        if (w > kMaxSide || h > kMaxSide) return bad("a side over 65536");
        most = std::max(most, static_cast<uint64_t>(w) * static_cast<uint64_t>(h));
        window = true;
      } else if (name == "tiles") {
        if (type != "tiledesc" || size != 9) return bad("tiles");
        tile_x = static_cast<uint32_t>(i32(pos));
        tile_y = static_cast<uint32_t>(i32(pos + 4));
        if (tile_x < 1 || tile_y < 1) return bad("an empty tile");
      } else if (name == "chunkCount") {
        if (size != 4 || i32(pos) < 0 || i32(pos) > kMaxExrChunks) return bad("chunkCount");
      }
      pos += static_cast<size_t>(size);
    }
    if (!window) return bad("no dataWindow");
    if (tile_x > 0 && ((w + tile_x - 1) / tile_x) * ((h + tile_y - 1) / tile_y) > kMaxExrChunks)
      return bad("more than 2^20 tiles");
    if (!multipart || part >= 63) break;
    if (pos < head.size() && head[pos] == '\0') break;  // the empty header after the last part
  }
  return most;
}

}  // namespace

absl::StatusOr<Texture> DecodeTexture(const std::string& name, const std::string& path,
                                      const std::vector<unsigned char>* bytes,
                                      const SceneLimits& limits, uint64_t* scene_texels) {
  const std::string where = absl::StrCat("texture ", name, " (", path, ")");
  unsigned char head[16] = {};
  size_t head_n = 0;
  if (bytes) {
    head_n = std::min(bytes->size(), sizeof head);
    if (head_n) std::memcpy(head, bytes->data(), head_n);
  } else {
    if (auto st = CheckFileSize(path, limits); !st.ok())
      return absl::NotFoundError(absl::StrCat("texture ", name, ": ", st.message()));
    std::ifstream f(path, std::ios::binary);
    f.read(reinterpret_cast<char*>(head), sizeof head);
    head_n = static_cast<size_t>(f.gcount());
  }
  const std::string format = SniffFormat(head, head_n);
  if (format == "openexr") {
    // The header (at most the first 1 MiB) checked before OpenEXR allocates from it.
    std::string exr;
    if (bytes) {
      exr.assign(reinterpret_cast<const char*>(bytes->data()),
                 std::min<size_t>(bytes->size(), 1 << 20));
    } else {
      std::ifstream f(path, std::ios::binary);
      exr.resize(1 << 20);
      f.read(exr.data(), static_cast<std::streamsize>(exr.size()));
      exr.resize(static_cast<size_t>(f.gcount()));
    }
    auto texels = ExrHeaderTexels(exr, where);
    if (!texels.ok()) return texels.status();
    if (*texels > limits.max_texture_pixels)
      return absl::ResourceExhaustedError(absl::StrCat(where, ": its OpenEXR header asks for ",
                                                       *texels, " texels, over the limit of ",
                                                       limits.max_texture_pixels));
  }
  if (format.empty())
    return absl::InvalidArgumentError(
        absl::StrCat(where,
                     ": not a PNG, JPEG, OpenEXR or Radiance HDR image (the only texture formats "
                     "read; convert it, e.g. oiiotool IN -o OUT.png)"));
  std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::create(format);
  if (!in)
    return absl::InternalError(absl::StrCat(where, ": no ", format, " reader: ", OIIO::geterror()));
  OIIO::Filesystem::IOMemReader mem(bytes ? bytes->data() : nullptr, bytes ? bytes->size() : 0);
  if (bytes && (!in->supports("ioproxy") || !in->set_ioproxy(&mem)))
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": embedded ", format, " images cannot be decoded here"));
  OIIO::ImageSpec spec;
  // Colours as stored: glTF's and MTL's RGB do not depend on alpha (a PNG's colour under alpha
  // 0 is still the colour; an OPAQUE material ignores alpha), and OpenImageIO would otherwise
  // premultiply them (black under every hole of a mask, dark rims around it).
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  if (!in->open(bytes ? std::string("memory") : path, spec, config))
    return absl::InvalidArgumentError(absl::StrCat(where, ": cannot read: ", in->geterror()));
  const uint64_t pixels = static_cast<uint64_t>(std::max(spec.width, 0)) *
                          static_cast<uint64_t>(std::max(spec.height, 0));
  if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1)
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": bad size ", spec.width, "x", spec.height, "x", spec.depth));
  if (spec.width > kMaxSide || spec.height > kMaxSide)
    return absl::ResourceExhaustedError(
        absl::StrCat(where, ": ", spec.width, "x", spec.height, ": a side is over 65536 texels"));
  if (pixels > limits.max_texture_pixels)
    return absl::ResourceExhaustedError(absl::StrCat(where, ": ", spec.width, "x", spec.height,
                                                     " is over the limit of ",
                                                     limits.max_texture_pixels, " texels"));
  if (spec.nchannels < 1 || spec.nchannels > limits.max_texture_channels)
    return absl::ResourceExhaustedError(absl::StrCat(
        where, ": ", spec.nchannels, " channels (at most ", limits.max_texture_channels, ")"));
  const uint64_t before = scene_texels ? *scene_texels : 0;
  if (before + pixels > limits.max_scene_texture_pixels)
    return absl::ResourceExhaustedError(absl::StrCat(where, ": the scene's textures hold ",
                                                     before + pixels, " texels, over the limit of ",
                                                     limits.max_scene_texture_pixels));
  if (scene_texels) *scene_texels = before + pixels;

  const bool srgb = spec.format.basetype == OIIO::TypeDesc::UINT8 ||
                    spec.format.basetype == OIIO::TypeDesc::UINT16;
  Texture t;
  t.path = path;
  t.from_srgb = srgb;
  t.width = spec.width;
  t.height = spec.height;
  t.texels.resize(pixels);
  // Strips of whole rows (whole tile rows for tiled EXRs), converted as they come.
  const int nc = spec.nchannels;
  // Grey (1), grey + alpha (2), RGB (3), RGBA (4); alpha is linear in every format.
  const int colour_channels = nc >= 3 ? 3 : 1;
  const bool has_alpha = nc == 2 || nc == 4;
  if (has_alpha) t.alpha.resize(pixels);
  const int strip = spec.tile_width > 0 ? std::max(spec.tile_height, 1) : 64;
  std::vector<float> px(static_cast<size_t>(spec.width) * strip * nc);
  for (int y0 = 0; y0 < spec.height; y0 += strip) {
    const int y1 = std::min(y0 + strip, spec.height);
    const int x0 = spec.x, yb = spec.y + y0, ye = spec.y + y1;
    const bool ok =
        spec.tile_width > 0
            ? in->read_tiles(0, 0, x0, x0 + spec.width, yb, ye, spec.z, spec.z + 1, 0, nc,
                             OIIO::TypeDesc::FLOAT, px.data())
            : in->read_scanlines(0, 0, yb, ye, spec.z, 0, nc, OIIO::TypeDesc::FLOAT, px.data());
    if (!ok)
      return absl::InvalidArgumentError(absl::StrCat(where, ": decode failed: ", in->geterror()));
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < spec.width; ++x) {
        const float* p = &px[(static_cast<size_t>(y - y0) * spec.width + x) * nc];
        if (has_alpha)
          t.alpha[static_cast<size_t>(y) * spec.width + x] = std::clamp(p[nc - 1], 0.0f, 1.0f);
        vec3 c;
        for (int k = 0; k < 3; ++k) {
          const float v = p[colour_channels == 3 ? k : 0];
          c[k] = srgb ? SrgbToLinear(v) : v;
          if (!std::isfinite(c[k]) || c[k] < 0)
            return absl::InvalidArgumentError(
                absl::StrCat(where, ": non-finite or negative texel at (", x, ", ", y, ")"));
        }
        t.texels[static_cast<size_t>(y) * spec.width + x] = c;
      }
  }
  return t;
}

float LinearToSrgb(float c) {
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f;
}

}  // namespace rad::scene_internal
