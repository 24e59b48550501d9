// Private to src/render: the one backend factory a build provides (EGL when the
// build found it, else a stub saying it was built without EGL).
#pragma once

#include <memory>
#include <string>

#include "render/renderer.hpp"

namespace keyhole::render::detail {

std::unique_ptr<Renderer> make_backend(std::string* why_not);

}  // namespace keyhole::render::detail
