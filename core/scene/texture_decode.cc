#include <cmath>
#include <filesystem>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "absl/strings/str_cat.h"
#include "core/scene/loader_internal.h"

namespace rad::scene_internal {
namespace {

namespace fs = std::filesystem;

float SrgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

}  // namespace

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

}  // namespace rad::scene_internal
