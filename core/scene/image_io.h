// Writing and reading the image stage's outputs with OpenImageIO: linear float RGB OpenEXR,
// and an 8-bit sRGB PNG through the "clip" tone-mapping operator:
//   display = sRGB_OETF(clamp(radiance * 2^exposure, 0, 1))   per channel,
// with the piecewise sRGB transfer function (IEC 61966-2-1). Rows are top row first.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/util/math.h"

namespace rad {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<vec3> pixels;  // row-major, top row first
};

absl::Status WriteExr(const std::string& path, const RgbImage& image);
absl::Status WritePng(const std::string& path, const RgbImage& image, float exposure_stops = 0);
absl::StatusOr<RgbImage> ReadImage(const std::string& path);
// Image error metrics against a reference of the same size (docs/references.md): the relative
// L1 of block means (block x block pixels; blocks whose reference luminance is under
// min_ref are skipped, so black background does not divide by ~0) and of single pixels
// (eps added to the reference luminance). Luminance = mean of RGB.
double BlockRelativeL1(const RgbImage& image, const RgbImage& reference, int block, double min_ref);
// The blocks' signed relative errors (image - reference) / reference of their mean luminance,
// row by row ((width / block) x (height / block)), NaN where the reference's is under min_ref;
// BlockRelativeL1 is the mean of their magnitudes.
std::vector<double> BlockRelativeErrors(const RgbImage& image, const RgbImage& reference, int block,
                                        double min_ref);
double PixelRelativeL1(const RgbImage& image, const RgbImage& reference, double eps);

// The 8-bit code value of the clip operator for one linear channel.
unsigned char ToneMapClip(float linear, float exposure_stops);

}  // namespace rad
