// Embree 3 as an independent oracle (tests) and baseline (rad-bench): one triangle geometry
// over the same positions, robust (watertight) mode, single rays through rtcIntersect1.
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <vector>

#include "core/trace/ray.h"

namespace rad {

class EmbreeScene {
 public:
  // monitor: optional rtcSetDeviceMemoryMonitorFunction callback (benchmark memory).
  explicit EmbreeScene(const std::vector<vec3>& positions, bool robust = true,
                       RTCMemoryMonitorFunction monitor = nullptr) {
    device_ = rtcNewDevice(nullptr);
    if (monitor) rtcSetDeviceMemoryMonitorFunction(device_, monitor, nullptr);
    scene_ = rtcNewScene(device_);
    if (robust) rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    const size_t n = positions.size();
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float), n));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), n / 3));
    for (size_t i = 0; i < n; ++i) {
      v[3 * i] = positions[i].x;
      v[3 * i + 1] = positions[i].y;
      v[3 * i + 2] = positions[i].z;
      idx[i] = static_cast<uint32_t>(i);
    }
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene_);
  }
  ~EmbreeScene() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // Closest hit in [0, ray.tmax]; t = inf and triangle = ~0 when nothing is hit.
  Hit Intersect(const Ray& r) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray.org_x = r.origin.x;
    rh.ray.org_y = r.origin.y;
    rh.ray.org_z = r.origin.z;
    rh.ray.dir_x = r.dir.x;
    rh.ray.dir_y = r.dir.y;
    rh.ray.dir_z = r.dir.z;
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = r.tmax;
    rh.ray.mask = ~0u;
    rh.ray.flags = 0;
    rh.ray.time = 0.0f;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &ctx, &rh);
    Hit h;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
    h.t = rh.ray.tfar;
    h.triangle = rh.hit.primID;
    h.b1 = rh.hit.u;
    h.b2 = rh.hit.v;
    return h;
  }

 private:
  RTCDevice device_;
  RTCScene scene_;
};

}  // namespace rad
