// Headless OpenGL 4.5 core context through EGL: no X server, no window.
// - Mesa (llvmpipe or a GPU driver): the surfaceless platform (EGL_MESA_platform_surfaceless).
// - NVIDIA: the device platform (EGL_EXT_platform_device), device `gpu` from eglQueryDevicesEXT.
// The context is current on the creating thread only. One per worker process.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace rad {

struct EglOptions {
  int gpu = -1;  // -1: surfaceless platform (falls back to device 0); N >= 0: EGL device N
};

class EglContext {
 public:
  static absl::StatusOr<std::unique_ptr<EglContext>> Create(const EglOptions& options);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  const std::string& renderer() const { return renderer_; }  // GL_RENDERER
  const std::string& version() const { return version_; }    // GL_VERSION
  const std::string& platform() const { return platform_; }  // "surfaceless" or "device N"

 private:
  EglContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string renderer_, version_, platform_;
};

}  // namespace rad
