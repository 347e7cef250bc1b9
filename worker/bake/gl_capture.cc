// Transport mode of the hemicube gatherer (worker/bake/gl_gatherer.h): capture readback, the
// CPU reduction of a capture to the direct term and its row, and the gathers that apply rows.
#include <algorithm>
#include <future>

#include "core/util/clock.h"
#include "worker/bake/gl_gatherer.h"

namespace rad {
namespace {

constexpr uint32_t kBackFace = 0xffffffffu;

}  // namespace

void GlGatherer::ReadCapture(int count, CaptureBuffers* b) {
  const int n = opt_.hemicube_resolution;
  const size_t px = static_cast<size_t>(3 * n) * n * count;  // scene half, all layers
  // Codes of both halves when the emitter-only half was drawn (layer by layer: the scene
  // half's rows, then the emitters').
  const int code_rows = emitter_half_ ? 2 * n : n;
  b->code.resize(px * code_rows / n);
  glGetTextureSubImage(code_tex_.get(), 0, 0, 0, 0, 3 * n, code_rows, count, GL_RED_INTEGER,
                       GL_UNSIGNED_INT, static_cast<GLsizei>(b->code.size() * sizeof(uint32_t)),
                       b->code.data());
  b->uv.resize(px * 2);
  glGetTextureSubImage(uv_tex_.get(), 0, 0, 0, 0, 3 * n, n, count, GL_RG, GL_FLOAT,
                       static_cast<GLsizei>(b->uv.size() * sizeof(float)), b->uv.data());
  if (textured_) {
    b->albedo.resize(px * 4);
    glGetTextureSubImage(albedo_out_tex_.get(), 0, 0, 0, 0, 3 * n, n, count, GL_RGBA, GL_FLOAT,
                         static_cast<GLsizei>(b->albedo.size() * sizeof(float)), b->albedo.data());
  }
}

void GlGatherer::BuildRow(const CaptureBuffers& b, int k, TransportRowBuilder* builder,
                          double* r) const {
  const int n = opt_.hemicube_resolution;
  const size_t per = static_cast<size_t>(3 * n) * n;
  builder->Clear();
  std::fill(r, r + 12, 0.0);
  const uint32_t* code = b.code.data() + static_cast<size_t>(k) * per * (emitter_half_ ? 2 : 1);
  const float* uv = b.uv.data() + static_cast<size_t>(k) * per * 2;
  const float* alb = textured_ ? b.albedo.data() + static_cast<size_t>(k) * per * 4 : nullptr;
  for (size_t p = 0; p < per; ++p) {
    const uint32_t c = code[p];
    if (c == 0) continue;  // nothing
    const double w = weights_[p];
    if (c == kBackFace) {
      r[3] += w;
      continue;
    }
    const uint32_t page = (c - 1) % 256, mat = (c - 1) / 256;
    const vec3& ke = mat_ke_[mat];
    if (ke != vec3(0.0f))
      for (int ch = 0; ch < 3; ++ch) r[4 + ch] += w * ke[ch];
    const double wp = w / weight_sum_;
    const vec2 at(uv[2 * p], uv[2 * p + 1]);
    if (alb && mat_textured_[mat]) {
      const dvec3 albedo(alb[4 * p], alb[4 * p + 1], alb[4 * p + 2]);
      if (albedo != dvec3(0.0)) builder->AddRgbSample(static_cast<int>(page), at, albedo * wp);
    } else if (mat_kd_[mat] != vec3(0.0f)) {
      builder->AddSample(static_cast<int>(page), at, wp, static_cast<int>(mat), mat_kd_[mat]);
    }
  }
  if (!emitter_half_) return;
  // The emitters alone: the unoccluded emitter radiance of the direct term's visibility.
  for (size_t p = 0; p < per; ++p) {
    const uint32_t c = code[per + p];
    if (c == 0) continue;
    const vec3& ke = mat_ke_[(c - 1) / 256];
    for (int ch = 0; ch < 3; ++ch) r[8 + ch] += static_cast<double>(weights_[p]) * ke[ch];
  }
}

void GlGatherer::CompleteCapture(const std::vector<GatherPoint>& points,
                                 const std::vector<size_t>& which, size_t base, int count,
                                 const CaptureBuffers& buffers, std::vector<GatherValue>* out) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<TransportRow>& rows = capture_rows_;
  rows.resize(count);  // capacity reused from batch to batch
  std::vector<vec3> constant(count);
  std::vector<float> backface(count);
  ParallelFor(static_cast<size_t>(count), [&](size_t k, int thread) {
    double r[12];
    BuildRow(buffers, static_cast<int>(k), builders_[thread].get(), r);
    constant[k] = DirectTerm(points[which[base + k]], r);
    backface[k] = static_cast<float>(r[3] / weight_sum_);
    rows[k].Assign(builders_[thread]->Finish());
    (*out)[which[base + k]] = ApplyTransport(constant[k], backface[k], rows[k].view(), lightmap_);
  });
  // Which rows are kept is decided in point order; the copies run on all cores.
  std::vector<uint8_t> keep(count, 0);
  for (int k = 0; k < count; ++k) {
    const uint32_t id = points[which[base + k]].texel;
    keep[k] = id != GatherPoint::kNoTexel && id < atlas_texels_ &&
              store_->Reserve(id, constant[k], backface[k], rows[k].view());
    ++(keep[k] ? stats_.rows_kept : stats_.rows_not_kept);
  }
  ParallelFor(static_cast<size_t>(count), [&](size_t k) {
    if (keep[k]) store_->Fill(points[which[base + k]].texel, rows[k].view());
  });
  stats_.capture_row_seconds += SecondsSince(t0);
}

absl::Status GlGatherer::GatherTransport(const std::vector<GatherPoint>& points,
                                         std::vector<GatherValue>* out) {
  // Kept rows: no rendering. The others are captured (rendered once) and their fresh rows
  // applied the same way, then kept while the budget allows (in point order, so which rows
  // are kept does not depend on threads).
  std::vector<size_t> capture, kept;
  for (size_t i = 0; i < points.size(); ++i) {
    const uint32_t id = points[i].texel;
    (id != GatherPoint::kNoTexel && store_->Has(id) ? kept : capture).push_back(i);
  }
  ParallelFor(kept.size(),
              [&](size_t k) { (*out)[kept[k]] = store_->Apply(points[kept[k]].texel, lightmap_); });
  stats_.rows_applied += static_cast<int64_t>(kept.size());
  // The GL thread draws and reads batch b while the cores complete batch b - 1.
  const auto t_capture = std::chrono::steady_clock::now();
  std::future<void> pending;
  for (size_t base = 0, b = 0; base < capture.size(); base += opt_.batch_size, ++b) {
    const int count = static_cast<int>(std::min<size_t>(opt_.batch_size, capture.size() - base));
    CaptureBuffers* buffers = &capture_buffers_[b % 2];
    const auto t0 = std::chrono::steady_clock::now();
    DrawBatch(points, capture, base, count, /*capture=*/true);
    ReadCapture(count, buffers);
    stats_.capture_gl_seconds += SecondsSince(t0);
    if (pending.valid()) pending.get();
    pending = std::async(std::launch::async, [this, &points, &capture, base, count, buffers, out] {
      CompleteCapture(points, capture, base, count, *buffers, out);
    });
  }
  if (pending.valid()) pending.get();
  if (!capture.empty()) stats_.capture_seconds += SecondsSince(t_capture);
  stats_.transport_bytes = store_->bytes();
  stats_.transport_entries = store_->entries();
  return absl::OkStatus();
}

}  // namespace rad
