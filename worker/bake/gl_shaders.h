// The GLSL of the hemicube gatherer (worker/bake/gl_gatherer.cc): the draw shaders (every
// surface with Ke + Kd * H of the previous pass; back faces flagged) and the compute shader
// that reduces each hemicube with the weight map. Included by gl_gatherer.cc only.
#pragma once

namespace rad::gl_shaders {

inline const char* kVertexShader = R"(#version 450 core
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

inline const char* kFragmentShader = R"(#version 450 core
in vec2 v_uv0;
in vec3 v_lm;
flat in int v_material;
layout(std430, binding = 0) readonly buffer Materials { vec4 materials[]; };  // kd+layer, ke
layout(binding = 0) uniform sampler2DArray u_albedo;
layout(binding = 1) uniform sampler2DArray u_h;
uniform bool u_emitters_only;
// Capture (transport rows): location 0 holds what the pixel sees instead of Kd * H:
// (lightmap u, v, 1 + page + 256 * material, 0); location 2 the albedo the pixel sees.
uniform bool u_capture;
layout(location = 0) out vec4 o_reflected;  // Kd * H; alpha = 1 on back faces
layout(location = 1) out vec4 o_emitted;    // Ke
layout(location = 2) out vec4 o_albedo;     // capture only
void main() {
  if (!gl_FrontFacing) {           // the inside of geometry: no light, counted
    o_reflected = vec4(0.0, 0.0, 0.0, 1.0);
    o_emitted = vec4(0.0);
    o_albedo = vec4(0.0);
    return;
  }
  o_emitted = vec4(materials[2 * v_material + 1].rgb, 0.0);
  if (u_emitters_only) {
    o_reflected = vec4(0.0);
    o_albedo = vec4(0.0);
    return;
  }
  vec4 kd = materials[2 * v_material];
  vec3 albedo = kd.rgb;
  if (kd.w >= 0.0) albedo *= texture(u_albedo, vec3(v_uv0, kd.w)).rgb;
  if (u_capture) {
    o_reflected = vec4(v_lm.xy, 1.0 + v_lm.z + 256.0 * float(v_material), 0.0);
    o_albedo = vec4(albedo, 0.0);
    return;
  }
  o_reflected = vec4(albedo * texture(u_h, v_lm).rgb, 0.0);
  o_albedo = vec4(0.0);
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
