#include "worker/bake/egl_context.h"

#include <vector>

#define EGL_EGLEXT_PROTOTYPES
#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include "absl/strings/str_cat.h"

namespace rad {
namespace {

std::string EglError(const char* what) {
  return absl::StrCat(what, " failed (EGL error 0x", absl::Hex(eglGetError()), ")");
}

}  // namespace

absl::StatusOr<std::unique_ptr<EglContext>> EglContext::Create(const EglOptions& options) {
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (!get_platform_display)
    return absl::UnavailableError(
        "EGL: eglGetPlatformDisplayEXT is missing (no EGL_EXT_platform_base)");
  std::unique_ptr<EglContext> ctx(new EglContext());
  EGLDisplay dpy = EGL_NO_DISPLAY;
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  const std::string exts = client_ext ? client_ext : "";
  auto open_device = [&](int index) -> absl::Status {
    if (!query_devices) return absl::UnavailableError("EGL: no EGL_EXT_device_enumeration");
    EGLint count = 0;
    if (!query_devices(0, nullptr, &count) || count <= 0)
      return absl::UnavailableError("EGL: no devices");
    std::vector<EGLDeviceEXT> devices(count);
    query_devices(count, devices.data(), &count);
    if (index >= count)
      return absl::InvalidArgumentError(
          absl::StrCat("--gpu ", index, ": only ", count, " EGL device(s)"));
    dpy = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[index], nullptr);
    ctx->platform_ = absl::StrCat("device ", index);
    return absl::OkStatus();
  };
  if (options.gpu >= 0) {
    if (auto st = open_device(options.gpu); !st.ok()) return st;
  } else if (exts.find("EGL_MESA_platform_surfaceless") != std::string::npos) {
    dpy = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    ctx->platform_ = "surfaceless";
  } else {
    if (auto st = open_device(0); !st.ok()) return st;
  }
  if (dpy == EGL_NO_DISPLAY) return absl::UnavailableError(EglError("eglGetPlatformDisplayEXT"));
  EGLint major = 0, minor = 0;
  if (!eglInitialize(dpy, &major, &minor)) return absl::UnavailableError(EglError("eglInitialize"));
  ctx->display_ = dpy;
  if (!eglBindAPI(EGL_OPENGL_API)) return absl::UnavailableError(EglError("eglBindAPI(OpenGL)"));
  const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                            4,
                            EGL_CONTEXT_MINOR_VERSION,
                            5,
                            EGL_CONTEXT_OPENGL_PROFILE_MASK,
                            EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                            EGL_NONE};
  EGLContext c = eglCreateContext(dpy, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
  if (c == EGL_NO_CONTEXT) return absl::UnavailableError(EglError("eglCreateContext(GL 4.5 core)"));
  ctx->context_ = c;
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, c))
    return absl::UnavailableError(EglError("eglMakeCurrent"));
  ctx->renderer_ = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  ctx->version_ = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return ctx;
}

EglContext::~EglContext() {
  if (display_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context_) eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }
}

}  // namespace rad
