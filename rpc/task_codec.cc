#include "rpc/task_codec.h"

#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace rad {
namespace {

static_assert(sizeof(float) == 4, "float32 payloads");

template <typename T>
void AppendFloats(std::string* out, const T* v, size_t n) {
  const size_t at = out->size();
  out->resize(at + n * sizeof(T));
  std::memcpy(out->data() + at, v, n * sizeof(T));
}

absl::StatusOr<std::vector<float>> Floats(const std::string& bytes, size_t per_item,
                                          const char* what) {
  if (bytes.size() % (per_item * sizeof(float)) != 0)
    return absl::InvalidArgumentError(absl::StrCat(
        what, ": ", bytes.size(), " bytes is not a multiple of ", per_item * sizeof(float)));
  std::vector<float> f(bytes.size() / sizeof(float));
  if (!f.empty()) std::memcpy(f.data(), bytes.data(), bytes.size());
  return f;
}

}  // namespace

std::string PackPoints(const std::vector<GatherPoint>& points, size_t first, size_t count) {
  std::string out;
  out.reserve(count * 7 * sizeof(float));
  for (size_t i = first; i < first + count; ++i) {
    float v[7] = {points[i].position.x, points[i].position.y, points[i].position.z,
                  points[i].normal.x,   points[i].normal.y,   points[i].normal.z};
    std::memcpy(&v[6], &points[i].texel, sizeof(float));  // the texel id's bits
    AppendFloats(&out, v, 7);
  }
  return out;
}

absl::StatusOr<std::vector<GatherPoint>> UnpackPoints(const std::string& bytes) {
  auto f = Floats(bytes, 7, "gather.points");
  if (!f.ok()) return f.status();
  std::vector<GatherPoint> out(f->size() / 7);
  for (size_t i = 0; i < out.size(); ++i) {
    const float* v = f->data() + 7 * i;
    out[i].position = vec3(v[0], v[1], v[2]);
    out[i].normal = vec3(v[3], v[4], v[5]);
    std::memcpy(&out[i].texel, &v[6], sizeof(uint32_t));
    if (!IsFinite(out[i].position) || !IsFinite(out[i].normal))
      return absl::InvalidArgumentError(absl::StrCat("gather.points[", i, "] is not finite"));
  }
  return out;
}

std::string PackValues(const std::vector<GatherValue>& values) {
  std::string out;
  out.reserve(values.size() * 4 * sizeof(float));
  for (const GatherValue& g : values) {
    const float v[4] = {g.h.x, g.h.y, g.h.z, g.backface};
    AppendFloats(&out, v, 4);
  }
  return out;
}

absl::StatusOr<std::vector<GatherValue>> UnpackValues(const std::string& bytes, size_t expected) {
  auto f = Floats(bytes, 4, "gather result values");
  if (!f.ok()) return f.status();
  if (f->size() / 4 != expected)
    return absl::InvalidArgumentError(
        absl::StrCat("gather result has ", f->size() / 4, " values for ", expected, " points"));
  std::vector<GatherValue> out(expected);
  for (size_t i = 0; i < expected; ++i) {
    const float* v = f->data() + 4 * i;
    out[i].h = vec3(v[0], v[1], v[2]);
    out[i].backface = v[3];
  }
  return out;
}

std::string PackLightmap(const Lightmap& lm) {
  std::string out;
  const int32_t dims[3] = {lm.width, lm.height, lm.pages};
  out.append(reinterpret_cast<const char*>(dims), sizeof(dims));
  AppendFloats(&out, reinterpret_cast<const float*>(lm.texels.data()), lm.texels.size() * 3);
  return out;
}

absl::StatusOr<Lightmap> UnpackLightmap(const std::string& bytes) {
  int32_t dims[3];
  if (bytes.size() < sizeof(dims)) return absl::InvalidArgumentError("lightmap blob too short");
  std::memcpy(dims, bytes.data(), sizeof(dims));
  Lightmap lm;
  lm.width = dims[0];
  lm.height = dims[1];
  lm.pages = dims[2];
  // Texels the bytes hold, then the dimensions checked against it by division (their
  // product could overflow).
  const uint64_t rest = bytes.size() - sizeof(dims), texel_bytes = 3 * sizeof(float);
  const uint64_t n = rest / texel_bytes;
  const bool fits =
      lm.width > 0 && lm.height > 0 && lm.pages > 0 && rest % texel_bytes == 0 &&
      static_cast<uint64_t>(lm.width) <= n && static_cast<uint64_t>(lm.height) <= n / lm.width &&
      static_cast<uint64_t>(lm.pages) <= n / (static_cast<uint64_t>(lm.width) * lm.height) &&
      static_cast<uint64_t>(lm.width) * lm.height * lm.pages == n;
  if (!fits)
    return absl::InvalidArgumentError(absl::StrCat("lightmap blob: ", bytes.size(),
                                                   " bytes do not match ", lm.width, "x", lm.height,
                                                   "x", lm.pages, " texels"));
  lm.texels.resize(n);
  std::memcpy(lm.texels.data(), bytes.data() + sizeof(dims), n * 3 * sizeof(float));
  return lm;
}

radiosity::v1::TraceStatsMessage ToProto(const TraceStats& s) {
  radiosity::v1::TraceStatsMessage m;
  m.set_samples(s.samples);
  m.set_reflection_rays(s.reflection_rays);
  m.set_shadow_rays(s.shadow_rays);
  m.set_background_samples(s.background_samples);
  m.set_background_tiles(s.background_tiles);
  m.set_untraced_samples(s.untraced_samples);
  m.set_back_face_hits(s.back_face_hits);
  m.set_emitter_hits(s.emitter_hits);
  m.set_glossy_branches(s.glossy_branches);
  m.set_mirror_bounces(s.mirror_bounces);
  m.set_depth_limited(s.depth_limited);
  m.set_non_finite_samples(s.non_finite_samples);
  m.set_primary_back_faces(s.primary_back_faces);
  return m;
}

TraceStats FromProto(const radiosity::v1::TraceStatsMessage& m) {
  TraceStats s;
  s.samples = m.samples();
  s.reflection_rays = m.reflection_rays();
  s.shadow_rays = m.shadow_rays();
  s.background_samples = m.background_samples();
  s.background_tiles = m.background_tiles();
  s.untraced_samples = m.untraced_samples();
  s.back_face_hits = m.back_face_hits();
  s.emitter_hits = m.emitter_hits();
  s.glossy_branches = m.glossy_branches();
  s.mirror_bounces = m.mirror_bounces();
  s.depth_limited = m.depth_limited();
  s.non_finite_samples = m.non_finite_samples();
  s.primary_back_faces = m.primary_back_faces();
  return s;
}

radiosity::v1::TraceTileResult ToProto(const TileResult& r, double seconds) {
  radiosity::v1::TraceTileResult m;
  std::string rgb, var;
  AppendFloats(&rgb, reinterpret_cast<const float*>(r.rgb.data()), r.rgb.size() * 3);
  AppendFloats(&var, r.variance.data(), r.variance.size());
  m.set_rgb(std::move(rgb));
  m.set_variance(std::move(var));
  *m.mutable_stats() = ToProto(r.stats);
  m.set_seconds(seconds);
  return m;
}

absl::StatusOr<TileResult> FromProto(const radiosity::v1::TraceTileResult& m,
                                     const TileRect& rect) {
  // Tiles are at most 1024 x 1024 (trace.tile_size); anything else is not a tile.
  if (rect.width < 1 || rect.height < 1 || rect.width > 1024 || rect.height > 1024)
    return absl::InvalidArgumentError(
        absl::StrCat("tile ", rect.width, "x", rect.height, " is not in [1, 1024]²"));
  const size_t n = static_cast<size_t>(rect.width) * rect.height;
  if (m.rgb().size() != n * 3 * sizeof(float) || m.variance().size() != n * sizeof(float))
    return absl::InvalidArgumentError(absl::StrCat("tile result at ", rect.x0, ",", rect.y0,
                                                   ": wrong size for ", rect.width, "x",
                                                   rect.height, " pixels"));
  TileResult r;
  r.rect = rect;
  r.rgb.resize(n);
  r.variance.resize(n);
  std::memcpy(r.rgb.data(), m.rgb().data(), m.rgb().size());
  std::memcpy(r.variance.data(), m.variance().data(), m.variance().size());
  r.stats = FromProto(m.stats());
  return r;
}

absl::Status ValidateGatherResult(const std::string& payload, const std::string& result) {
  radiosity::v1::GatherTask task;
  if (!task.ParseFromString(payload))
    return absl::InvalidArgumentError("gather task does not parse");
  auto points = UnpackPoints(task.points());
  if (!points.ok()) return points.status();
  radiosity::v1::GatherResult r;
  if (!r.ParseFromString(result)) return absl::InvalidArgumentError("gather result does not parse");
  auto values = UnpackValues(r.values(), points->size());
  if (!values.ok()) return values.status();
  for (size_t i = 0; i < values->size(); ++i) {
    const GatherValue& v = (*values)[i];
    const bool h_ok = std::isfinite(v.h.r) && std::isfinite(v.h.g) && std::isfinite(v.h.b) &&
                      v.h.r >= 0 && v.h.g >= 0 && v.h.b >= 0;
    if (!h_ok || !(v.backface >= 0 && v.backface <= 1 + 1e-5f))
      return absl::InvalidArgumentError(absl::StrCat("gather result value ", i, " (H ", v.h.r, " ",
                                                     v.h.g, " ", v.h.b, ", back faces ", v.backface,
                                                     ") is not finite, negative or out of range"));
  }
  for (const int64_t c :
       {r.chunks_drawn(), r.chunks_culled(), r.chunks_coarse(), r.triangles_drawn(),
        r.triangles_hidden(), r.triangles_no_pixel(), r.hemicubes_rendered(), r.rows_kept(),
        r.rows_not_kept(), r.rows_applied(), r.transport_bytes(), r.transport_entries()})
    if (c < 0) return absl::InvalidArgumentError("gather result: a negative count");
  for (const double t : {r.capture_seconds(), r.capture_gl_seconds(), r.capture_row_seconds()})
    if (!(t >= 0 && std::isfinite(t)))
      return absl::InvalidArgumentError("gather result: a negative or non-finite time");
  return absl::OkStatus();
}

absl::Status ValidateTraceTileResult(const std::string& payload, const std::string& result) {
  radiosity::v1::TraceTileTask task;
  if (!task.ParseFromString(payload))
    return absl::InvalidArgumentError("trace tile task does not parse");
  radiosity::v1::TraceTileResult r;
  if (!r.ParseFromString(result))
    return absl::InvalidArgumentError("trace tile result does not parse");
  TileRect rect{task.x0(), task.y0(), task.width(), task.height()};
  auto tile = FromProto(r, rect);
  if (!tile.ok()) return tile.status();
  for (size_t i = 0; i < tile->rgb.size(); ++i) {
    const vec3& c = tile->rgb[i];
    const float var = tile->variance[i];
    if (!(std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b) && c.r >= 0 && c.g >= 0 &&
          c.b >= 0 && std::isfinite(var) && var >= 0))
      return absl::InvalidArgumentError(
          absl::StrCat("tile result pixel ", i, " is not finite or negative"));
  }
  if (!(std::isfinite(r.seconds()) && r.seconds() >= 0))
    return absl::InvalidArgumentError("tile result: a negative or non-finite time");
  return absl::OkStatus();
}

}  // namespace rad
