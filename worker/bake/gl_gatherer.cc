#include "worker/bake/gl_gatherer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include "absl/strings/str_cat.h"
#include "core/scene/job_spec.h"
#include "core/util/check.h"

namespace rad {
namespace {

constexpr int kChunkTriangles = 128;
constexpr int kGroupChunks = 32;
constexpr int kReduceThreads = 256;

const char* kVertexShader = R"(#version 450 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv0;
layout(location = 2) in vec3 a_lm;       // lightmap uv, page
layout(location = 3) in float a_material;
uniform mat4 u_mat;                      // projection * rotation (eye at the origin)
uniform vec3 u_eye;
out vec2 v_uv0;
out vec3 v_lm;
flat out int v_material;
void main() {
  v_uv0 = a_uv0;
  v_lm = a_lm;
  v_material = int(a_material);
  gl_Position = u_mat * vec4(a_pos - u_eye, 1.0);
}
)";

const char* kFragmentShader = R"(#version 450 core
in vec2 v_uv0;
in vec3 v_lm;
flat in int v_material;
layout(std430, binding = 0) readonly buffer Materials { vec4 materials[]; };  // kd+layer, ke
layout(binding = 0) uniform sampler2DArray u_albedo;
layout(binding = 1) uniform sampler2DArray u_h;
uniform bool u_emitters_only;
layout(location = 0) out vec4 o_reflected;  // Kd * H; alpha = 1 on back faces
layout(location = 1) out vec4 o_emitted;    // Ke
void main() {
  if (!gl_FrontFacing) {           // the inside of geometry: no light, counted
    o_reflected = vec4(0.0, 0.0, 0.0, 1.0);
    o_emitted = vec4(0.0);
    return;
  }
  o_emitted = vec4(materials[2 * v_material + 1].rgb, 0.0);
  if (u_emitters_only) {
    o_reflected = vec4(0.0);
    return;
  }
  vec4 kd = materials[2 * v_material];
  vec3 albedo = kd.rgb;
  if (kd.w >= 0.0) albedo *= texture(u_albedo, vec3(v_uv0, kd.w)).rgb;
  o_reflected = vec4(albedo * texture(u_h, v_lm).rgb, 0.0);
}
)";

// One work group per hemicube; sums weight * value in double, deterministic tree reduction.
// Per hemicube: [0] reflected Kd*H + back-face weight, [1] visible Ke, [2] Ke of the
// emitters alone (no occluders; the layer's upper half).
const char* kReduceShader = R"(#version 450 core
layout(local_size_x = 256) in;
layout(binding = 0) uniform sampler2DArray u_reflected;
layout(binding = 1) uniform sampler2D u_weight;
layout(binding = 2) uniform sampler2DArray u_emitted;
layout(std430, binding = 1) writeonly buffer Results { dvec4 results[]; };
uniform int u_n;
shared dvec4 partial[3][256];
void main() {
  int layer = int(gl_WorkGroupID.x);
  int lid = int(gl_LocalInvocationID.x);
  int width = 3 * u_n;
  int count = width * u_n;
  dvec4 acc0 = dvec4(0.0), acc1 = dvec4(0.0), acc2 = dvec4(0.0);
  for (int i = lid; i < count; i += 256) {
    ivec2 q = ivec2(i % width, i / width);
    double w = double(texelFetch(u_weight, q, 0).r);
    acc0 += w * dvec4(texelFetch(u_reflected, ivec3(q, layer), 0));
    acc1 += w * dvec4(texelFetch(u_emitted, ivec3(q, layer), 0));
    acc2 += w * dvec4(texelFetch(u_emitted, ivec3(q.x, q.y + u_n, layer), 0));
  }
  partial[0][lid] = acc0;
  partial[1][lid] = acc1;
  partial[2][lid] = acc2;
  barrier();
  for (int s = 128; s > 0; s >>= 1) {
    if (lid < s) {
      partial[0][lid] += partial[0][lid + s];
      partial[1][lid] += partial[1][lid + s];
      partial[2][lid] += partial[2][lid + s];
    }
    barrier();
  }
  if (lid == 0) {
    results[3 * layer] = partial[0][0];
    results[3 * layer + 1] = partial[1][0];
    results[3 * layer + 2] = partial[2][0];
  }
}
)";

absl::StatusOr<GLuint> Compile(GLenum type, const char* src) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof(log), nullptr, log);
    glDeleteShader(s);
    return absl::InternalError(absl::StrCat("GL shader compile failed: ", log));
  }
  return s;
}

absl::StatusOr<GLuint> Link(std::initializer_list<std::pair<GLenum, const char*>> stages) {
  GLuint p = glCreateProgram();
  std::vector<GLuint> shaders;
  for (auto [type, src] : stages) {
    auto s = Compile(type, src);
    if (!s.ok()) return s.status();
    glAttachShader(p, *s);
    shaders.push_back(*s);
  }
  glLinkProgram(p);
  for (GLuint s : shaders) glDeleteShader(s);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(p, sizeof(log), nullptr, log);
    return absl::InternalError(absl::StrCat("GL program link failed: ", log));
  }
  return p;
}

uint32_t Part1By2(uint32_t x) {
  x &= 0x3ff;
  x = (x | (x << 16)) & 0x030000ff;
  x = (x | (x << 8)) & 0x0300f00f;
  x = (x | (x << 4)) & 0x030c30c3;
  x = (x | (x << 2)) & 0x09249249;
  return x;
}

struct Vertex {
  float pos[3];
  float uv0[2];
  float lm[3];
  float material;
};

// A hemicube face: view basis and whether it is a half face (side faces keep y >= 0).
struct Face {
  vec3 right, up, forward;
  bool half;
};

std::array<Face, 5> Faces(const vec3& n) {
  vec3 t, b;
  OrthonormalBasis(n, &t, &b);
  // Each basis is right-handed with right x up = -forward (GL view space), so winding and
  // gl_FrontFacing are preserved.
  return {Face{b, t, n, false}, Face{-b, n, t, true}, Face{b, n, -t, true}, Face{t, n, b, true},
          Face{-t, n, -b, true}};
}

// Conservative frustum test of a box against a face (eye at `eye`).
bool BoxVisible(const Aabb& box, const vec3& eye, const Face& f, float near) {
  // Any corner inside each plane's positive side keeps the box.
  bool in[5] = {false, false, false, false, false};
  for (int c = 0; c < 8; ++c) {
    const vec3 p((c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y,
                 (c & 4) ? box.hi.z : box.lo.z);
    const vec3 v = p - eye;
    const float x = glm::dot(v, f.right), y = glm::dot(v, f.up), d = glm::dot(v, f.forward);
    // Small slack so boxes touching a plane are kept.
    const float slack = 1e-4f * (std::fabs(x) + std::fabs(y) + std::fabs(d)) + near;
    in[0] |= x <= d + slack;
    in[1] |= -x <= d + slack;
    in[2] |= y <= d + slack;
    in[3] |= f.half ? y >= -slack : -y <= d + slack;
    in[4] |= d >= near - slack;
  }
  return in[0] && in[1] && in[2] && in[3] && in[4];
}

glm::mat4 FaceMatrix(const Face& f, float n) {
  glm::mat4 rot(1.0f);  // rows: right, up, -forward
  for (int k = 0; k < 3; ++k) {
    rot[k][0] = f.right[k];
    rot[k][1] = f.up[k];
    rot[k][2] = -f.forward[k];
  }
  const float l = -n, r = n, b = f.half ? 0.0f : -n, t = n;
  glm::mat4 p(0.0f);  // reversed Z, infinite far plane, depth in [0, 1] (glClipControl)
  p[0][0] = 2 * n / (r - l);
  p[2][0] = (r + l) / (r - l);
  p[1][1] = 2 * n / (t - b);
  p[2][1] = (t + b) / (t - b);
  p[3][2] = n;
  p[2][3] = -1.0f;
  return p * rot;
}

}  // namespace

GlGathererOptions GlGathererOptions::ForBake(const BakeSettings& bake) {
  GlGathererOptions o;
  o.hemicube_resolution = bake.hemicube_resolution;
  o.batch_size = bake.batch_size;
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

  // Triangles in Morton order of their centroids, in chunks with bounding boxes.
  const size_t ntri = scene.TriangleCount();
  std::vector<std::pair<uint32_t, uint32_t>> order(ntri);
  const vec3 lo = scene.bounds.lo, ext = glm::max(scene.bounds.hi - scene.bounds.lo, vec3(1e-30f));
  for (size_t t = 0; t < ntri; ++t) {
    const vec3 c =
        (scene.positions[3 * t] + scene.positions[3 * t + 1] + scene.positions[3 * t + 2]) / 3.0f;
    const vec3 q = glm::clamp((c - lo) / ext, 0.0f, 1.0f) * 1023.0f;
    order[t] = {Part1By2(static_cast<uint32_t>(q.x)) | (Part1By2(static_cast<uint32_t>(q.y)) << 1) |
                    (Part1By2(static_cast<uint32_t>(q.z)) << 2),
                static_cast<uint32_t>(t)};
  }
  std::sort(order.begin(), order.end());
  std::vector<Vertex> verts(3 * ntri);
  for (size_t i = 0; i < ntri; ++i) {
    const uint32_t t = order[i].second;
    if (i % kChunkTriangles == 0) g->chunks_.push_back({Aabb(), static_cast<int>(3 * i), 0});
    Chunk& ch = g->chunks_.back();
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
      ch.box.Extend(p);
    }
    ch.count += 3;
  }
  // The emitters again, as one range for the emitter-only pass.
  g->emitter_first_ = static_cast<int>(verts.size());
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
  g->emitter_count_ = static_cast<int>(verts.size()) - g->emitter_first_;
  g->direct_ = std::make_unique<AnalyticDirectLight>(scene, options.max_analytic_emitters);
  g->stats_.analytic_direct = options.analytic_direct && g->direct_->enabled();
  for (size_t c = 0; c < g->chunks_.size(); c += kGroupChunks) {
    Chunk grp{Aabb(), static_cast<int>(c),
              static_cast<int>(std::min<size_t>(kGroupChunks, g->chunks_.size() - c))};
    for (int k = 0; k < grp.count; ++k) grp.box.Extend(g->chunks_[c + k].box);
    g->groups_.push_back(grp);
  }
  glCreateBuffers(1, &g->vbo_);
  glNamedBufferStorage(g->vbo_, static_cast<GLsizeiptr>(verts.size() * sizeof(Vertex)),
                       verts.data(), 0);
  glCreateVertexArrays(1, &g->vao_);
  glVertexArrayVertexBuffer(g->vao_, 0, g->vbo_, 0, sizeof(Vertex));
  const GLuint sizes[4] = {3, 2, 3, 1};
  const GLuint offsets[4] = {offsetof(Vertex, pos), offsetof(Vertex, uv0), offsetof(Vertex, lm),
                             offsetof(Vertex, material)};
  for (GLuint a = 0; a < 4; ++a) {
    glEnableVertexArrayAttrib(g->vao_, a);
    glVertexArrayAttribFormat(g->vao_, a, sizes[a], GL_FLOAT, GL_FALSE, offsets[a]);
    glVertexArrayAttribBinding(g->vao_, a, 0);
  }

  // Materials and albedo textures (resampled to one array).
  std::vector<vec4> mats;
  for (const Material& m : scene.materials) {
    mats.emplace_back(m.kd, m.kd_texture >= 0 ? static_cast<float>(m.kd_texture) : -1.0f);
    mats.emplace_back(m.ke, 0.0f);
  }
  glCreateBuffers(1, &g->material_ssbo_);
  glNamedBufferStorage(g->material_ssbo_, static_cast<GLsizeiptr>(mats.size() * sizeof(vec4)),
                       mats.data(), 0);
  const int ts = options.albedo_texture_size;
  const int layers = std::max<int>(1, static_cast<int>(scene.textures.size()));
  const int levels = 1 + static_cast<int>(std::floor(std::log2(ts)));
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &g->albedo_tex_);
  glTextureStorage3D(g->albedo_tex_, levels, GL_RGBA16F, ts, ts, layers);
  std::vector<vec4> px(static_cast<size_t>(ts) * ts, vec4(1.0f));
  for (int l = 0; l < static_cast<int>(scene.textures.size()); ++l) {
    for (int y = 0; y < ts; ++y)
      for (int x = 0; x < ts; ++x)
        px[static_cast<size_t>(y) * ts + x] =
            vec4(scene.textures[l].Sample(vec2((x + 0.5f) / ts, (y + 0.5f) / ts)), 1.0f);
    glTextureSubImage3D(g->albedo_tex_, 0, 0, 0, l, ts, ts, 1, GL_RGBA, GL_FLOAT, px.data());
  }
  if (scene.textures.empty())
    glTextureSubImage3D(g->albedo_tex_, 0, 0, 0, 0, ts, ts, 1, GL_RGBA, GL_FLOAT, px.data());
  glGenerateTextureMipmap(g->albedo_tex_);
  glTextureParameteri(g->albedo_tex_, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glTextureParameteri(g->albedo_tex_, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(g->albedo_tex_, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTextureParameteri(g->albedo_tex_, GL_TEXTURE_WRAP_T, GL_REPEAT);

  // Weight map: delta form factors, normalised in double; the float weights' own sum is kept
  // (in double) and divided out after the reduction.
  const int w = 3 * n;
  std::vector<double> wd(static_cast<size_t>(w) * n, 0.0);
  const double da = (2.0 / n) * (2.0 / n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = (i + 0.5) * 2.0 / n - 1.0, y = (j + 0.5) * 2.0 / n - 1.0;
      wd[static_cast<size_t>(j) * w + i] = da / (kPi * std::pow(x * x + y * y + 1.0, 2));
    }
  for (int k = 0; k < 4; ++k) {
    const int x0 = n + (k / 2) * n, y0 = (k % 2) * (n / 2);
    for (int j = 0; j < n / 2; ++j)
      for (int i = 0; i < n; ++i) {
        const double u = (i + 0.5) * 2.0 / n - 1.0, v = (j + 0.5) * 2.0 / n;
        wd[static_cast<size_t>(y0 + j) * w + x0 + i] =
            v * da / (kPi * std::pow(u * u + v * v + 1.0, 2));
      }
  }
  double total = 0;
  for (double v : wd) total += v;
  std::vector<float> wf(wd.size());
  g->weight_sum_ = 0;
  for (size_t i = 0; i < wd.size(); ++i) {
    wf[i] = static_cast<float>(wd[i] / total);
    g->weight_sum_ += wf[i];
  }
  glCreateTextures(GL_TEXTURE_2D, 1, &g->weight_tex_);
  glTextureStorage2D(g->weight_tex_, 1, GL_R32F, w, n);
  glTextureSubImage2D(g->weight_tex_, 0, 0, 0, w, n, GL_RED, GL_FLOAT, wf.data());

  // Render targets: one layer per hemicube of the batch.
  // Lower half (3N x N): the scene; upper half: the emitters alone.
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &g->color_tex_);
  glTextureStorage3D(g->color_tex_, 1, GL_RGBA32F, w, 2 * n, g->opt_.batch_size);
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &g->emit_tex_);
  glTextureStorage3D(g->emit_tex_, 1, GL_RGBA32F, w, 2 * n, g->opt_.batch_size);
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &g->depth_tex_);
  glTextureStorage3D(g->depth_tex_, 1, GL_DEPTH_COMPONENT32F, w, 2 * n, g->opt_.batch_size);
  glCreateFramebuffers(1, &g->fbo_);
  const GLenum draw_buffers[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glNamedFramebufferDrawBuffers(g->fbo_, 2, draw_buffers);
  glCreateBuffers(1, &g->result_ssbo_);
  glNamedBufferStorage(g->result_ssbo_,
                       static_cast<GLsizeiptr>(g->opt_.batch_size) * 12 * sizeof(double), nullptr,
                       GL_DYNAMIC_STORAGE_BIT | GL_MAP_READ_BIT);

  auto draw = Link({{GL_VERTEX_SHADER, kVertexShader}, {GL_FRAGMENT_SHADER, kFragmentShader}});
  if (!draw.ok()) return draw.status();
  g->draw_prog_ = *draw;
  g->loc_mat_ = glGetUniformLocation(g->draw_prog_, "u_mat");
  g->loc_eye_ = glGetUniformLocation(g->draw_prog_, "u_eye");
  g->loc_emitters_only_ = glGetUniformLocation(g->draw_prog_, "u_emitters_only");
  auto reduce = Link({{GL_COMPUTE_SHADER, kReduceShader}});
  if (!reduce.ok()) return reduce.status();
  g->reduce_prog_ = *reduce;
  glProgramUniform1i(g->reduce_prog_, glGetUniformLocation(g->reduce_prog_, "u_n"), n);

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

GlGatherer::~GlGatherer() {
  const GLuint bufs[] = {vbo_, material_ssbo_, result_ssbo_};
  glDeleteBuffers(3, bufs);
  const GLuint texs[] = {albedo_tex_, h_tex_, weight_tex_, color_tex_, emit_tex_, depth_tex_};
  glDeleteTextures(6, texs);
  glDeleteFramebuffers(1, &fbo_);
  glDeleteVertexArrays(1, &vao_);
  glDeleteProgram(draw_prog_);
  glDeleteProgram(reduce_prog_);
}

absl::Status GlGatherer::SetLightmap(const Lightmap& h) {
  if (h.width != lm_width_ || h.height != lm_height_ || h.pages != lm_pages_) {
    if (h_tex_) glDeleteTextures(1, &h_tex_);
    glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &h_tex_);
    glTextureStorage3D(h_tex_, 1, GL_RGBA32F, h.width, h.height, h.pages);
    glTextureParameteri(h_tex_, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(h_tex_, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTextureParameteri(h_tex_, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTextureParameteri(h_tex_, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    lm_width_ = h.width;
    lm_height_ = h.height;
    lm_pages_ = h.pages;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(h_tex_, 0, 0, 0, 0, h.width, h.height, h.pages, GL_RGB, GL_FLOAT,
                      h.texels.data());
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    return absl::InternalError(
        absl::StrCat("GL error 0x", absl::Hex(e), " uploading the lightmap"));
  return absl::OkStatus();
}

absl::Status GlGatherer::Gather(const std::vector<GatherPoint>& points,
                                std::vector<GatherValue>* out) {
  out->assign(points.size(), GatherValue{});
  const int n = opt_.hemicube_resolution;
  glUseProgram(draw_prog_);
  glBindVertexArray(vao_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, material_ssbo_);
  glBindTextureUnit(0, albedo_tex_);
  glBindTextureUnit(1, h_tex_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
  glDisable(GL_CULL_FACE);
  glEnable(GL_SCISSOR_TEST);
  std::vector<GLint> firsts;
  std::vector<GLsizei> counts;
  std::vector<double> results(static_cast<size_t>(opt_.batch_size) * 12);
  const float zero[4] = {0, 0, 0, 0};
  const float depth_clear = 0.0f;
  for (size_t base = 0; base < points.size(); base += opt_.batch_size) {
    const int count = static_cast<int>(std::min<size_t>(opt_.batch_size, points.size() - base));
    for (int i = 0; i < count; ++i) {
      const GatherPoint& gp = points[base + i];
      glNamedFramebufferTextureLayer(fbo_, GL_COLOR_ATTACHMENT0, color_tex_, 0, i);
      glNamedFramebufferTextureLayer(fbo_, GL_COLOR_ATTACHMENT1, emit_tex_, 0, i);
      glNamedFramebufferTextureLayer(fbo_, GL_DEPTH_ATTACHMENT, depth_tex_, 0, i);
      glViewport(0, 0, 3 * n, 2 * n);
      glScissor(0, 0, 3 * n, 2 * n);
      glClearNamedFramebufferfv(fbo_, GL_COLOR, 0, zero);
      glClearNamedFramebufferfv(fbo_, GL_COLOR, 1, zero);
      glClearNamedFramebufferfv(fbo_, GL_DEPTH, 0, &depth_clear);
      const vec3 eye = gp.position + offset_ * gp.normal;
      glUniform3fv(loc_eye_, 1, &eye.x);
      const auto faces = Faces(gp.normal);
      for (int f = 0; f < 5; ++f) {
        const Face& face = faces[f];
        firsts.clear();
        counts.clear();
        for (const Chunk& grp : groups_) {
          if (opt_.cull && !BoxVisible(grp.box, eye, face, near_)) {
            stats_.chunks_culled += grp.count;
            continue;
          }
          for (int c = grp.first; c < grp.first + grp.count; ++c) {
            const Chunk& ch = chunks_[c];
            if (opt_.cull && !BoxVisible(ch.box, eye, face, near_)) {
              ++stats_.chunks_culled;
              continue;
            }
            ++stats_.chunks_drawn;
            if (!firsts.empty() && firsts.back() + counts.back() == ch.first) {
              counts.back() += ch.count;
            } else {
              firsts.push_back(ch.first);
              counts.push_back(ch.count);
            }
          }
        }
        const int vx = f == 0 ? 0 : n + ((f - 1) / 2) * n,
                  vy = f == 0 ? 0 : ((f - 1) % 2) * (n / 2);
        const int vh = f == 0 ? n : n / 2;
        const glm::mat4 m = FaceMatrix(face, near_);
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
    glUseProgram(reduce_prog_);
    glBindTextureUnit(0, color_tex_);
    glBindTextureUnit(1, weight_tex_);
    glBindTextureUnit(2, emit_tex_);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, result_ssbo_);
    glDispatchCompute(count, 1, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    glGetNamedBufferSubData(result_ssbo_, 0, static_cast<GLsizeiptr>(count) * 12 * sizeof(double),
                            results.data());
    for (int i = 0; i < count; ++i) {
      GatherValue& v = (*out)[base + i];
      const double* r = &results[12 * i];
      const vec3 exact = stats_.analytic_direct ? direct_->At(points[base + i]) : vec3(0.0f);
      for (int c = 0; c < 3; ++c) {
        // Visible / unoccluded emitter radiance is the emitters' visibility; times the exact
        // form factor it replaces the aliased hemicube estimate of the direct term.
        const bool use_exact = stats_.analytic_direct && r[8 + c] > 0;
        const double direct = use_exact ? exact[c] * (r[4 + c] / r[8 + c]) : r[4 + c] / weight_sum_;
        v.h[c] = static_cast<float>(r[c] / weight_sum_ + direct);
      }
      v.backface = static_cast<float>(r[3] / weight_sum_);
    }
    stats_.hemicubes += count;
    ++stats_.batches;
    glUseProgram(draw_prog_);
    glBindTextureUnit(0, albedo_tex_);
    glBindTextureUnit(1, h_tex_);
  }
  glDisable(GL_SCISSOR_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    return absl::InternalError(absl::StrCat("GL error 0x", absl::Hex(e), " while gathering"));
  return absl::OkStatus();
}

bool GlGatherer::UnoccludedDirect(const std::vector<GatherPoint>& points, std::vector<vec3>* out) {
  return stats_.analytic_direct && direct_->Evaluate(points, out);
}

}  // namespace rad
