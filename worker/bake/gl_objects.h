// Small RAII owners of GL object names, so a gatherer that fails half-way through its set-up
// leaks nothing and its destructor is not a list of glDelete calls. Move-only; the context
// that created an object must be current when its owner dies. Header-only.
#pragma once

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <utility>

namespace rad::gl {

template <void (*Delete)(GLuint)>
class Object {
 public:
  Object() = default;
  explicit Object(GLuint name) : name_(name) {}
  ~Object() { reset(); }
  Object(Object&& o) noexcept : name_(std::exchange(o.name_, 0)) {}
  Object& operator=(Object&& o) noexcept {
    if (this != &o) {
      reset();
      name_ = std::exchange(o.name_, 0);
    }
    return *this;
  }
  Object(const Object&) = delete;
  Object& operator=(const Object&) = delete;
  GLuint get() const { return name_; }
  explicit operator bool() const { return name_ != 0; }
  void reset() {
    if (name_) Delete(name_);
    name_ = 0;
  }

 private:
  GLuint name_ = 0;
};

inline void DeleteBuffer(GLuint n) { glDeleteBuffers(1, &n); }
inline void DeleteTexture(GLuint n) { glDeleteTextures(1, &n); }
inline void DeleteFramebuffer(GLuint n) { glDeleteFramebuffers(1, &n); }
inline void DeleteVertexArray(GLuint n) { glDeleteVertexArrays(1, &n); }
inline void DeleteProgram(GLuint n) { glDeleteProgram(n); }
inline void DeleteShader(GLuint n) { glDeleteShader(n); }

using Buffer = Object<DeleteBuffer>;
using Texture = Object<DeleteTexture>;
using Framebuffer = Object<DeleteFramebuffer>;
using VertexArray = Object<DeleteVertexArray>;
using Program = Object<DeleteProgram>;
using Shader = Object<DeleteShader>;

inline Buffer CreateBuffer() {
  GLuint n = 0;
  glCreateBuffers(1, &n);
  return Buffer(n);
}
inline Texture CreateTexture(GLenum target) {
  GLuint n = 0;
  glCreateTextures(target, 1, &n);
  return Texture(n);
}
inline Framebuffer CreateFramebuffer() {
  GLuint n = 0;
  glCreateFramebuffers(1, &n);
  return Framebuffer(n);
}
inline VertexArray CreateVertexArray() {
  GLuint n = 0;
  glCreateVertexArrays(1, &n);
  return VertexArray(n);
}

}  // namespace rad::gl
