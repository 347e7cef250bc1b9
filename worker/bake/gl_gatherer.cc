#include "worker/bake/gl_gatherer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <functional>
#include <future>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/util/check.h"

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

size_t GlGatherer::AddVisibleDraws(const vec3& eye, const HemicubeFace& face, GLuint slot,
                                   std::vector<DrawCommand>* draws) {
  // Tolerated error per unit distance: lod_pixels pixels of the face's centre (2/N radians).
  const float max_slope = opt_.lod_pixels * 2.0f / static_cast<float>(opt_.hemicube_resolution);
  SelectLod(lod_, eye, face, near_, max_slope, opt_.cull, opt_.cull ? hidden_.get() : nullptr,
            &selection_);
  stats_.chunks_drawn += selection_.chunks_drawn;
  stats_.chunks_culled += selection_.chunks_culled;
  stats_.chunks_coarse += selection_.chunks_coarse;
  stats_.triangles_drawn += selection_.triangles;
  stats_.triangles_hidden += selection_.triangles_hidden;
  for (const LodSelection::Range& r : selection_.ranges)  // in indices
    draws->push_back(
        {static_cast<GLuint>(3 * r.count), 1, static_cast<GLuint>(3 * r.first), 0, slot});
  return selection_.ranges.size();
}

void GlGatherer::PlanBatch(const std::vector<GatherPoint>& points, const std::vector<size_t>& which,
                           size_t base, int count, BatchPlan* plan) {
  // The draws by the viewport they go to: face f of the scene at f, of the emitters alone at
  // 5 + f (the upper half). One multi-draw per viewport, so that the vertex shader need not
  // write gl_ViewportIndex (docs/baker.md "Gathering"). Faces never share a pixel, so the
  // order across viewports changes nothing; within a slot the runs keep their order.
  plan->count = count;
  plan->slots.clear();
  for (auto& v : plan->by_viewport) v.clear();
  for (int i = 0; i < count; ++i) {
    const GatherPoint& gp = points[which[base + i]];
    const vec3 eye = gp.position + offset_ * gp.normal;
    const auto faces = HemicubeFaces(gp.normal);
    hidden_->Begin(eye, gp.normal,
                   gp.texel < texel_part_.size() ? texel_part_[gp.texel] : int32_t{-1});
    for (int f = 0; f < 5; ++f) {
      const glm::mat4 m = FaceProjection(faces[f], near_);
      if (AddVisibleDraws(eye, faces[f], static_cast<GLuint>(plan->slots.size()),
                          &plan->by_viewport[f]) > 0)
        plan->slots.push_back(Slot{m, glm::vec4(eye, 0.0f), {i, 0}});
      if (emitter_half_) {
        const auto slot = static_cast<GLuint>(plan->slots.size());
        plan->slots.push_back(Slot{m, glm::vec4(eye, 0.0f), {i, 1}});
        plan->by_viewport[5 + f].push_back(
            {static_cast<GLuint>(emitter_count_), 1, static_cast<GLuint>(emitter_first_), 0, slot});
      }
    }
  }
  plan->commands.clear();
  for (int v = 0; v < kViewports; ++v) {
    plan->first_command[v] = plan->commands.size();
    plan->commands.insert(plan->commands.end(), plan->by_viewport[v].begin(),
                          plan->by_viewport[v].end());
  }
  plan->first_command[kViewports] = plan->commands.size();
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

void GlGatherer::DrawBatch(const BatchPlan& plan, bool capture) {
  const int n = opt_.hemicube_resolution;
  const std::vector<Slot>& slots = plan.slots;
  const std::vector<DrawCommand>& commands = plan.commands;
  Upload(&slot_buffer_, &slot_capacity_, slots.data(), slots.size() * sizeof(Slot));
  Upload(&indirect_, &command_capacity_, commands.data(), commands.size() * sizeof(DrawCommand));
  const GLuint fbo = capture ? capture_fbo_.get() : shade_fbo_.get();
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glDisable(GL_SCISSOR_TEST);
  const float depth_clear = 0.0f;
  glClearNamedFramebufferfv(fbo, GL_DEPTH, 0, &depth_clear);
  if (capture) {
    // The uv and albedo are read only where the code says a surface is seen.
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
    const auto draws = static_cast<GLsizei>(plan.first_command[v + 1] - plan.first_command[v]);
    if (draws == 0) continue;
    const int f = v % 5, half = v / 5;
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
  const int threads = static_cast<int>(std::min<size_t>(builders_.size(), n));
  if (threads <= 1) {
    for (size_t i = 0; i < n; ++i) f(i, 0);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      for (size_t i; (i = next.fetch_add(1)) < n;) f(i, t);
    });
  for (std::thread& t : pool) t.join();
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
