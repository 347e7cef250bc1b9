// Transport mode of the hemicube gatherer (worker/bake/gl_gatherer.h): capture readback, the
// CPU reduction of a capture to the direct term and its row, and the gathers that apply rows.
#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <optional>

#include "absl/strings/str_cat.h"
#include "core/util/clock.h"
#include "worker/bake/gl_gatherer.h"

namespace rad {
void GlGatherer::ReadCapture(int count, int targets, CaptureBuffers* b) {
  const CaptureTargets& t = capture_targets_[targets];
  const int n = opt_.hemicube_resolution;
  const size_t px = static_cast<size_t>(3 * n) * n * count;  // scene half, all layers
  // `rows` rows of each layer of `texture`, `values` a pixel, into `v`.
  auto read = [&](const gl::Texture& texture, int rows, GLenum format, GLenum type, size_t values,
                  auto* v) {
    v->resize(px / n * rows * values);
    glGetTextureSubImage(texture.get(), 0, 0, 0, 0, 3 * n, rows, count, format, type,
                         static_cast<GLsizei>(v->size() * sizeof(v->front())), v->data());
  };
  auto codes = [&](const gl::Texture& texture, auto* c8, auto* c16, auto* c32) {
    if (code_bytes_ == 1) {
      read(texture, n, GL_RED_INTEGER, GL_UNSIGNED_BYTE, 1, c8);
    } else if (code_bytes_ == 2) {
      read(texture, n, GL_RED_INTEGER, GL_UNSIGNED_SHORT, 1, c16);
    } else {
      read(texture, n, GL_RED_INTEGER, GL_UNSIGNED_INT, 1, c32);
    }
  };
  codes(t.code, &b->code8, &b->code16, &b->code);
  if (emitter_half_) codes(t.emitter_code, &b->emitter_code8, &b->emitter_code16, &b->emitter_code);
  read(t.fraction, n, GL_RG, GL_FLOAT, 2, &b->fraction);
  read(t.corner, n, GL_RED_INTEGER, GL_UNSIGNED_INT, 1, &b->corner);
  if (textured_) read(t.albedo, n, GL_RGBA, GL_FLOAT, 4, &b->albedo);
}

void GlGatherer::BuildRow(const CaptureBuffers& b, int k, const GatherPoint& point,
                          TransportRowBuilder* builder) const {
  if (code_bytes_ == 1) {
    BuildRowOf(b.code8.data(), b.emitter_code8.data(), b, k, point, builder);
  } else if (code_bytes_ == 2) {
    BuildRowOf(b.code16.data(), b.emitter_code16.data(), b, k, point, builder);
  } else {
    BuildRowOf(b.code.data(), b.emitter_code.data(), b, k, point, builder);
  }
}

template <typename Code>
void GlGatherer::BuildRowOf(const Code* codes, const Code* emitter_codes, const CaptureBuffers& b,
                            int k, const GatherPoint& point, TransportRowBuilder* builder) const {
  constexpr Code kBackFace = static_cast<Code>(~Code{0});
  const int n = opt_.hemicube_resolution;
  const size_t per = static_cast<size_t>(3 * n) * n;
  builder->Clear();
  const Code* code = codes + static_cast<size_t>(k) * per;
  const float* fraction = b.fraction.data() + static_cast<size_t>(k) * per * 2;
  const uint32_t* corner = b.corner.data() + static_cast<size_t>(k) * per;
  const float* alb = textured_ ? b.albedo.data() + static_cast<size_t>(k) * per * 4 : nullptr;
  const bool map = env_.kind == Environment::Kind::kMap;
  std::array<HemicubeFace, 5> faces;
  if (map) faces = HemicubeFaces(point.normal);
  TransportRowBuilder::Samples samples(builder);
  // The sky's and back faces' sums in locals (registers), added once: the same sums (the
  // builder's start at 0).
  dvec3 sky(0.0);
  double backface = 0;
  // In locals: the members would be reloaded after every store to the builder's sums.
  const double* unit = unit_weights_.data();
  const uint8_t* kind = mat_kind_.data();
  const size_t materials = mat_kind_.size();
  for (size_t p = 0; p < per; ++p) {
    const uint32_t c = code[p];
    const double w = unit[p];
    if (c == 0) {  // no geometry: the sky
      sky += map ? w * dvec3(env_.Basis(glm::normalize(HemicubePixelDirection(faces, n, p))))
                 : dvec3(w);
      continue;
    }
    if (c == kBackFace) {
      backface += w;
      continue;
    }
    const uint32_t mat = c - 1;
    RAD_CHECK_LT(mat, materials);
    const uint8_t what = kind[mat];
    const TransportRowBuilder::Corner at{corner[p], fraction[2 * p], fraction[2 * p + 1]};
    if (what == 0) [[likely]] {  // neither emissive, black nor textured
      samples.Add(at, w, static_cast<int>(mat));
      continue;
    }
    if (what & kMatEmissive) builder->AddEmitterPixel(static_cast<int>(mat), w, false);
    if (what & kMatTextured) {
      const dvec3 albedo(alb[4 * p], alb[4 * p + 1], alb[4 * p + 2]);
      if (albedo != dvec3(0.0)) builder->AddRgbSample(at, albedo * w);
    } else if (!(what & kMatBlack)) {
      samples.Add(at, w, static_cast<int>(mat));
    }
  }
  builder->AddSky(sky);
  builder->AddBackface(backface);
  if (emitter_half_) {
    // The emitters alone: the unoccluded emitter weight of the direct term's visibility. Most
    // of the half is empty: 16 bytes of codes at a time are skipped where all are 0 (the same
    // pixels added in the same order).
    const Code* emitters = emitter_codes + static_cast<size_t>(k) * per;
    auto add = [&](size_t p) {
      if (const uint32_t c = emitters[p]; c != 0)
        builder->AddEmitterPixel(static_cast<int>(c - 1), unit[p], true);
    };
    constexpr size_t kStep = 16 / sizeof(Code);
    size_t p = 0;
    for (; p + kStep <= per; p += kStep) {
      uint64_t w[2];
      std::memcpy(w, emitters + p, sizeof w);
      if ((w[0] | w[1]) != 0)
        for (size_t q = p; q < p + kStep; ++q) add(q);
    }
    for (; p < per; ++p) add(p);
  }
  if (stats_.analytic_direct) {
    thread_local std::vector<double> ff;
    direct_->FormFactors(point, &ff);
    for (size_t i = 0; i < ff.size(); ++i)
      if (ff[i] > 0) builder->AddFormFactor(static_cast<int>(direct_->emitter_material(i)), ff[i]);
  }
}

void GlGatherer::KeepRows(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                          const CapturedBatch& batch,
                          std::chrono::steady_clock::time_point* busy_until) {
  const std::vector<TransportRow>& rows = capture_rows_[batch.slot];
  for (int k = 0; k < batch.count; ++k) {
    const uint32_t id = points[which[batch.base + k]].texel;
    const bool keep =
        id != GatherPoint::kNoTexel && id < atlas_texels_ && store_->Reserve(id, rows[k].view());
    if (keep) store_->Fill(id, rows[k].view());
    ++(keep ? stats_.rows_kept : stats_.rows_not_kept);
  }
  const auto now = std::chrono::steady_clock::now();
  stats_.capture_row_seconds +=
      std::chrono::duration<double>(now - std::max(batch.submitted, *busy_until)).count();
  *busy_until = now;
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
  store_->ExpectRows(static_cast<int64_t>(capture.size()));  // its memory touched in idle time
  ParallelFor(kept.size(),
              [&](size_t k) { (*out)[kept[k]] = store_->Apply(points[kept[k]].texel, lightmap_); });
  stats_.rows_applied += static_cast<int64_t>(kept.size());
  // The GL thread sets batch b up (draws it into one set of targets), then reads batch b - 1
  // back from the other set while llvmpipe's threads rasterise b, and hands its rows to the
  // pool, whose threads go from one batch's rows to the next without waiting (another thread
  // plans batch b + 1: ForEachBatch). The pool thread that builds a batch's last row keeps
  // the batch's rows, batches in order (`flight`); batch b - 1 is read into the buffers and
  // rows of batch b - 3 once those are kept.
  const auto t_capture = std::chrono::steady_clock::now();
  struct Flight {
    std::mutex mu;
    std::condition_variable cv;
    std::vector<CapturedBatch> batches;  // read back, in order
    std::vector<char> built;             // per batch: its rows built
    size_t kept = 0;                     // batches kept
    bool keeping = false;                // a pool thread is keeping rows
    std::chrono::steady_clock::time_point busy_until;
  } flight;
  // Batch j's rows built: keep every batch whose turn it is, unless a thread already does.
  auto built = [&](size_t j) {
    std::unique_lock<std::mutex> lock(flight.mu);
    flight.built[j] = 1;
    if (flight.keeping) return;
    flight.keeping = true;
    while (flight.kept < flight.built.size() && flight.built[flight.kept]) {
      const CapturedBatch batch = flight.batches[flight.kept];
      lock.unlock();
      KeepRows(points, capture, batch, &flight.busy_until);
      lock.lock();
      ++flight.kept;
    }
    flight.keeping = false;
    flight.cv.notify_all();
  };
  struct Drawn {
    size_t base;
    int count, targets;
  };
  std::optional<Drawn> drawn;
  const TransportMaterials& materials = store_->materials();
  // Reads batch `d` back (GL waits for its drawing, not for the batch drawn after it into the
  // other targets: llvmpipe waits on the scenes that use the texture read) and hands it to
  // the pool.
  auto complete = [&](const Drawn& d) {
    const auto t0 = std::chrono::steady_clock::now();
    size_t j;
    {
      std::unique_lock<std::mutex> lock(flight.mu);
      j = flight.batches.size();
      flight.cv.wait(lock, [&] { return flight.kept + 2 > j; });  // slot j % 2 is free
    }
    const int slot = static_cast<int>(j % 2);
    CaptureBuffers* buffers = &capture_buffers_[slot];
    ReadCapture(d.count, d.targets, buffers);
    std::vector<TransportRow>* rows = &capture_rows_[slot];
    rows->resize(d.count);  // capacity reused from batch to batch
    stats_.capture_gl_seconds += SecondsSince(t0);
    {
      std::lock_guard<std::mutex> lock(flight.mu);
      flight.batches.push_back({d.base, d.count, slot, std::chrono::steady_clock::now()});
      flight.built.push_back(0);
    }
    pool_->Submit(
        static_cast<size_t>(d.count),
        [this, &points, &capture, &materials, d, buffers, rows, out](size_t k, int thread) {
          const size_t i = capture[d.base + k];
          BuildRow(*buffers, static_cast<int>(k), points[i], builders_[thread].get());
          // The row, and its value (as ApplyTransport on it) summed as it is packed.
          builders_[thread]->FinishInto(&(*rows)[k], &lightmap_, &materials, &(*out)[i]);
        },
        [&built, j] { built(j); });
  };
  int targets = 0;
  ForEachBatch(points, capture, [&](size_t base, int count, const BatchPlan& plan) {
    const auto t0 = std::chrono::steady_clock::now();
    DrawBatch(plan, /*capture=*/true, targets);
    const Drawn now{base, count, targets};
    glFlush();  // rasterise it while the previous batch is read back
    stats_.capture_gl_seconds += SecondsSince(t0);
    if (drawn) complete(*drawn);
    drawn = now;
    targets ^= 1;
  });
  if (drawn) complete(*drawn);
  {
    std::unique_lock<std::mutex> lock(flight.mu);
    flight.cv.wait(lock, [&] { return flight.kept == flight.batches.size() && !flight.keeping; });
  }
  store_->ExpectRows(0);
  if (!capture.empty()) stats_.capture_seconds += SecondsSince(t_capture);
  stats_.transport_bytes = store_->bytes();
  stats_.transport_entries = store_->entries();
  return absl::OkStatus();
}

absl::Status GlGatherer::Relight(const Scene& scene) {
  if (!transport_)
    return absl::FailedPreconditionError("relight: this gatherer keeps no transport rows");
  if (scene.materials.size() != mat_kind_.size())
    return absl::FailedPreconditionError(absl::StrCat("relight: the scene has ",
                                                      scene.materials.size(),
                                                      " materials, the rows ", mat_kind_.size()));
  for (size_t m = 0; m < scene.materials.size(); ++m) {
    const Material& mat = scene.materials[m];
    if (MatKind(mat) != mat_kind_[m])
      return absl::FailedPreconditionError(
          absl::StrCat("relight: material ", m, " '", mat.name,
                       "' changed whether it emits, is black or is textured"));
    if ((mat_kind_[m] & kMatTextured) && mat.kd != store_->materials().kd[m])
      return absl::FailedPreconditionError(absl::StrCat(
          "relight: textured material ", m, " '", mat.name, "' changed its Kd (in its rows)"));
  }
  // Same emitting triangles (the geometry and the emissive set are unchanged), new Ke.
  const Environment& env = scene.environment;
  if ((env.kind == Environment::Kind::kMap) != (env_.kind == Environment::Kind::kMap) ||
      (env_.map && env.map && env_.map->texels != env.map->texels))
    return absl::FailedPreconditionError("relight: the environment map changed (in the rows)");
  direct_ = std::make_unique<AnalyticDirectLight>(scene, opt_.max_analytic_emitters);
  env_ = env;
  store_->SetMaterials(TransportMaterials::Of(scene));
  if (scene.lights.empty()) {
    lights_.reset();
  } else if (lights_) {
    lights_->SetLights(scene.lights);
  } else {
    lights_ = PunctualDirect::Create(scene, atlas_texels_);
  }
  return absl::OkStatus();
}

}  // namespace rad
