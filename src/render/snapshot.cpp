#include "render/snapshot.hpp"

#include <cstdint>
#include <vector>

#include "render/png.hpp"

namespace keyhole::render {

void render_png(Renderer& renderer, const Frame& frame, const Camera& camera, int w, int h,
                const std::string& path) {
  std::vector<std::uint8_t> rgb;
  renderer.render(frame, camera, w, h, rgb);
  write_png(path, w, h, rgb);
}

}  // namespace keyhole::render
