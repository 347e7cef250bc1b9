#include "worker/bake/gl_gatherer.h"

#include <algorithm>
#include <array>
#include <functional>
#include <future>

#include "absl/strings/str_cat.h"
#include "core/util/check.h"
#include "core/util/clock.h"

namespace rad {
namespace {

// Grows a dynamic buffer to hold `bytes` (contents not kept) and uploads `data`. Nothing to
// upload (a batch whose every face is hidden, with no emitter pass) touches nothing: GL has
// no buffers of size 0.
void Upload(gl::Buffer* buffer, size_t* capacity, const void* data, size_t bytes) {
  if (bytes == 0) return;
  if (bytes > *capacity || !*buffer) {
    *capacity = std::max(bytes, 2 * *capacity);
    *buffer = gl::CreateBuffer();
    glNamedBufferStorage(buffer->get(), static_cast<GLsizeiptr>(*capacity), nullptr,
                         GL_DYNAMIC_STORAGE_BIT);
  }
  glNamedBufferSubData(buffer->get(), 0, static_cast<GLsizeiptr>(bytes), data);
}

}  // namespace

absl::Status GlGatherer::SetLightmap(const Lightmap& h) {
  if (transport_) {
    // Rows are applied on the CPU; the hemicubes never sample H.
    lightmap_ = h;
    return absl::OkStatus();
  }
  if (h.width != lm_width_ || h.height != lm_height_ || h.pages != lm_pages_) {
    h_tex_ = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
    const GLuint tex = h_tex_.get();
    glTextureStorage3D(tex, 1, GL_RGBA32F, h.width, h.height, h.pages);
    glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTextureParameteri(tex, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTextureParameteri(tex, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    lm_width_ = h.width;
    lm_height_ = h.height;
    lm_pages_ = h.pages;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(h_tex_.get(), 0, 0, 0, 0, h.width, h.height, h.pages, GL_RGB, GL_FLOAT,
                      h.texels.data());
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    return absl::InternalError(
        absl::StrCat("GL error 0x", absl::Hex(e), " uploading the lightmap"));
  return absl::OkStatus();
}

bool GlGatherer::AddVisibleDraws(const vec3& eye, const HemicubeFace& face, int face_index,
                                 const glm::mat4& m, GLuint slot, PlanPart* part) {
  // Tolerated error per unit distance: lod_pixels pixels of the face's centre (2/N radians).
  const int n = opt_.hemicube_resolution;
  const float max_slope = opt_.lod_pixels * 2.0f / static_cast<float>(n);
  LodSelection& sel = part->selection;
  SelectLod(lod_, eye, face, near_, max_slope, opt_.cull, opt_.cull ? part->hidden.get() : nullptr,
            &sel);
  PlanCounts& counts = part->counts;
  counts.chunks_drawn += sel.chunks_drawn;
  counts.chunks_culled += sel.chunks_culled;
  counts.chunks_coarse += sel.chunks_coarse;
  counts.triangles_hidden += sel.triangles_hidden;
  // Of the selection, the triangles that may cover a pixel centre, into the share's index
  // stream as one draw; past the stream's limit (or without culling) the selection's ranges of
  // the static indices.
  std::vector<PlanPart::Draw>& draws = part->by_viewport[face_index];
  std::vector<uint32_t>& out = part->indices;
  if (!opt_.cull || out.size() + 3 * static_cast<size_t>(sel.triangles) > part->stream_limit) {
    for (const LodSelection::Range& r : sel.ranges)
      draws.push_back(
          {{static_cast<GLuint>(3 * r.count), 1, static_cast<GLuint>(3 * r.first), 0, slot},
           false});
    counts.triangles_drawn += sel.triangles;
    return !sel.ranges.empty();
  }
  const FacePixelTest pixels(m, eye, n, face.half ? n / 2 : n, near_);
  const size_t first = out.size();
  for (const LodSelection::Range& r : sel.ranges)
    for (int t = r.first; t < r.first + r.count; ++t) {
      const size_t c = 3 * static_cast<size_t>(t);
      if (!pixels.MayCover(&lod_.cull.corners[c])) continue;
      out.push_back(index_[c]);
      out.push_back(index_[c + 1]);
      out.push_back(index_[c + 2]);
    }
  const auto drawn = static_cast<int64_t>((out.size() - first) / 3);
  counts.triangles_drawn += drawn;
  counts.triangles_no_pixel += sel.triangles - drawn;
  if (drawn == 0) return false;
  draws.push_back({{static_cast<GLuint>(3 * drawn), 1, static_cast<GLuint>(first), 0, slot}, true});
  return true;
}

void GlGatherer::PlanShare(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                           size_t base, int begin, int end, PlanPart* part) {
  // The draws by the viewport they go to: face f of the scene at f, of the emitters alone at
  // 5 + f (the upper half, or the capture's emitter targets: the emitters' static indices).
  // One multi-draw per viewport, so that the vertex shader need not write gl_ViewportIndex
  // (docs/baker.md "Gathering").
  part->slots.clear();
  part->indices.clear();
  for (auto& v : part->by_viewport) v.clear();
  part->counts = PlanCounts{};
  for (int i = begin; i < end; ++i) {
    const GatherPoint& gp = points[which[base + i]];
    const vec3 eye = gp.position + offset_ * gp.normal;
    const auto faces = HemicubeFaces(gp.normal);
    part->hidden->Begin(eye, gp.normal,
                        gp.texel < texel_part_.size() ? texel_part_[gp.texel] : int32_t{-1});
    for (int f = 0; f < 5; ++f) {
      const glm::mat4 m = FaceProjection(faces[f], near_);
      if (AddVisibleDraws(eye, faces[f], f, m, static_cast<GLuint>(part->slots.size()), part))
        part->slots.push_back(Slot{m, glm::vec4(eye, 0.0f), {i, 0}});
      if (emitter_half_) {
        const auto slot = static_cast<GLuint>(part->slots.size());
        part->slots.push_back(Slot{m, glm::vec4(eye, 0.0f), {i, 1}});
        part->by_viewport[5 + f].push_back(
            {{static_cast<GLuint>(emitter_count_), 1, static_cast<GLuint>(emitter_first_), 0, slot},
             false});
      }
    }
  }
}

void GlGatherer::PlanBatch(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                           size_t base, int count, BatchPlan* plan) {
  const auto t0 = std::chrono::steady_clock::now();
  // Shares of at least 8 hemicubes, the last ones on this thread.
  const int shares = std::max(1, std::min(static_cast<int>(parts_.size()), count / 8));
  const size_t stream_limit =
      static_cast<size_t>(opt_.index_stream_bytes > 0 ? opt_.index_stream_bytes
                                                      : int64_t{32} << 20) /
      sizeof(uint32_t) / static_cast<size_t>(shares);
  std::vector<std::future<void>> helpers;
  for (int s = 0; s < shares; ++s) {
    parts_[static_cast<size_t>(s)].stream_limit = stream_limit;
    const int begin = count * s / shares, end = count * (s + 1) / shares;
    auto plan_share = [&, s, begin, end] {
      PlanShare(points, which, base, begin, end, &parts_[static_cast<size_t>(s)]);
    };
    if (s + 1 < shares)
      helpers.push_back(std::async(std::launch::async, plan_share));
    else
      plan_share();
  }
  for (auto& h : helpers) h.get();
  // Joined in hemicube order: each share's stream, slots and draws renumbered (streamed draws
  // after the static indices in the element buffer).
  plan->count = count;
  plan->slots.clear();
  plan->indices.clear();
  std::vector<GLuint> index_base(static_cast<size_t>(shares)),
      slot_base(static_cast<size_t>(shares));
  for (int s = 0; s < shares; ++s) {
    const PlanPart& part = parts_[static_cast<size_t>(s)];
    index_base[s] = static_cast<GLuint>(index_.size() + plan->indices.size());
    slot_base[s] = static_cast<GLuint>(plan->slots.size());
    plan->indices.insert(plan->indices.end(), part.indices.begin(), part.indices.end());
    plan->slots.insert(plan->slots.end(), part.slots.begin(), part.slots.end());
    const PlanCounts& c = part.counts;
    stats_.chunks_drawn += c.chunks_drawn;
    stats_.chunks_culled += c.chunks_culled;
    stats_.chunks_coarse += c.chunks_coarse;
    stats_.triangles_drawn += c.triangles_drawn;
    stats_.triangles_hidden += c.triangles_hidden;
    stats_.triangles_no_pixel += c.triangles_no_pixel;
  }
  plan->commands.clear();
  for (int v = 0; v < kViewports; ++v) {
    plan->first_command[v] = plan->commands.size();
    for (int s = 0; s < shares; ++s)
      for (const PlanPart::Draw& d : parts_[static_cast<size_t>(s)].by_viewport[v]) {
        DrawCommand command = d.command;
        if (d.streamed) command.first_index += index_base[s];
        command.base_instance += slot_base[s];
        plan->commands.push_back(command);
      }
  }
  plan->first_command[kViewports] = plan->commands.size();
  stats_.plan_seconds += SecondsSince(t0);
}

void GlGatherer::ForEachBatch(
    const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
    const std::function<void(size_t base, int count, const BatchPlan&)>& draw) {
  const size_t batch = static_cast<size_t>(opt_.batch_size);
  auto count_at = [&](size_t base) {
    return static_cast<int>(std::min(batch, which.size() - base));
  };
  if (which.empty()) return;
  PlanBatch(points, which, 0, count_at(0), &plans_[0]);
  for (size_t base = 0, b = 0; base < which.size(); base += batch, ++b) {
    const size_t next = base + batch;
    std::future<void> planned;
    if (next < which.size())
      planned = std::async(std::launch::async, [&, next, b] {
        PlanBatch(points, which, next, count_at(next), &plans_[(b + 1) % 2]);
      });
    draw(base, count_at(base), plans_[b % 2]);
    if (planned.valid()) planned.get();
  }
}

void GlGatherer::UploadStream(const std::vector<uint32_t>& stream) {
  const size_t fixed = index_.size();
  if (!elements_ || stream.size() > stream_capacity_) {
    // A new element buffer with room for at least twice the stream (the static indices copied
    // again: they are in the same buffer so that one multi-draw reads both).
    stream_capacity_ = std::max({stream.size(), 2 * stream_capacity_, size_t{1} << 16});
    elements_ = gl::CreateBuffer();
    glNamedBufferStorage(elements_.get(),
                         static_cast<GLsizeiptr>((fixed + stream_capacity_) * sizeof(uint32_t)),
                         nullptr, GL_DYNAMIC_STORAGE_BIT);
    glNamedBufferSubData(elements_.get(), 0, static_cast<GLsizeiptr>(fixed * sizeof(uint32_t)),
                         index_.data());
    glVertexArrayElementBuffer(vao_.get(), elements_.get());
  }
  if (!stream.empty())
    glNamedBufferSubData(elements_.get(), static_cast<GLintptr>(fixed * sizeof(uint32_t)),
                         static_cast<GLsizeiptr>(stream.size() * sizeof(uint32_t)), stream.data());
}

void GlGatherer::DrawBatch(const BatchPlan& plan, bool capture, int targets) {
  const int n = opt_.hemicube_resolution;
  const std::vector<Slot>& slots = plan.slots;
  const std::vector<DrawCommand>& commands = plan.commands;
  Upload(&slot_buffer_, &slot_capacity_, slots.data(), slots.size() * sizeof(Slot));
  Upload(&indirect_, &command_capacity_, commands.data(), commands.size() * sizeof(DrawCommand));
  UploadStream(plan.indices);
  const GLuint fbo = capture ? capture_targets_[targets].fbo.get() : shade_fbo_.get();
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glDisable(GL_SCISSOR_TEST);
  const float depth_clear = 0.0f;
  glClearNamedFramebufferfv(fbo, GL_DEPTH, 0, &depth_clear);
  if (capture) {
    // The fractions, corners and albedo are read only where the code says a surface is seen.
    const GLuint nothing[4] = {0, 0, 0, 0};
    glClearNamedFramebufferuiv(fbo, GL_COLOR, 1, nothing);
  } else {
    const float zero[4] = {0, 0, 0, 0};
    const vec3 sky = env_.Factor();  // uniform (a map needs capture mode)
    const float background[4] = {sky.r, sky.g, sky.b, 0};
    glClearNamedFramebufferfv(fbo, GL_COLOR, 0, background);
    glClearNamedFramebufferfv(fbo, GL_COLOR, 1, zero);
  }
  glEnable(GL_SCISSOR_TEST);
  glUseProgram(capture ? capture_prog_.get() : shade_prog_.get());
  glBindVertexArray(vao_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, material_ssbo_.get());
  glVertexArrayVertexBuffer(vao_.get(), 1, slot_buffer_.get(), 0, sizeof(Slot));
  glBindTextureUnit(0, albedo_tex_.get());
  if (!capture) glBindTextureUnit(1, h_tex_.get());
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
  glDisable(GL_CULL_FACE);
  glBindBuffer(GL_DRAW_INDIRECT_BUFFER, indirect_.get());
  for (int v = 0; v < kViewports; ++v) {
    if (capture && emitter_half_ && v == 5) {
      // The emitters alone, into their own codes: cleared (their depth too where they have
      // several materials). With one material every pixel they cover gets its code whatever
      // is in front, so there is no depth buffer to clear and test, and back faces (code 0,
      // as if not drawn) are culled.
      const GLuint emitter_fbo = capture_targets_[targets].emitter_fbo.get();
      glBindFramebuffer(GL_FRAMEBUFFER, emitter_fbo);
      glDisable(GL_SCISSOR_TEST);
      const GLuint nothing[4] = {0, 0, 0, 0};
      glClearNamedFramebufferuiv(emitter_fbo, GL_COLOR, 1, nothing);
      if (!one_emitter_material_) glClearNamedFramebufferfv(emitter_fbo, GL_DEPTH, 0, &depth_clear);
      glEnable(GL_SCISSOR_TEST);
      if (one_emitter_material_) {
        glEnable(GL_CULL_FACE);
        glCullFace(GL_BACK);
      }
    }
    const auto draws = static_cast<GLsizei>(plan.first_command[v + 1] - plan.first_command[v]);
    if (draws == 0) continue;
    const int f = v % 5, half = capture ? 0 : v / 5;  // capture: the emitters' own targets
    const int vx = f == 0 ? 0 : n + ((f - 1) / 2) * n;
    const int vy = (f == 0 ? 0 : ((f - 1) % 2) * (n / 2)) + half * n;
    const int vh = f == 0 ? n : n / 2;
    glViewport(vx, vy, n, vh);
    glScissor(vx, vy, n, vh);
    glMultiDrawElementsIndirect(
        GL_TRIANGLES, GL_UNSIGNED_INT,
        reinterpret_cast<const void*>(plan.first_command[v] * sizeof(DrawCommand)), draws, 0);
  }
  glBindBuffer(GL_DRAW_INDIRECT_BUFFER, 0);
  glDisable(GL_CULL_FACE);
  stats_.hemicubes += plan.count;
  ++stats_.batches;
}

void GlGatherer::ReduceBatch(int count, std::vector<double>* results) {
  glUseProgram(reduce_prog_.get());
  glBindTextureUnit(0, color_tex_.get());
  glBindTextureUnit(1, weight_tex_.get());
  glBindTextureUnit(2, emit_tex_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, result_ssbo_.get());
  glDispatchCompute(count, 1, 1);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  results->resize(static_cast<size_t>(count) * 12);
  glGetNamedBufferSubData(result_ssbo_.get(), 0,
                          static_cast<GLsizeiptr>(count) * 12 * sizeof(double), results->data());
}

absl::Status GlGatherer::Gather(const std::vector<GatherPoint>& points,
                                std::vector<GatherValue>* out) {
  out->assign(points.size(), GatherValue{});
  absl::Status st = transport_ ? GatherTransport(points, out) : GatherShaded(points, out);
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (!st.ok()) return st;
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    return absl::InternalError(absl::StrCat("GL error 0x", absl::Hex(e), " while gathering"));
  if (lights_) {
    lights_->Add(points, out);
    stats_.light_shadow_rays = lights_->shadow_rays();
  }
  return absl::OkStatus();
}

absl::Status GlGatherer::GatherShaded(const std::vector<GatherPoint>& points,
                                      std::vector<GatherValue>* out) {
  std::vector<size_t> all(points.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  std::vector<double> results;
  ForEachBatch(points, all, [&](size_t base, int count, const BatchPlan& plan) {
    DrawBatch(plan, /*capture=*/false);
    ReduceBatch(count, &results);
    for (int i = 0; i < count; ++i) {
      GatherValue& v = (*out)[base + i];
      const double* r = &results[12 * i];
      const GatherPoint& gp = points[base + i];
      const vec3 exact = stats_.analytic_direct ? direct_->At(gp) : vec3(0.0f);
      for (int c = 0; c < 3; ++c) {
        // As DirectTerm, kept in double up to the sum.
        const bool use_exact = stats_.analytic_direct && r[8 + c] > 0;
        const double direct = use_exact ? exact[c] * (r[4 + c] / r[8 + c]) : r[4 + c] / weight_sum_;
        v.h[c] = static_cast<float>(r[c] / weight_sum_ + direct);
      }
      v.backface = static_cast<float>(r[3] / weight_sum_);
    }
  });
  return absl::OkStatus();
}

void GlGatherer::ParallelFor(size_t n, const std::function<void(size_t, int)>& f) const {
  if (pool_ == nullptr || n <= 1) {
    for (size_t i = 0; i < n; ++i) f(i, 0);
    return;
  }
  pool_->Run(n, f);
}

void GlGatherer::ParallelFor(size_t n, const std::function<void(size_t)>& f) const {
  ParallelFor(n, [&](size_t i, int) { f(i); });
}

bool GlGatherer::ExactDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) {
  // Without the analytic emitter term (GlGathererOptions.analytic_direct off or too many
  // emitters) only the lights' part is known; the visibility found here is kept for the
  // gathers (lights_'s memo).
  if (!stats_.analytic_direct) {
    if (lights_ == nullptr) return false;
    out->assign(points.size(), vec3(0.0f));
    lights_->Add(points, out);
    return true;
  }
  return direct_->Evaluate(points, lights_.get(), out);
}

}  // namespace rad
