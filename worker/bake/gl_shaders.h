// The GLSL of the hemicube gatherer (worker/bake/gl_gatherer.cc): one vertex shader that places
// every (hemicube, face) slot of a batch in its layer and viewport, two fragment shaders (shade:
// Ke and Kd * H of the previous pass, back faces flagged; capture: what each pixel sees, for
// transport rows) and the compute shader that reduces shaded hemicubes with the weight map.
// Included by gl_gatherer.cc only.
#pragma once

namespace rad::gl_shaders {

// A slot is one face of one hemicube of the batch: the face's projection * rotation, the eye,
// and (layer = the hemicube in the batch, emitters_only); the face's viewport is set per
// multi-draw, not written here (gl_ViewportIndex costs llvmpipe a primitive assembler pass).
// Its fields are per-instance attributes (each draw of the multi-draw names its slot as base
// instance): on llvmpipe, whose vertex stage runs on
// one thread, reading them from a storage buffer indexed per vertex cost half of a hemicube's
// time on large scenes (docs/baker.md "Gathering"). Attribute locations must not
// overlap (a mat4 takes four); GlGatherer::Create checks.
inline const char* kVertexShader = R"(#version 450 core
#extension GL_ARB_shader_viewport_layer_array : require
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv0;
layout(location = 2) in vec3 a_lm;       // lightmap uv, page
layout(location = 3) in float a_material;
layout(location = 5) in vec4 a_tri_lm01;  // simplified triangles: corners 1 and 2's lightmap uv
layout(location = 6) in vec3 a_tri_lm2;   // corner 3's uv, this vertex's corner (0: not simplified)
// The slot, per instance (each draw of the multi-draw names its slot as base instance):
layout(location = 7) in mat4 a_m;       // projection * rotation (eye at the origin); 7..10
layout(location = 11) in vec3 a_eye;
layout(location = 12) in ivec2 a_info;  // layer, emitters_only
out vec4 v_uv;  // texture uv, lightmap uv
out vec3 v_bary;
flat out vec4 v_tri_lm01;
flat out vec3 v_tri_lm2;
flat out ivec3 v_ids;  // material, lightmap page, emitters_only (flat: exact integers)
void main() {
  v_uv = vec4(a_uv0, a_lm.xy);
  int corner = int(a_tri_lm2.z);
  v_bary = vec3(corner == 1 ? 1.0 : 0.0, corner == 2 ? 1.0 : 0.0, corner == 3 ? 1.0 : 0.0);
  v_tri_lm01 = a_tri_lm01;
  v_tri_lm2 = a_tri_lm2;
  v_ids = ivec3(int(a_material), int(a_lm.z), a_info.y);
  gl_Position = a_m * vec4(a_pos - a_eye, 1.0);
  gl_Layer = a_info.x;
}
)";

// What both fragment shaders see (compiled after CompilePrograms' version line and defines:
// RAD_MASKS, some material is alpha-masked or double-sided; RAD_TEXTURED, some material has
// an albedo texture; RAD_LOD, the level-of-detail tree has simplified triangles).
inline const char* kFragmentPrelude = R"(
in vec4 v_uv;
in vec3 v_bary;
flat in vec4 v_tri_lm01;
flat in vec3 v_tri_lm2;
flat in ivec3 v_ids;
// Per material: kd + texture layer, ke, (alpha layer, alpha cutoff, double-sided, 0).
layout(std430, binding = 0) readonly buffer Materials { vec4 materials[]; };
layout(binding = 0) uniform sampler2DArray u_albedo;
// Kd, times the albedo texture where the material has one.
vec3 Albedo() {
  vec4 kd = materials[3 * v_ids.x];
  vec3 albedo = kd.rgb;
  if (kd.w >= 0.0) albedo *= texture(u_albedo, vec3(v_uv.xy, kd.w)).rgb;
  return albedo;
}
// The lightmap uv: interpolated on the scene's triangles; on a simplified one (which may span
// charts) the uv of its nearest corner. Without simplified triangles (RAD_LOD 0) the test is
// left out: llvmpipe runs both sides of it for every pixel (3% of a capture's time).
vec2 LightmapUv() {
#if !RAD_LOD
  return v_uv.zw;
#endif
  if (v_tri_lm2.z == 0.0) return v_uv.zw;
  if (v_bary.x >= v_bary.y && v_bary.x >= v_bary.z) return v_tri_lm01.xy;
  return v_bary.y >= v_bary.z ? v_tri_lm01.zw : v_tri_lm2.xy;
}
// Not a surface here: a hole of an alpha mask (the texture's alpha, unfiltered by mipmaps,
// under the cutoff, which
// has the material's alpha factor divided out: 2 when the factor makes every point a hole),
// or the back of a double-sided triangle (its mirrored copy is the surface there).
// Without masks nothing is discarded: the shader has no discard, so llvmpipe tests depth
// before shading and skips reading the material (half of a capture's GL time on the Cornell
// box: docs/baker.md "Where the capture's time goes").
bool Discarded() {
#if !RAD_MASKS
  return false;
#else
  vec4 a = materials[3 * v_ids.x + 2];
  if (a.z > 0.0 && !gl_FrontFacing) return true;
  if (a.y < 0.0) return false;
  // The base level: averaged (mipmapped) alpha under grazing views would close the holes.
  float alpha = a.x >= 0.0 ? textureLod(u_albedo, vec3(v_uv.xy, a.x), 0.0).a : 1.0;
  return alpha < a.y;
#endif
}
)";

// Shade: location 0 = Kd * H (alpha = 1 on back faces), location 1 = Ke.
inline const char* kShadeFragmentShader = R"(
layout(binding = 1) uniform sampler2DArray u_h;
layout(location = 0) out vec4 o_reflected;
layout(location = 1) out vec4 o_emitted;
void main() {
  if (Discarded()) discard;
  if (!gl_FrontFacing) {           // the inside of geometry: no light, counted
    o_reflected = vec4(0.0, 0.0, 0.0, 1.0);
    o_emitted = vec4(0.0);
    return;
  }
  o_emitted = vec4(materials[3 * v_ids.x + 1].rgb, 0.0);
  if (v_ids.z != 0) {
    o_reflected = vec4(0.0);
    return;
  }
  o_reflected = vec4(Albedo() * texture(u_h, vec3(LightmapUv(), float(v_ids.y))).rgb, 0.0);
}
)";

// Capture: location 0 = the fractions (fx, fy) of the bilinear lookup of the lightmap at the
// uv the pixel sees (RG32F), location 1 = what it is (R8UI, R16UI or R32UI: 0 nothing,
// RAD_BACK_FACE (0xff, 0xffff or 0xffffffff) a back face, else 1 + material, the emitter-only
// half's too), location 2 = the lookup's corner (R32UI; TransportRowBuilder::Corner), location 3 =
// the albedo it sees (textured scenes only). The lookup is TransportRowBuilder::Locate's, operation
// for operation in float (`precise`: no fused multiply-add), so the CPU gets the same bits without
// computing it per pixel. RAD_LIGHTMAP_W and RAD_LIGHTMAP_H: the lightmap pages' size in texels.
inline const char* kCaptureFragmentShader = R"(
layout(location = 0) out vec2 o_fraction;
layout(location = 1) out uint o_code;
layout(location = 2) out uint o_corner;
layout(location = 3) out vec4 o_albedo;
void main() {
  if (Discarded()) discard;
  o_fraction = vec2(0.0);
  o_corner = 0u;
  o_albedo = vec4(0.0);
  if (!gl_FrontFacing) {
    o_code = v_ids.z != 0 ? 0u : RAD_BACK_FACE;
    return;
  }
  o_code = 1u + uint(v_ids.x);
  if (v_ids.z != 0) return;
  const ivec2 size = ivec2(RAD_LIGHTMAP_W, RAD_LIGHTMAP_H);
  precise vec2 x = clamp(LightmapUv() * vec2(size) - 0.5, vec2(0.0), vec2(size - 1));
  ivec2 x0 = ivec2(x);
  o_fraction = x - vec2(x0);
  o_corner = uint((v_ids.y * size.y + x0.y) * size.x + x0.x) |
             (x0.x + 1 < size.x ? 0x80000000u : 0u) | (x0.y + 1 < size.y ? 0x40000000u : 0u);
#if RAD_TEXTURED
  o_albedo = vec4(Albedo(), 0.0);
#endif
}
)";

// One work group per hemicube; sums weight * value in double, deterministic tree reduction.
// Per hemicube: [0] reflected Kd*H + back-face weight, [1] visible Ke, [2] Ke of the
// emitters alone (no occluders; the layer's upper half).
inline const char* kReduceShader = R"(#version 450 core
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

}  // namespace rad::gl_shaders
