// Built instead of egl_backend.cpp where CMake found no EGL / OpenGL.
#include "render/backend.hpp"

namespace keyhole::render::detail {

std::unique_ptr<Renderer> make_backend(std::string* why_not) {
  if (why_not) *why_not = "renderer: keyhole was built without EGL (no libEGL / libOpenGL found)";
  return nullptr;
}

}  // namespace keyhole::render::detail
