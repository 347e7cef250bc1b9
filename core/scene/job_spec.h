// The one place that converts the JobSpec protobuf (and its JSON file form) into core types,
// applies defaults and validates ranges. Errors name the spec field: "bake.texel_size=-1:
// must be > 0". Defaults that depend on the scene (texel size, camera) need its bounds.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "core/scene/scene.h"
#include "core/util/math.h"
#include "radiosity/v1/job_spec.pb.h"

namespace rad {

struct BakeSettings {
  double texel_size = 0;         // world units per texel edge
  int hemicube_resolution = 64;  // pixels, even
  int max_passes = 64;
  double tolerance = 1e-3;  // relative L1 remaining-error target
  double interpolation_threshold = 0.04;
  int adaptive_step = 8;     // power of two; 1 = no adaptive grid
  int max_page_size = 2048;  // texels
  int batch_size = 0;        // hemicubes per batch; 0 = DefaultBatchSize
  // Memory for transport rows (core/bake/transport.h), MiB per gatherer; 0 = no transport
  // (every pass renders every gathered hemicube).
  int transport_memory_mb = 4096;
  bool extrapolate = true;
  // Gather level of detail: largest error of a simplified mesh, hemicube pixels at its
  // distance; 0 = full geometry (worker/bake/gl_gatherer.h).
  double lod_pixels = 0.5;
};

struct CameraSettings {
  std::string name;  // the scene camera used as the base ("" for none)
  dvec3 position{0.0}, look_at{0.0}, up{0.0, 1.0, 0.0};
  double vertical_fov_deg = 39.3077;
};

struct ImageSettings {
  int width = 512, height = 512, samples_per_pixel = 16;
};

struct TraceSettings {
  int max_depth = 4, glossy_rays = 16, tile_size = 32;
  int octree_max_depth = 16, octree_leaf_size = 32;
};

struct ProbeSpec {
  dvec3 position{0.0}, normal{0.0};
};

struct JobSettings {
  BakeSettings bake;
  EnvironmentSettings environment;  // core/scene/environment.h
  CameraSettings camera;
  ImageSettings image;
  TraceSettings trace;
  std::vector<ProbeSpec> probes;
  uint64_t seed = 0;
  bool bake_only = false;
};

// Parses the JSON form (protobuf's JSON mapping; lowerCamelCase and snake_case accepted).
// Unknown fields are INVALID_ARGUMENT naming the field; `source` prefixes messages.
absl::StatusOr<radiosity::v1::JobSpec> ParseJobSpecJson(const std::string& json,
                                                        const std::string& source);
absl::StatusOr<radiosity::v1::JobSpec> ReadJobSpecFile(const std::string& path);

// Applies defaults (some relative to the scene's bounds, the camera from the scene's cameras:
// the one camera.name names, else the first; without cameras the default view of `scene`,
// default_view.h, or from -z when it is null) and validates every field.
absl::StatusOr<JobSettings> ResolveJobSpec(const radiosity::v1::JobSpec& spec,
                                           const Aabb& scene_bounds,
                                           const std::vector<SceneCamera>& scene_cameras = {},
                                           const Scene* scene = nullptr);

// The spec of an image stage that renders a finished bake: the bake's settings (report.json
// `settings`) with the user spec's camera, image, trace and seed fields laid over them,
// field by field. A `bake` field that differs from the bake's is INVALID_ARGUMENT (a
// finished bake cannot change); so are probes (they belong to the bake). seed 0 (the proto3
// default, indistinguishable from absent) keeps the bake's seed.
absl::StatusOr<radiosity::v1::JobSpec> TraceSpecFromBake(const nlohmann::json& baked_settings,
                                                         const radiosity::v1::JobSpec* user,
                                                         const std::string& source);

// The settings actually used, for report.json (snake_case, the JobSpec field names).
nlohmann::json SettingsToJson(const JobSettings& s);

// Hemicubes per batch whose render targets fit in 128 MiB (216 N^2 bytes each).
int DefaultBatchSize(int hemicube_resolution);

}  // namespace rad
