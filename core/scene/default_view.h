// The view of a scene without cameras (and a spec without camera.position/look_at): from the
// side the scene opens towards. The signed projected area of all surfaces seen from a
// direction, sum(area * (-n . d)), is zero for every closed surface (what is seen front-on
// from outside is hidden behind back faces), so it measures the openings: a Cornell box open
// towards -z scores its missing wall's area when looked at along +z, and a box open towards +z
// when looked at along -z. Of the six axis directions the highest score wins (ties: along +z,
// the view from -z, first). Without an opening, a scene whose faces point inwards (a closed
// room) is seen from inside, from the bounding box's centre; any other from -z. No occlusion
// is computed (it needs no ray tracing, so the bake and the tracer choose alike).
#pragma once

#include "core/scene/scene.h"

namespace rad {

struct DefaultView {
  dvec3 direction{0.0, 0.0, 1.0};  // unit: the camera looks along it
  dvec3 up{0.0, 1.0, 0.0};
  bool inside = false;  // a closed room: the eye is the bounding box's centre
};

DefaultView ChooseDefaultView(const Scene& scene);

}  // namespace rad
