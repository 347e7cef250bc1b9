// A large textured scene made in code, for the gather's level-of-detail test and the scale
// benchmark (rad-bench scale): the Cornell box (scenes/cornell_box, millimetres) with a bumpy
// sphere of a chosen size on its floor, textured with a checker (latitude-longitude uv),
// written as OBJ + MTL + PNG so it goes through the same loader as a user's file.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"

namespace rad::testing {

// Writes DIR/scale_<triangles>.obj (the box, 32 triangles, then the sphere of about
// `sphere_triangles` triangles), DIR/scale.mtl and DIR/checker.png; returns the OBJ's path.
// `cornell_dir` holds cornell_box.obj/.mtl.
absl::StatusOr<std::string> WriteScaleScene(const std::string& dir, const std::string& cornell_dir,
                                            int64_t sphere_triangles);

}  // namespace rad::testing
