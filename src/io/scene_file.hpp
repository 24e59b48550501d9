// Scene loading with the renderer's mesh checks (render/ through parse/parse.hpp's
// MeshCheck): above both the parser and the renderer, so in keyhole_core, which
// links both; keyhole_scene and keyhole_physics stay free of render/.
#pragma once

#include <string>
#include <vector>

#include "parse/parse.hpp"

namespace keyhole {

// Reads, overrides and validates a scene. `overrides` are `PATH=VALUE` strings
// applied before validation. Throws SceneError with every problem found.
// The render meshes are resolved and loaded.
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});

// Same, from text already in memory (`file` names it in messages).
Scene parse_scene(const std::string& text, const std::string& file,
                  const std::vector<std::string>& overrides = {});

// resolved_yaml with the renderer's built-in meshes.
std::string resolved_yaml_render(const Scene& scene);

}  // namespace keyhole
