#include "worker/bake/gl_gatherer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/scene/job_spec.h"
#include "core/util/check.h"
#include "core/util/sysinfo.h"
#include "worker/bake/gl_shaders.h"

namespace rad {
namespace {

using gl_shaders::kFragmentShader;
using gl_shaders::kReduceShader;
using gl_shaders::kVertexShader;

constexpr int kChunkTriangles = 128;
constexpr int kGroupChunks = 32;

struct Vertex {
  float pos[3];
  float uv0[2];
  float lm[3];
  float material;
};

absl::StatusOr<gl::Shader> Compile(GLenum type, const char* src) {
  gl::Shader s(glCreateShader(type));
  glShaderSource(s.get(), 1, &src, nullptr);
  glCompileShader(s.get());
  GLint ok = 0;
  glGetShaderiv(s.get(), GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s.get(), sizeof(log), nullptr, log);
    return absl::InternalError(absl::StrCat("GL shader compile failed: ", log));
  }
  return s;
}

absl::StatusOr<gl::Program> Link(std::initializer_list<std::pair<GLenum, const char*>> stages) {
  gl::Program p(glCreateProgram());
  std::vector<gl::Shader> shaders;
  for (auto [type, src] : stages) {
    auto s = Compile(type, src);
    if (!s.ok()) return s.status();
    glAttachShader(p.get(), s->get());
    shaders.push_back(*std::move(s));
  }
  glLinkProgram(p.get());
  GLint ok = 0;
  glGetProgramiv(p.get(), GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(p.get(), sizeof(log), nullptr, log);
    return absl::InternalError(absl::StrCat("GL program link failed: ", log));
  }
  return p;
}

}  // namespace

GlGathererOptions GlGathererOptions::ForBake(const BakeSettings& bake) {
  GlGathererOptions o;
  o.hemicube_resolution = bake.hemicube_resolution;
  o.batch_size = bake.batch_size;
  o.transport = bake.transport_memory_mb > 0;
  o.transport_memory_bytes = static_cast<int64_t>(bake.transport_memory_mb) << 20;
  return o;
}

absl::StatusOr<std::unique_ptr<GlGatherer>> GlGatherer::Create(const Scene& scene,
                                                               const Atlas& atlas,
                                                               const GlGathererOptions& options) {
  RAD_CHECK_EQ(options.hemicube_resolution % 2, 0);
  std::unique_ptr<GlGatherer> g(new GlGatherer());
  g->opt_ = options;
  g->renderer_ = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const float diag = std::max(scene.bounds.Diagonal(), 1e-30f);
  g->offset_ = static_cast<float>(options.offset_fraction * diag);
  g->near_ = static_cast<float>(options.near_fraction * diag);
  const int n = options.hemicube_resolution;
  GLint max_layers = 0, max_size = 0;
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (3 * n > max_size)
    return absl::InvalidArgumentError(
        absl::StrCat("bake.hemicube_resolution=", n, ": over this GL's texture size"));
  g->opt_.batch_size =
      std::clamp(options.batch_size > 0 ? options.batch_size : DefaultBatchSize(n), 1, max_layers);
  g->direct_ = std::make_unique<AnalyticDirectLight>(scene, options.max_analytic_emitters);
  g->stats_.analytic_direct = options.analytic_direct && g->direct_->enabled();
  g->UploadGeometry(scene, atlas);
  g->UploadMaterials(scene);
  g->UploadWeights();
  // The capture encodes page and material in one float (exact below 2^24).
  g->transport_ = options.transport && atlas.page_count < 256 && scene.materials.size() < 65536;
  g->stats_.transport = g->transport_;
  if (g->transport_) {
    g->atlas_texels_ = atlas.texels.size();
    g->store_ =
        std::make_unique<TransportStore>(atlas.texels.size(), options.transport_memory_bytes);
    // One row builder per thread (the GL calls stay on this thread; rows build on all cores).
    for (int t = 0; t < UsableCores(); ++t)
      g->builders_.push_back(std::make_unique<TransportRowBuilder>(std::max(1, atlas.page_width),
                                                                   std::max(1, atlas.page_height),
                                                                   std::max(1, atlas.page_count)));
    for (const Material& m : scene.materials) {
      g->mat_kd_.push_back(m.kd);
      g->mat_textured_.push_back(m.kd_texture >= 0);
      g->textured_ |= m.kd_texture >= 0;
    }
  }
  g->CreateTargets();
  if (auto st = g->CompilePrograms(); !st.ok()) return st;
  // A zero lightmap until the first SetLightmap.
  Lightmap zero;
  zero.width = std::max(1, atlas.page_width);
  zero.height = std::max(1, atlas.page_height);
  zero.pages = std::max(1, atlas.page_count);
  zero.texels.assign(static_cast<size_t>(zero.width) * zero.height * zero.pages, vec3(0.0f));
  if (auto st = g->SetLightmap(zero); !st.ok()) return st;
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    return absl::InternalError(absl::StrCat("GL error 0x", absl::Hex(e), " during set-up"));
  return g;
}

// Triangles in Morton order in culling chunks, then the emitters again as one range for the
// emitter-only pass.
void GlGatherer::UploadGeometry(const Scene& scene, const Atlas& atlas) {
  chunks_ = BuildTriangleChunks(scene, kChunkTriangles, kGroupChunks);
  const size_t ntri = scene.TriangleCount();
  std::vector<Vertex> verts(3 * ntri);
  for (size_t i = 0; i < ntri; ++i) {
    const uint32_t t = chunks_.order[i];
    for (int k = 0; k < 3; ++k) {
      Vertex& v = verts[3 * i + k];
      const vec3& p = scene.positions[3 * t + k];
      std::memcpy(v.pos, &p, sizeof(v.pos));
      v.uv0[0] = scene.uv0[3 * t + k].x;
      v.uv0[1] = scene.uv0[3 * t + k].y;
      v.lm[0] = atlas.uv1[3 * t + k].x;
      v.lm[1] = atlas.uv1[3 * t + k].y;
      v.lm[2] = static_cast<float>(atlas.triangle_page[t]);
      v.material = static_cast<float>(scene.material[t]);
    }
  }
  emitter_first_ = static_cast<int>(verts.size());
  for (size_t t = 0; t < ntri; ++t) {
    const Material& m = scene.materials[scene.material[t]];
    if (!m.Emissive()) continue;
    for (int k = 0; k < 3; ++k) {
      Vertex v{};
      std::memcpy(v.pos, &scene.positions[3 * t + k], sizeof(v.pos));
      v.material = static_cast<float>(scene.material[t]);
      verts.push_back(v);
    }
  }
  emitter_count_ = static_cast<int>(verts.size()) - emitter_first_;
  vbo_ = gl::CreateBuffer();
  glNamedBufferStorage(vbo_.get(), static_cast<GLsizeiptr>(verts.size() * sizeof(Vertex)),
                       verts.data(), 0);
  vao_ = gl::CreateVertexArray();
  glVertexArrayVertexBuffer(vao_.get(), 0, vbo_.get(), 0, sizeof(Vertex));
  const GLuint sizes[4] = {3, 2, 3, 1};
  const GLuint offsets[4] = {offsetof(Vertex, pos), offsetof(Vertex, uv0), offsetof(Vertex, lm),
                             offsetof(Vertex, material)};
  for (GLuint a = 0; a < 4; ++a) {
    glEnableVertexArrayAttrib(vao_.get(), a);
    glVertexArrayAttribFormat(vao_.get(), a, sizes[a], GL_FLOAT, GL_FALSE, offsets[a]);
    glVertexArrayAttribBinding(vao_.get(), a, 0);
  }
}

// Materials (kd + texture layer, ke) and the albedo textures resampled to one array.
void GlGatherer::UploadMaterials(const Scene& scene) {
  std::vector<vec4> mats;
  for (const Material& m : scene.materials) {
    mats.emplace_back(m.kd, m.kd_texture >= 0 ? static_cast<float>(m.kd_texture) : -1.0f);
    mats.emplace_back(m.ke, 0.0f);
  }
  material_ssbo_ = gl::CreateBuffer();
  glNamedBufferStorage(material_ssbo_.get(), static_cast<GLsizeiptr>(mats.size() * sizeof(vec4)),
                       mats.data(), 0);
  const int ts = opt_.albedo_texture_size;
  const int layers = std::max<int>(1, static_cast<int>(scene.textures.size()));
  const int levels = 1 + static_cast<int>(std::floor(std::log2(ts)));
  albedo_tex_ = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
  const GLuint tex = albedo_tex_.get();
  glTextureStorage3D(tex, levels, GL_RGBA16F, ts, ts, layers);
  std::vector<vec4> px(static_cast<size_t>(ts) * ts, vec4(1.0f));
  for (int l = 0; l < static_cast<int>(scene.textures.size()); ++l) {
    for (int y = 0; y < ts; ++y)
      for (int x = 0; x < ts; ++x)
        px[static_cast<size_t>(y) * ts + x] =
            vec4(scene.textures[l].Sample(vec2((x + 0.5f) / ts, (y + 0.5f) / ts)), 1.0f);
    glTextureSubImage3D(tex, 0, 0, 0, l, ts, ts, 1, GL_RGBA, GL_FLOAT, px.data());
  }
  if (scene.textures.empty())
    glTextureSubImage3D(tex, 0, 0, 0, 0, ts, ts, 1, GL_RGBA, GL_FLOAT, px.data());
  glGenerateTextureMipmap(tex);
  glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_T, GL_REPEAT);
}

// The weight map (core/bake/hemicube.h): its float sum is divided out after the reduction.
void GlGatherer::UploadWeights() {
  const HemicubeWeights w = MakeHemicubeWeights(opt_.hemicube_resolution);
  weight_sum_ = w.float_sum;
  weights_ = w.weights;
  weight_tex_ = gl::CreateTexture(GL_TEXTURE_2D);
  glTextureStorage2D(weight_tex_.get(), 1, GL_R32F, w.width, w.height);
  glTextureSubImage2D(weight_tex_.get(), 0, 0, 0, w.width, w.height, GL_RED, GL_FLOAT,
                      w.weights.data());
}

// Render targets: one layer per hemicube of the batch (3N x 2N: the scene in the lower
// half, the emitters alone in the upper half), and the reduction's result buffer.
void GlGatherer::CreateTargets() {
  const int n = opt_.hemicube_resolution, w = 3 * n;
  color_tex_ = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(color_tex_.get(), 1, GL_RGBA32F, w, 2 * n, opt_.batch_size);
  emit_tex_ = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(emit_tex_.get(), 1, GL_RGBA32F, w, 2 * n, opt_.batch_size);
  depth_tex_ = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(depth_tex_.get(), 1, GL_DEPTH_COMPONENT32F, w, 2 * n, opt_.batch_size);
  if (transport_ && textured_) {
    albedo_out_tex_ = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
    glTextureStorage3D(albedo_out_tex_.get(), 1, GL_RGBA32F, w, 2 * n, opt_.batch_size);
  }
  fbo_ = gl::CreateFramebuffer();
  const GLenum draw_buffers[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glNamedFramebufferDrawBuffers(fbo_.get(), 2, draw_buffers);
  result_ssbo_ = gl::CreateBuffer();
  glNamedBufferStorage(result_ssbo_.get(),
                       static_cast<GLsizeiptr>(opt_.batch_size) * 12 * sizeof(double), nullptr,
                       GL_DYNAMIC_STORAGE_BIT | GL_MAP_READ_BIT);
}

absl::Status GlGatherer::CompilePrograms() {
  auto draw = Link({{GL_VERTEX_SHADER, kVertexShader}, {GL_FRAGMENT_SHADER, kFragmentShader}});
  if (!draw.ok()) return draw.status();
  draw_prog_ = *std::move(draw);
  loc_mat_ = glGetUniformLocation(draw_prog_.get(), "u_mat");
  loc_eye_ = glGetUniformLocation(draw_prog_.get(), "u_eye");
  loc_emitters_only_ = glGetUniformLocation(draw_prog_.get(), "u_emitters_only");
  loc_capture_ = glGetUniformLocation(draw_prog_.get(), "u_capture");
  auto reduce = Link({{GL_COMPUTE_SHADER, kReduceShader}});
  if (!reduce.ok()) return reduce.status();
  reduce_prog_ = *std::move(reduce);
  glProgramUniform1i(reduce_prog_.get(), glGetUniformLocation(reduce_prog_.get(), "u_n"),
                     opt_.hemicube_resolution);
  return absl::OkStatus();
}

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

void GlGatherer::VisibleRanges(const vec3& eye, const HemicubeFace& face,
                               std::vector<GLint>* firsts, std::vector<GLsizei>* counts) {
  firsts->clear();
  counts->clear();
  for (const TriangleChunks::Range& grp : chunks_.groups) {
    if (opt_.cull && !FaceSeesBox(grp.box, eye, face, near_)) {
      stats_.chunks_culled += grp.count;
      continue;
    }
    for (int c = grp.first; c < grp.first + grp.count; ++c) {
      const TriangleChunks::Range& ch = chunks_.chunks[c];
      if (opt_.cull && !FaceSeesBox(ch.box, eye, face, near_)) {
        ++stats_.chunks_culled;
        continue;
      }
      ++stats_.chunks_drawn;
      const GLint first = 3 * ch.first;  // vertices
      const GLsizei count = 3 * ch.count;
      if (!firsts->empty() && firsts->back() + counts->back() == first) {
        counts->back() += count;
      } else {
        firsts->push_back(first);
        counts->push_back(count);
      }
    }
  }
}

void GlGatherer::RenderBatch(const std::vector<GatherPoint>& points,
                             const std::vector<size_t>& which, size_t base, int count, bool capture,
                             std::vector<double>* results) {
  const int n = opt_.hemicube_resolution;
  glUseProgram(draw_prog_.get());
  glBindVertexArray(vao_.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, material_ssbo_.get());
  glBindTextureUnit(0, albedo_tex_.get());
  glBindTextureUnit(1, h_tex_.get());
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
  glDisable(GL_CULL_FACE);
  glEnable(GL_SCISSOR_TEST);
  glUniform1i(loc_capture_, capture ? 1 : 0);
  const bool albedo_out = capture && textured_;
  const GLenum draw_buffers[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  glNamedFramebufferDrawBuffers(fbo_.get(), albedo_out ? 3 : 2, draw_buffers);
  std::vector<GLint> firsts;
  std::vector<GLsizei> counts;
  const float zero[4] = {0, 0, 0, 0};
  const float depth_clear = 0.0f;
  for (int i = 0; i < count; ++i) {
    const GatherPoint& gp = points[which[base + i]];
    glNamedFramebufferTextureLayer(fbo_.get(), GL_COLOR_ATTACHMENT0, color_tex_.get(), 0, i);
    glNamedFramebufferTextureLayer(fbo_.get(), GL_COLOR_ATTACHMENT1, emit_tex_.get(), 0, i);
    if (albedo_out)
      glNamedFramebufferTextureLayer(fbo_.get(), GL_COLOR_ATTACHMENT2, albedo_out_tex_.get(), 0, i);
    glNamedFramebufferTextureLayer(fbo_.get(), GL_DEPTH_ATTACHMENT, depth_tex_.get(), 0, i);
    glViewport(0, 0, 3 * n, 2 * n);
    glScissor(0, 0, 3 * n, 2 * n);
    glClearNamedFramebufferfv(fbo_.get(), GL_COLOR, 0, zero);
    glClearNamedFramebufferfv(fbo_.get(), GL_COLOR, 1, zero);
    if (albedo_out) glClearNamedFramebufferfv(fbo_.get(), GL_COLOR, 2, zero);
    glClearNamedFramebufferfv(fbo_.get(), GL_DEPTH, 0, &depth_clear);
    const vec3 eye = gp.position + offset_ * gp.normal;
    glUniform3fv(loc_eye_, 1, &eye.x);
    const auto faces = HemicubeFaces(gp.normal);
    for (int f = 0; f < 5; ++f) {
      const HemicubeFace& face = faces[f];
      VisibleRanges(eye, face, &firsts, &counts);
      const int vx = f == 0 ? 0 : n + ((f - 1) / 2) * n, vy = f == 0 ? 0 : ((f - 1) % 2) * (n / 2);
      const int vh = f == 0 ? n : n / 2;
      const glm::mat4 m = FaceProjection(face, near_);
      glUniformMatrix4fv(loc_mat_, 1, GL_FALSE, &m[0][0]);
      if (!firsts.empty()) {
        glViewport(vx, vy, n, vh);
        glUniform1i(loc_emitters_only_, 0);
        glMultiDrawArrays(GL_TRIANGLES, firsts.data(), counts.data(),
                          static_cast<GLsizei>(firsts.size()));
      }
      if (emitter_count_ > 0 && stats_.analytic_direct) {
        glViewport(vx, vy + n, n, vh);
        glUniform1i(loc_emitters_only_, 1);
        glDrawArrays(GL_TRIANGLES, emitter_first_, emitter_count_);
      }
    }
  }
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
  if (capture) {
    // What each pixel of the scene half sees, and (textured scenes) its albedo.
    const GLsizei px = static_cast<GLsizei>(3 * n) * n * count;
    item_buf_.resize(static_cast<size_t>(px) * 4);
    glGetTextureSubImage(color_tex_.get(), 0, 0, 0, 0, 3 * n, n, count, GL_RGBA, GL_FLOAT,
                         static_cast<GLsizei>(item_buf_.size() * sizeof(float)), item_buf_.data());
    if (albedo_out) {
      albedo_buf_.resize(static_cast<size_t>(px) * 4);
      glGetTextureSubImage(albedo_out_tex_.get(), 0, 0, 0, 0, 3 * n, n, count, GL_RGBA, GL_FLOAT,
                           static_cast<GLsizei>(albedo_buf_.size() * sizeof(float)),
                           albedo_buf_.data());
    }
  }
  stats_.hemicubes += count;
  ++stats_.batches;
}

vec3 GlGatherer::DirectTerm(const GatherPoint& p, const double* r) const {
  const vec3 exact = stats_.analytic_direct ? direct_->At(p) : vec3(0.0f);
  vec3 out;
  for (int c = 0; c < 3; ++c) {
    // Visible / unoccluded emitter radiance is the emitters' visibility; times the exact
    // form factor it replaces the aliased hemicube estimate of the direct term.
    const bool use_exact = stats_.analytic_direct && r[8 + c] > 0;
    out[c] =
        static_cast<float>(use_exact ? exact[c] * (r[4 + c] / r[8 + c]) : r[4 + c] / weight_sum_);
  }
  return out;
}

absl::Status GlGatherer::Gather(const std::vector<GatherPoint>& points,
                                std::vector<GatherValue>* out) {
  out->assign(points.size(), GatherValue{});
  if (transport_) {
    if (auto st = GatherTransport(points, out); !st.ok()) return st;
  } else {
    std::vector<size_t> all(points.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    std::vector<double> results;
    for (size_t base = 0; base < points.size(); base += opt_.batch_size) {
      const int count = static_cast<int>(std::min<size_t>(opt_.batch_size, points.size() - base));
      RenderBatch(points, all, base, count, /*capture=*/false, &results);
      for (int i = 0; i < count; ++i) {
        GatherValue& v = (*out)[base + i];
        const double* r = &results[12 * i];
        const GatherPoint& gp = points[base + i];
        const vec3 exact = stats_.analytic_direct ? direct_->At(gp) : vec3(0.0f);
        for (int c = 0; c < 3; ++c) {
          // As DirectTerm, kept in double up to the sum.
          const bool use_exact = stats_.analytic_direct && r[8 + c] > 0;
          const double direct =
              use_exact ? exact[c] * (r[4 + c] / r[8 + c]) : r[4 + c] / weight_sum_;
          v.h[c] = static_cast<float>(r[c] / weight_sum_ + direct);
        }
        v.backface = static_cast<float>(r[3] / weight_sum_);
      }
    }
  }
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    return absl::InternalError(absl::StrCat("GL error 0x", absl::Hex(e), " while gathering"));
  return absl::OkStatus();
}

void GlGatherer::BuildRow(int k, TransportRowBuilder* builder) const {
  const size_t per = static_cast<size_t>(3 * opt_.hemicube_resolution) * opt_.hemicube_resolution;
  builder->Clear();
  const float* item = item_buf_.data() + static_cast<size_t>(k) * per * 4;
  const float* alb = textured_ ? albedo_buf_.data() + static_cast<size_t>(k) * per * 4 : nullptr;
  for (size_t p = 0; p < per; ++p) {
    const float* q = item + 4 * p;
    if (q[3] != 0.0f || q[2] < 1.0f) continue;  // back face, or nothing
    const uint32_t code = static_cast<uint32_t>(q[2]) - 1;
    const uint32_t page = code % 256, mat = code / 256;
    const double wp = static_cast<double>(weights_[p]) / weight_sum_;
    const vec2 uv(q[0], q[1]);
    if (alb && mat_textured_[mat]) {
      const dvec3 albedo(alb[4 * p], alb[4 * p + 1], alb[4 * p + 2]);
      if (albedo != dvec3(0.0)) builder->AddRgbSample(static_cast<int>(page), uv, albedo * wp);
    } else if (mat_kd_[mat] != vec3(0.0f)) {
      builder->AddSample(static_cast<int>(page), uv, wp, static_cast<int>(mat), mat_kd_[mat]);
    }
  }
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
  std::vector<double> results;
  std::vector<TransportRow> rows;
  for (size_t base = 0; base < capture.size(); base += opt_.batch_size) {
    const int count = static_cast<int>(std::min<size_t>(opt_.batch_size, capture.size() - base));
    RenderBatch(points, capture, base, count, /*capture=*/true, &results);
    rows.resize(count);
    std::vector<vec3> constant(count);
    std::vector<float> backface(count);
    for (int k = 0; k < count; ++k) {
      const double* r = &results[12 * k];
      constant[k] = DirectTerm(points[capture[base + k]], r);
      backface[k] = static_cast<float>(r[3] / weight_sum_);
    }
    ParallelFor(static_cast<size_t>(count), [&](size_t k, int thread) {
      BuildRow(static_cast<int>(k), builders_[thread].get());
      rows[k] = TransportRow::CopyOf(builders_[thread]->Finish());
      (*out)[capture[base + k]] =
          ApplyTransport(constant[k], backface[k], rows[k].view(), lightmap_);
    });
    for (int k = 0; k < count; ++k) {
      const uint32_t id = points[capture[base + k]].texel;
      if (id != GatherPoint::kNoTexel && id < atlas_texels_ &&
          store_->Add(id, constant[k], backface[k], rows[k].view()))
        ++stats_.rows_kept;
      else
        ++stats_.rows_not_kept;
    }
  }
  stats_.transport_bytes = store_->bytes();
  stats_.transport_entries = store_->entries();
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

bool GlGatherer::UnoccludedDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) {
  return stats_.analytic_direct && direct_->Evaluate(points, out);
}

}  // namespace rad
