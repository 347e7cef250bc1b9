// The Cycles reference of the Cornell box as error measure for bakes (rad-bench bake and
// its transport comparison): planar pixel blocks of the reference image, the points their
// pixel centres see, and the relative L1 of a lightmap's radiance there.
#pragma once

#include <string>
#include <vector>

#include "core/bake/atlas.h"
#include "core/bake/lightmap.h"
#include "core/bake/probes.h"
#include "core/scene/scene.h"

namespace rad {

// Pixel blocks of the reference that see one planar surface, with the hit points of their
// pixel centres (same pinhole camera as bench/cycles/render_cornell.py).
struct Block {
  std::vector<ProbeSpec> points;
  vec3 reference{0.0f};
};

// The planar block x block pixel blocks of the reference EXR (none, with a message on stderr,
// when it cannot be read).
std::vector<Block> ReferenceBlocks(const Scene& s, const std::string& exr, int block);

// Mean relative L1 of the lightmap's radiance against the blocks' reference (NaN for none).
double BlockError(const Scene& s, const Atlas& a, const Lightmap& lm,
                  const std::vector<Block>& blocks);

}  // namespace rad
