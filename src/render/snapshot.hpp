// One snapshot: render a frame and write it as PNG.
#pragma once

#include <string>

#include "render/frame.hpp"
#include "render/renderer.hpp"

namespace keyhole::render {

// Renders `frame` at w x h and writes it to `path` (PNG). Throws std::runtime_error
// from the renderer or the PNG writer.
void render_png(Renderer& renderer, const Frame& frame, const Camera& camera, int w, int h,
                const std::string& path);

}  // namespace keyhole::render
