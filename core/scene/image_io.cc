#include "core/scene/image_io.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace rad {

absl::Status WriteExr(const std::string& path, const RgbImage& image) {
  auto out = OIIO::ImageOutput::create(path);
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::FLOAT);
  if (!out || !out->open(path, spec) ||
      !out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data()) || !out->close())
    return absl::InternalError(absl::StrCat(path, ": cannot write: ", OIIO::geterror()));
  return absl::OkStatus();
}

unsigned char ToneMapClip(float linear, float exposure_stops) {
  float v = linear * std::exp2(exposure_stops);
  v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
  const float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1 / 2.4f) - 0.055f;
  return static_cast<unsigned char>(std::lround(std::clamp(s, 0.0f, 1.0f) * 255.0f));
}

absl::Status WritePng(const std::string& path, const RgbImage& image, float exposure_stops) {
  std::vector<unsigned char> px(image.pixels.size() * 3);
  for (size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) px[3 * i + c] = ToneMapClip(image.pixels[i][c], exposure_stops);
  auto out = OIIO::ImageOutput::create(path);
  if (!out ||
      !out->open(path, OIIO::ImageSpec(image.width, image.height, 3, OIIO::TypeDesc::UINT8)) ||
      !out->write_image(OIIO::TypeDesc::UINT8, px.data()) || !out->close())
    return absl::InternalError(absl::StrCat(path, ": cannot write: ", OIIO::geterror()));
  return absl::OkStatus();
}

absl::StatusOr<RgbImage> ReadImage(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot read: ", OIIO::geterror()));
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<float> px(static_cast<size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data()))
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", in->geterror()));
  RgbImage img;
  img.width = spec.width;
  img.height = spec.height;
  img.pixels.resize(static_cast<size_t>(spec.width) * spec.height);
  for (size_t i = 0; i < img.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      img.pixels[i][c] = px[i * spec.nchannels + std::min(c, spec.nchannels - 1)];
  return img;
}

std::vector<double> BlockRelativeErrors(const RgbImage& image, const RgbImage& ref, int block,
                                        double min_ref) {
  std::vector<double> out;
  for (int by = 0; by + block <= ref.height; by += block)
    for (int bx = 0; bx + block <= ref.width; bx += block) {
      double a = 0, r = 0;
      for (int y = by; y < by + block; ++y)
        for (int x = bx; x < bx + block; ++x) {
          const size_t i = static_cast<size_t>(y) * ref.width + x;
          a += (image.pixels[i].x + image.pixels[i].y + image.pixels[i].z) / 3.0;
          r += (ref.pixels[i].x + ref.pixels[i].y + ref.pixels[i].z) / 3.0;
        }
      a /= block * block;
      r /= block * block;
      out.push_back(r < min_ref ? std::numeric_limits<double>::quiet_NaN() : (a - r) / r);
    }
  return out;
}

double BlockRelativeL1(const RgbImage& image, const RgbImage& ref, int block, double min_ref) {
  double sum = 0;
  int64_t n = 0;
  for (double e : BlockRelativeErrors(image, ref, block, min_ref))
    if (!std::isnan(e)) {
      sum += std::fabs(e);
      ++n;
    }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

double PixelRelativeL1(const RgbImage& image, const RgbImage& ref, double eps) {
  double sum = 0;
  for (size_t i = 0; i < ref.pixels.size(); ++i) {
    const double a = (image.pixels[i].x + image.pixels[i].y + image.pixels[i].z) / 3.0;
    const double r = (ref.pixels[i].x + ref.pixels[i].y + ref.pixels[i].z) / 3.0;
    sum += std::fabs(a - r) / (r + eps);
  }
  return ref.pixels.empty() ? 0.0 : sum / static_cast<double>(ref.pixels.size());
}

}  // namespace rad
