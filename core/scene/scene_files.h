// The files a scene consists of, for moving it between machines: the scene file and every
// file it references (OBJ: mtllib and the MTL's map_* textures; glTF: external buffers and
// images), named relative to the scene's directory. Names follow one strict rule
// (ValidateSceneFileName) so the server and the workers can lay them out under their own
// directories without any client-chosen path.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace rad {

// OK unless `name` breaks the rule: relative, '/'-separated, 1..16 components, each
// [A-Za-z0-9._-]+ not starting with '.', at most 255 characters in all. The message names
// `field`.
absl::Status ValidateSceneFileName(const std::string& name, const std::string& field);

struct SceneFileRef {
  std::string name;  // relative to the scene's directory, '/'-separated
  std::string path;  // on this machine
};

// The scene file first, then its dependencies (each once). INVALID_ARGUMENT naming the
// referencing file for a reference outside the scene's directory or one that breaks the
// name rule; NOT_FOUND for a missing file.
absl::StatusOr<std::vector<SceneFileRef>> SceneFiles(const std::string& scene_path);

}  // namespace rad
