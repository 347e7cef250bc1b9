// The set-up of the hemicube gatherer (worker/bake/gl_gatherer.h): geometry, materials, the
// weight map, the render targets of the mode in use and the programs.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <meshoptimizer.h>

#include "absl/strings/str_cat.h"
#include "core/scene/job_spec.h"
#include "core/util/check.h"
#include "core/util/sysinfo.h"
#include "worker/bake/gl_gatherer.h"
#include "worker/bake/gl_shaders.h"

namespace rad {
namespace {

using gl_shaders::kCaptureFragmentShader;
using gl_shaders::kFragmentPrelude;
using gl_shaders::kReduceShader;
using gl_shaders::kShadeFragmentShader;
using gl_shaders::kVertexShader;

struct Vertex {
  float pos[3];
  float uv0[2];
  float lm[3];  // lightmap uv, page
  float material;
  // Simplified triangles (the level of detail): the lightmap uv of the triangle's three
  // corners and this vertex's corner 1..3 (0 on the scene's own triangles), so the fragment
  // looks the lightmap up at its nearest corner.
  float tri_lm[6];
  float corner;
};
static_assert(sizeof(Vertex) == 64);

// A shader stage from one or more source strings (concatenated, in order).
struct Stage {
  GLenum type;
  std::vector<const char*> sources;
};

absl::StatusOr<gl::Shader> Compile(const Stage& stage) {
  gl::Shader s(glCreateShader(stage.type));
  glShaderSource(s.get(), static_cast<GLsizei>(stage.sources.size()), stage.sources.data(),
                 nullptr);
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

// Vertex inputs whose locations overlap (a mat4 takes four) alias each other without a link
// error on Mesa: the attribute bound there feeds both.
absl::Status CheckInputLocations(GLuint program) {
  GLint inputs = 0;
  glGetProgramInterfaceiv(program, GL_PROGRAM_INPUT, GL_ACTIVE_RESOURCES, &inputs);
  std::vector<std::string> owner(64);
  for (GLint i = 0; i < inputs; ++i) {
    const GLenum props[3] = {GL_LOCATION, GL_TYPE, GL_ARRAY_SIZE};
    GLint v[3] = {-1, 0, 1};
    glGetProgramResourceiv(program, GL_PROGRAM_INPUT, static_cast<GLuint>(i), 3, props, 3, nullptr,
                           v);
    if (v[0] < 0) continue;  // built-ins
    char name[64] = {};
    glGetProgramResourceName(program, GL_PROGRAM_INPUT, static_cast<GLuint>(i), sizeof(name),
                             nullptr, name);
    const int span = (v[1] == GL_FLOAT_MAT4 ? 4 : 1) * std::max(1, v[2]);
    for (int l = v[0]; l < v[0] + span; ++l) {
      const bool beyond = l >= static_cast<int>(owner.size());
      if (beyond || !owner[l].empty())
        return absl::InternalError(absl::StrCat("vertex inputs ", name, " and ",
                                                beyond ? "?" : owner[l], " share location ", l));
      owner[l] = name;
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<gl::Program> Link(std::initializer_list<Stage> stages) {
  gl::Program p(glCreateProgram());
  std::vector<gl::Shader> shaders;
  for (const Stage& stage : stages) {
    auto s = Compile(stage);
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
  if (auto st = CheckInputLocations(p.get()); !st.ok()) return st;
  return p;
}

}  // namespace

GlGathererOptions GlGathererOptions::ForBake(const BakeSettings& bake) {
  GlGathererOptions o;
  o.hemicube_resolution = bake.hemicube_resolution;
  o.batch_size = bake.batch_size;
  o.transport = bake.transport_memory_mb > 0;
  o.transport_memory_bytes = static_cast<int64_t>(bake.transport_memory_mb) << 20;
  o.lod_pixels = static_cast<float>(bake.lod_pixels);
  return o;
}

absl::StatusOr<std::unique_ptr<GlGatherer>> GlGatherer::Create(const Scene& scene,
                                                               const Atlas& atlas,
                                                               const GlGathererOptions& options) {
  RAD_CHECK_EQ(options.hemicube_resolution % 2, 0);
  RAD_CHECK_GE(options.planning_threads, 0);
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
  g->lights_ = PunctualDirect::Create(scene, atlas.texels.size());
  g->UploadGeometry(scene, atlas);
  g->emitter_half_ = g->emitter_count_ > 0 && g->stats_.analytic_direct;
  g->UploadMaterials(scene);
  g->UploadWeights();
  g->page_width_ = std::max(1, atlas.page_width);
  g->page_height_ = std::max(1, atlas.page_height);
  // The capture's corners address 2^30 page texels (TransportRowBuilder::Corner), its codes
  // 2^32 - 2 materials.
  const uint64_t page_texels = static_cast<uint64_t>(g->page_width_) * g->page_height_ *
                               static_cast<uint64_t>(std::max(1, atlas.page_count));
  g->transport_ = options.transport && page_texels <= TransportRowBuilder::kMaxTexels &&
                  scene.materials.size() < (uint64_t{1} << 31);
  g->stats_.transport = g->transport_;
  g->code_bytes_ = scene.materials.size() < 0xfe ? 1 : scene.materials.size() < 0xfffe ? 2 : 4;
  g->env_ = scene.environment;
  if (g->env_.kind == Environment::Kind::kMap && !g->transport_)
    return absl::InvalidArgumentError(absl::StrCat(
        "environment.map needs transport rows (bake.transport_memory_mb > 0 and at most 2^30 "
        "lightmap page texels; this bake has ",
        page_texels, ", transport ", options.transport ? "on" : "off", ")"));
  if (g->transport_) {
    g->atlas_texels_ = atlas.texels.size();
    g->store_ = std::make_unique<TransportStore>(
        atlas.texels.size(), options.transport_memory_bytes, TransportMaterials::Of(scene));
    // One row builder per thread (the GL calls stay on this thread; rows build on all cores),
    // with dense sums while they take at most 512 MiB together (12 bytes a texel a thread:
    // 22 M texels on 2 cores, 2.8 M on 16; keyed sums beyond, the same rows).
    const int cores = UsableCores();
    const int width = g->page_width_, height = g->page_height_,
              pages = std::max(1, atlas.page_count);
    const bool dense = 12.0 * width * height * pages * cores <= 512.0 * (1 << 20);
    for (int t = 0; t < cores; ++t)
      g->builders_.push_back(std::make_unique<TransportRowBuilder>(width, height, pages, dense));
    g->pool_ = std::make_unique<ThreadPool>(cores);
    for (const Material& m : scene.materials) {
      g->mat_kind_.push_back(MatKind(m));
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

// Triangles in Morton order (the leaves of the level-of-detail tree), then its simplified
// triangles, then the emitters again as one range for the emitter-only pass.
void GlGatherer::UploadGeometry(const Scene& scene, const Atlas& atlas) {
  GatherLodOptions lod;  // chunks, fanout: the defaults
  lod.simplify = opt_.lod_pixels > 0;
  lod_ = BuildGatherLod(scene, atlas, lod);
  parts_.resize(
      static_cast<size_t>(opt_.planning_threads > 0 ? opt_.planning_threads : UsableCores()));
  for (PlanPart& part : parts_) part.hidden = std::make_unique<HiddenGeometry>(&lod_.cull);
  texel_part_.resize(atlas.texels.size());
  for (size_t i = 0; i < atlas.texels.size(); ++i)
    texel_part_[i] = lod_.cull.scene_part[atlas.texels[i].triangle];
  stats_.lod_triangles = lod_.lod_triangles();
  const size_t ntri = scene.TriangleCount();
  std::vector<Vertex> verts(3 * ntri + lod_.lod_corners.size());
  auto corner = [&](uint32_t c, Vertex* v) {  // scene corner c = 3 * triangle + k
    const uint32_t t = c / 3;
    std::memcpy(v->pos, &scene.positions[c], sizeof(v->pos));
    v->uv0[0] = scene.uv0[c].x;
    v->uv0[1] = scene.uv0[c].y;
    v->lm[0] = atlas.uv1[c].x;
    v->lm[1] = atlas.uv1[c].y;
    v->lm[2] = static_cast<float>(atlas.triangle_page[t]);
    v->material = static_cast<float>(scene.material[t]);
  };
  for (size_t i = 0; i < ntri; ++i)
    for (uint32_t k = 0; k < 3; ++k) corner(3 * lod_.order[i] + k, &verts[3 * i + k]);
  for (size_t i = 0; i < lod_.lod_corners.size(); ++i) {
    Vertex& v = verts[3 * ntri + i];
    corner(lod_.lod_corners[i], &v);
    const size_t t = i - i % 3;
    for (int k = 0; k < 3; ++k) {
      v.tri_lm[2 * k] = atlas.uv1[lod_.lod_corners[t + k]].x;
      v.tri_lm[2 * k + 1] = atlas.uv1[lod_.lod_corners[t + k]].y;
    }
    v.corner = static_cast<float>(1 + i % 3);
  }
  emitter_first_ = static_cast<int>(verts.size());
  int64_t emitter_material = -1;
  one_emitter_material_ = true;
  for (size_t t = 0; t < ntri; ++t) {
    const Material& m = scene.materials[scene.material[t]];
    if (!m.Emissive()) continue;
    if (emitter_material >= 0 && emitter_material != scene.material[t])
      one_emitter_material_ = false;
    emitter_material = scene.material[t];
    for (int k = 0; k < 3; ++k) {
      Vertex v{};
      std::memcpy(v.pos, &scene.positions[3 * t + k], sizeof(v.pos));
      v.material = static_cast<float>(scene.material[t]);
      verts.push_back(v);
    }
  }
  emitter_count_ = static_cast<int>(verts.size()) - emitter_first_;
  // Indexed: equal corners become one vertex, which llvmpipe's draw module shades once per
  // batch of indices instead of once per triangle corner (its vertex stage, on one thread,
  // bounds the capture on meshes where triangles share corners). The index of corner i is
  // where corner i was in the soup's order, so ranges are the same in both.
  std::vector<uint32_t> index(verts.size());
  const size_t unique = meshopt_generateVertexRemap(index.data(), nullptr, verts.size(),
                                                    verts.data(), verts.size(), sizeof(Vertex));
  std::vector<Vertex> shared(unique);
  meshopt_remapVertexBuffer(shared.data(), verts.data(), verts.size(), sizeof(Vertex),
                            index.data());
  vbo_ = gl::CreateBuffer();
  glNamedBufferStorage(vbo_.get(), static_cast<GLsizeiptr>(shared.size() * sizeof(Vertex)),
                       shared.data(), 0);
  index_ = std::move(index);
  vao_ = gl::CreateVertexArray();
  glVertexArrayVertexBuffer(vao_.get(), 0, vbo_.get(), 0, sizeof(Vertex));
  // Locations 0..3, 5 and 6 (7..12: the slot, below).
  const GLuint locations[6] = {0, 1, 2, 3, 5, 6};
  const GLuint sizes[6] = {3, 2, 3, 1, 4, 3};
  const GLuint offsets[6] = {offsetof(Vertex, pos),    offsetof(Vertex, uv0),
                             offsetof(Vertex, lm),     offsetof(Vertex, material),
                             offsetof(Vertex, tri_lm), offsetof(Vertex, tri_lm) + 16};
  for (int a = 0; a < 6; ++a) {
    glEnableVertexArrayAttrib(vao_.get(), locations[a]);
    glVertexArrayAttribFormat(vao_.get(), locations[a], sizes[a], GL_FLOAT, GL_FALSE, offsets[a]);
    glVertexArrayAttribBinding(vao_.get(), locations[a], 0);
  }
  // The slot (projection, eye, layer, viewport): per instance from the batch's slot buffer
  // (bound per batch), each draw of a batch naming its slot as base instance.
  for (GLuint c = 0; c < 4; ++c) {
    glEnableVertexArrayAttrib(vao_.get(), 7 + c);
    glVertexArrayAttribFormat(vao_.get(), 7 + c, 4, GL_FLOAT, GL_FALSE,
                              offsetof(Slot, m) + c * sizeof(glm::vec4));
    glVertexArrayAttribBinding(vao_.get(), 7 + c, 1);
  }
  glEnableVertexArrayAttrib(vao_.get(), 11);
  glVertexArrayAttribFormat(vao_.get(), 11, 3, GL_FLOAT, GL_FALSE, offsetof(Slot, eye));
  glVertexArrayAttribBinding(vao_.get(), 11, 1);
  glEnableVertexArrayAttrib(vao_.get(), 12);
  glVertexArrayAttribIFormat(vao_.get(), 12, 2, GL_INT, offsetof(Slot, info));
  glVertexArrayAttribBinding(vao_.get(), 12, 1);
  glVertexArrayBindingDivisor(vao_.get(), 1, 1);
}

// Materials (kd + texture layer, ke) and the albedo textures resampled to one array.
void GlGatherer::UploadMaterials(const Scene& scene) {
  std::vector<vec4> mats;
  for (const Material& m : scene.materials) {
    mats.emplace_back(m.kd, m.kd_texture >= 0 ? static_cast<float>(m.kd_texture) : -1.0f);
    mats.emplace_back(m.ke, 0.0f);
    // The cutoff on the texture's alpha alone: alpha_factor x a < cutoff <=> a < cutoff /
    // alpha_factor (2: a hole everywhere).
    const float cutoff = !m.Masked()             ? -1.0f
                         : m.alpha_factor > 0.0f ? m.alpha_cutoff / m.alpha_factor
                                                 : 2.0f;
    mats.emplace_back(
        m.Masked() && m.alpha_texture >= 0 ? static_cast<float>(m.alpha_texture) : -1.0f, cutoff,
        m.double_sided ? 1.0f : 0.0f, 0.0f);
    masked_ |= m.Masked() || m.double_sided;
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
            vec4(scene.textures[l].Sample(vec2((x + 0.5f) / ts, (y + 0.5f) / ts)),
                 scene.textures[l].SampleAlpha(vec2((x + 0.5f) / ts, (y + 0.5f) / ts)));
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
  unit_weights_.resize(weights_.size());
  for (size_t p = 0; p < weights_.size(); ++p) unit_weights_[p] = weights_[p] / weight_sum_;
  weight_tex_ = gl::CreateTexture(GL_TEXTURE_2D);
  glTextureStorage2D(weight_tex_.get(), 1, GL_R32F, w.width, w.height);
  glTextureSubImage2D(weight_tex_.get(), 0, 0, 0, w.width, w.height, GL_RED, GL_FLOAT,
                      w.weights.data());
}

// Layered render targets, one layer per hemicube of the batch, for the mode in use: capture
// (transport: 3N x N for the scene, and 3N x N of codes for the emitters alone, with a depth
// buffer only where they have several materials) or shade (3N x 2N: the scene in the lower
// half, the emitters alone in the upper half); and the shade mode's result buffer.
void GlGatherer::CreateTargets() {
  const int n = opt_.hemicube_resolution, w = 3 * n, layers = opt_.batch_size;
  const int height = transport_ ? n : 2 * n;
  auto layered = [&](GLenum format) {
    gl::Texture t = gl::CreateTexture(GL_TEXTURE_2D_ARRAY);
    glTextureStorage3D(t.get(), 1, format, w, height, layers);
    return t;
  };
  const GLenum draw_buffers[4] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                                  GL_COLOR_ATTACHMENT3};
  if (transport_) {
    for (CaptureTargets& t : capture_targets_) {
      t.depth = layered(GL_DEPTH_COMPONENT32F);
      t.fraction = layered(GL_RG32F);
      const GLenum code_format = code_bytes_ == 1   ? GL_R8UI
                                 : code_bytes_ == 2 ? GL_R16UI
                                                    : GL_R32UI;
      t.code = layered(code_format);
      t.corner = layered(GL_R32UI);
      t.fbo = gl::CreateFramebuffer();
      glNamedFramebufferTexture(t.fbo.get(), GL_COLOR_ATTACHMENT0, t.fraction.get(), 0);
      glNamedFramebufferTexture(t.fbo.get(), GL_COLOR_ATTACHMENT1, t.code.get(), 0);
      glNamedFramebufferTexture(t.fbo.get(), GL_COLOR_ATTACHMENT2, t.corner.get(), 0);
      if (textured_) {
        t.albedo = layered(GL_RGBA32F);
        glNamedFramebufferTexture(t.fbo.get(), GL_COLOR_ATTACHMENT3, t.albedo.get(), 0);
      }
      glNamedFramebufferTexture(t.fbo.get(), GL_DEPTH_ATTACHMENT, t.depth.get(), 0);
      glNamedFramebufferDrawBuffers(t.fbo.get(), textured_ ? 4 : 3, draw_buffers);
      if (!emitter_half_) continue;
      // The capture shader's code (location 1) into the emitters' codes; nothing else.
      t.emitter_code = layered(code_format);
      t.emitter_fbo = gl::CreateFramebuffer();
      glNamedFramebufferTexture(t.emitter_fbo.get(), GL_COLOR_ATTACHMENT0, t.emitter_code.get(), 0);
      if (!one_emitter_material_) {
        t.emitter_depth = layered(GL_DEPTH_COMPONENT32F);
        glNamedFramebufferTexture(t.emitter_fbo.get(), GL_DEPTH_ATTACHMENT, t.emitter_depth.get(),
                                  0);
      }
      const GLenum code_only[2] = {GL_NONE, GL_COLOR_ATTACHMENT0};
      glNamedFramebufferDrawBuffers(t.emitter_fbo.get(), 2, code_only);
    }
    return;
  }
  depth_tex_ = layered(GL_DEPTH_COMPONENT32F);
  color_tex_ = layered(GL_RGBA32F);
  emit_tex_ = layered(GL_RGBA32F);
  shade_fbo_ = gl::CreateFramebuffer();
  glNamedFramebufferTexture(shade_fbo_.get(), GL_COLOR_ATTACHMENT0, color_tex_.get(), 0);
  glNamedFramebufferTexture(shade_fbo_.get(), GL_COLOR_ATTACHMENT1, emit_tex_.get(), 0);
  glNamedFramebufferTexture(shade_fbo_.get(), GL_DEPTH_ATTACHMENT, depth_tex_.get(), 0);
  glNamedFramebufferDrawBuffers(shade_fbo_.get(), 2, draw_buffers);
  result_ssbo_ = gl::CreateBuffer();
  glNamedBufferStorage(result_ssbo_.get(),
                       static_cast<GLsizeiptr>(opt_.batch_size) * 12 * sizeof(double), nullptr,
                       GL_DYNAMIC_STORAGE_BIT | GL_MAP_READ_BIT);
}

// The programs of the mode in use: capture (transport), or shade and its reduction.
absl::Status GlGatherer::CompilePrograms() {
  // The fragment shaders' version line and what they leave out (gl_shaders.h, kFragmentPrelude).
  const std::string header = absl::StrCat(
      "#version 450 core\n#define RAD_MASKS ", masked_ ? 1 : 0, "\n#define RAD_TEXTURED ",
      textured_ ? 1 : 0, "\n#define RAD_LOD ", lod_.lod_triangles() > 0 ? 1 : 0, "\n");
  if (transport_) {
    const std::string sizes =
        absl::StrCat("#define RAD_LIGHTMAP_W ", page_width_, "\n#define RAD_LIGHTMAP_H ",
                     page_height_, "\n#define RAD_BACK_FACE ",
                     code_bytes_ == 1   ? "0xffu"
                     : code_bytes_ == 2 ? "0xffffu"
                                        : "0xffffffffu",
                     "\n");
    auto capture =
        Link({{GL_VERTEX_SHADER, {kVertexShader}},
              {GL_FRAGMENT_SHADER,
               {header.c_str(), sizes.c_str(), kFragmentPrelude, kCaptureFragmentShader}}});
    if (!capture.ok()) return capture.status();
    capture_prog_ = *std::move(capture);
    return absl::OkStatus();
  }
  auto shade =
      Link({{GL_VERTEX_SHADER, {kVertexShader}},
            {GL_FRAGMENT_SHADER, {header.c_str(), kFragmentPrelude, kShadeFragmentShader}}});
  if (!shade.ok()) return shade.status();
  shade_prog_ = *std::move(shade);
  auto reduce = Link({{GL_COMPUTE_SHADER, {kReduceShader}}});
  if (!reduce.ok()) return reduce.status();
  reduce_prog_ = *std::move(reduce);
  glProgramUniform1i(reduce_prog_.get(), glGetUniformLocation(reduce_prog_.get(), "u_n"),
                     opt_.hemicube_resolution);
  return absl::OkStatus();
}

}  // namespace rad
