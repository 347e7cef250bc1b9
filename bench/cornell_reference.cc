// Protobuf before OpenImageIO: OIIO's byte-swap helpers hide <byteswap.h>'s.
#include "bench/cornell_reference.h"

#include <cmath>
#include <cstdio>

#include <OpenImageIO/imagebuf.h>

#include "core/util/math.h"
#include "testing/test_scenes.h"

namespace rad {

namespace {

bool RayHit(const Scene& s, const dvec3& o, const dvec3& d, size_t* tri, dvec3* p) {
  double t = 0;
  const int hit = testing::BruteForceHit(s, o, d, 1e-6, &t);
  if (hit < 0) return false;
  *tri = static_cast<size_t>(hit);
  *p = o + t * d;
  return true;
}

}  // namespace

std::vector<Block> ReferenceBlocks(const Scene& s, const std::string& exr, int block) {
  OIIO::ImageBuf img(exr);
  std::vector<Block> out;
  if (!img.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
    std::fprintf(stderr, "rad-bench: cannot read the Cycles reference %s: %s\n", exr.c_str(),
                 img.geterror().c_str());
    return out;
  }
  const int w = img.spec().width, h = img.spec().height;
  const dvec3 eye(278, 273, -800), fwd(0, 0, 1), up(0, 1, 0), right = glm::cross(fwd, up);
  const double t = std::tan(0.5 * 39.3077 * kPi / 180.0), aspect = double(w) / h;
  for (int by = 0; by + block <= h; by += block)
    for (int bx = 0; bx + block <= w; bx += block) {
      Block b;
      dvec3 plane_n(0.0);
      bool same = true;
      double plane_d = 0;
      for (int y = by; y < by + block && same; ++y)
        for (int x = bx; x < bx + block && same; ++x) {
          const double px = (2 * (x + 0.5) / w - 1) * t * aspect, py = (1 - 2 * (y + 0.5) / h) * t;
          const dvec3 dir = glm::normalize(fwd + px * right + py * up);
          size_t tri;
          dvec3 p;
          if (!RayHit(s, eye, dir, &tri, &p)) {
            same = false;
            break;
          }
          const dvec3 n(s.GeometricNormal(tri));
          if (b.points.empty()) {
            plane_n = n;
            plane_d = glm::dot(n, p);
          } else if (glm::dot(n, plane_n) < 0.9999 ||
                     std::fabs(glm::dot(plane_n, p) - plane_d) > 1.0) {
            same = false;
          }
          b.points.push_back({p, n});
          float rgb[3];
          img.getpixel(x, y, rgb, 3);
          b.reference += vec3(rgb[0], rgb[1], rgb[2]);
        }
      if (!same) continue;
      b.reference /= static_cast<float>(b.points.size());
      if (b.reference.r + b.reference.g + b.reference.b <= 0) continue;
      out.push_back(std::move(b));
    }
  return out;
}

double BlockError(const Scene& s, const Atlas& a, const Lightmap& lm,
                  const std::vector<Block>& blocks) {
  double err = 0;
  int count = 0;
  for (const Block& b : blocks) {
    vec3 ours(0.0f);
    for (const ProbeSpec& p : b.points) ours += EvaluateProbe(s, a, lm, p, 1.0).radiance;
    ours /= static_cast<float>(b.points.size());
    for (int c = 0; c < 3; ++c) {
      err += std::fabs(ours[c] - b.reference[c]) / b.reference[c];
      ++count;
    }
  }
  return count ? err / count : NAN;
}

}  // namespace rad
