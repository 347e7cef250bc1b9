#include "core/bake/lightmap.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <OpenImageIO/imageio.h>

#include "absl/strings/str_cat.h"
#include "core/util/check.h"

namespace rad {

vec3 Lightmap::Sample(int page, vec2 uv) const {
  const float x = std::clamp(uv.x * width - 0.5f, 0.0f, static_cast<float>(width - 1));
  const float y = std::clamp(uv.y * height - 0.5f, 0.0f, static_cast<float>(height - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  const float tx = x - x0, ty = y - y0;
  return (1 - ty) * ((1 - tx) * At(page, x0, y0) + tx * At(page, x1, y0)) +
         ty * ((1 - tx) * At(page, x0, y1) + tx * At(page, x1, y1));
}

Lightmap BuildLightmap(const Atlas& atlas, const std::vector<vec3>& values,
                       const std::vector<uint8_t>& valid) {
  RAD_CHECK_EQ(values.size(), atlas.texels.size());
  RAD_CHECK_EQ(valid.size(), atlas.texels.size());
  Lightmap lm;
  lm.width = atlas.page_width;
  lm.height = atlas.page_height;
  lm.pages = atlas.page_count;
  lm.texels.assign(static_cast<size_t>(lm.pages) * lm.width * lm.height, vec3(0.0f));
  // chart id per pixel (-1 = empty), and whether the pixel holds a value yet.
  std::vector<int32_t> chart(lm.texels.size(), -1);
  std::vector<uint8_t> known(lm.texels.size(), 0);
  auto index = [&](uint32_t page, int x, int y) {
    return (static_cast<size_t>(page) * lm.height + y) * lm.width + x;
  };
  std::vector<size_t> pending;
  for (size_t i = 0; i < atlas.texels.size(); ++i) {
    const Texel& t = atlas.texels[i];
    const size_t p = index(t.page, t.x, t.y);
    chart[p] = static_cast<int32_t>(t.chart);
    if (valid[i]) {
      lm.texels[p] = values[i];
      known[p] = 1;
    } else {
      pending.push_back(p);
    }
  }
  // Fill invalid texels from valid ones of the same chart, one ring at a time.
  auto fill_ring = [&](std::vector<size_t>& todo, bool same_chart_only) {
    std::vector<std::pair<size_t, vec3>> filled;
    std::vector<size_t> still;
    for (size_t p : todo) {
      const int page = static_cast<int>(p / (static_cast<size_t>(lm.width) * lm.height));
      const size_t rem = p % (static_cast<size_t>(lm.width) * lm.height);
      const int y = static_cast<int>(rem / lm.width), x = static_cast<int>(rem % lm.width);
      vec3 sum(0.0f);
      int n = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= lm.width || yy >= lm.height)
            continue;
          const size_t q = index(page, xx, yy);
          if (!known[q]) continue;
          if (same_chart_only && chart[q] != chart[p]) continue;
          sum += lm.texels[q];
          ++n;
        }
      }
      if (n > 0) {
        filled.emplace_back(p, sum / static_cast<float>(n));
      } else {
        still.push_back(p);
      }
    }
    for (auto& [p, v] : filled) {
      lm.texels[p] = v;
      known[p] = 1;
    }
    todo.swap(still);
    return !filled.empty();
  };
  while (!pending.empty() && fill_ring(pending, true)) {
  }
  for (size_t p : pending) known[p] = 1;  // a chart with no valid texel stays 0
  // Dilate `padding` rings into the empty texels around each chart. Each chart's padded
  // rectangle is its own, so a ring never reaches another chart's texels.
  for (int ring = 0; ring < atlas.padding; ++ring) {
    std::vector<size_t> empty;
    for (size_t p = 0; p < lm.texels.size(); ++p)
      if (!known[p]) empty.push_back(p);
    fill_ring(empty, false);
  }
  return lm;
}

absl::StatusOr<std::vector<std::string>> WriteLightmapExr(const Lightmap& lm,
                                                          const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(dir, ": ", ec.message()));
  std::vector<std::string> names;
  for (int page = 0; page < lm.pages; ++page) {
    char name[32];
    std::snprintf(name, sizeof(name), "page_%03d.exr", page);
    const std::string path = (std::filesystem::path(dir) / name).string();
    auto out = OIIO::ImageOutput::create(path);
    if (!out) return absl::InternalError(absl::StrCat(path, ": ", OIIO::geterror()));
    OIIO::ImageSpec spec(lm.width, lm.height, 3, OIIO::TypeDesc::FLOAT);
    spec.attribute("compression", "zip");
    spec.attribute("radiosity:quantity",
                   "H = irradiance / pi (cosine-weighted mean incident radiance)");
    if (!out->open(path, spec))
      return absl::InternalError(absl::StrCat(path, ": ", out->geterror()));
    const float* data = &lm.texels[static_cast<size_t>(page) * lm.width * lm.height].x;
    if (!out->write_image(OIIO::TypeDesc::FLOAT, data) || !out->close())
      return absl::InternalError(absl::StrCat(path, ": ", out->geterror()));
    names.push_back(name);
  }
  return names;
}

absl::StatusOr<Lightmap> ReadLightmapExr(const std::vector<std::string>& files) {
  Lightmap lm;
  for (const std::string& path : files) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) return absl::NotFoundError(absl::StrCat(path, ": ", OIIO::geterror()));
    const OIIO::ImageSpec& spec = in->spec();
    if (lm.pages == 0) {
      lm.width = spec.width;
      lm.height = spec.height;
    } else if (spec.width != lm.width || spec.height != lm.height) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": page size differs from the first page"));
    }
    std::vector<float> px(static_cast<size_t>(spec.width) * spec.height * 3);
    if (!in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, px.data()))
      return absl::InvalidArgumentError(absl::StrCat(path, ": ", in->geterror()));
    for (size_t i = 0; i < px.size(); i += 3) lm.texels.emplace_back(px[i], px[i + 1], px[i + 2]);
    ++lm.pages;
  }
  return lm;
}

}  // namespace rad
