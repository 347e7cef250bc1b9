// What the scene loaders (one file per format) share inside core/scene/. Not for use
// elsewhere: LoadScene (scene_loader.h) is the entry point.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/scene/scene.h"
#include "core/scene/scene_loader.h"

namespace rad::scene_internal {

// NOT_FOUND unless `path` is a regular file; RESOURCE_EXHAUSTED over limits.max_file_bytes.
absl::Status CheckFileSize(const std::string& path, const SceneLimits& limits);

// Decodes an image with OpenImageIO, from a file or from memory (glTF buffers). 8- and 16-bit
// integer images are sRGB-encoded (as glTF and MTL colour textures are); float images linear.
// `name` says where the image comes from in error messages. Only PNG, JPEG, OpenEXR and
// Radiance HDR are decoded, told apart by their first bytes (never by the file name, so no
// other OpenImageIO reader sees a client's bytes); the size and channels are checked against
// `limits` from the header, before anything is allocated, and *scene_texels (the texels the
// scene's textures decoded so far) against limits.max_scene_texture_pixels. The image is read
// in strips: decoding takes the 12 bytes a texel the texture keeps and little more.
absl::StatusOr<Texture> DecodeTexture(const std::string& name, const std::string& path,
                                      const std::vector<unsigned char>* bytes,
                                      const SceneLimits& limits, uint64_t* scene_texels);

// The sRGB encoding of a linear value (undoes the decoding of 8/16-bit images for data
// textures: metallic-roughness, MTL map_d).
float LinearToSrgb(float c);

// The formats (obj_loader.cc, gltf_loader.cc): triangles, materials and textures appended to
// *scene; LoadScene then drops degenerate triangles and checks materials.
absl::Status LoadObj(const std::string& path, const SceneLimits& limits, Scene* scene);
absl::Status LoadGltf(const std::string& path, const SceneLimits& limits, Scene* scene);

}  // namespace rad::scene_internal
