// What the browser page of `keyhole serve` draws: the snapshot's render::Frame
// (scene_frame.hpp) as JSON, split into a static part sent once (meshes, colours,
// camera, the network's topology) and a per-frame part (poses, node positions,
// strains, markers) kept short so that the foam network streams cheaply at 30 Hz.
// The fields are described in docs/serve-page.md. Lengths are in m throughout,
// numbers carry 6 significant digits (1 um at 1 m).
#pragma once

#include <string>

#include "render/frame.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"

namespace keyhole::serve {

// The static drawing data of `frame` (built by render::build_frame from `c`), a
// whole JSON object {"type":"scene",...}: each mesh file once (positions and
// normals in the file's coordinates, triangle indices), each instance's mesh,
// colour (linear 0..1), scale and flat flag, the snapshot's camera
// (render::scene_camera), the background, the network's springs and anchors as
// index pairs, the other lines' and the markers' colours, the trail so far and the
// image's field of view (null when the sensor has none). Throws
// std::runtime_error when a mesh file cannot be loaded (render::load_mesh).
std::string scene_json(const sim::WorldModel& model, const render::Frame& frame, const sim::Capture& c);

// Appends `"view":{...}` (no surrounding braces) for one instant: every instance's
// pose (position, quaternion x y z w), the network's node positions and each
// segment's strain (per mille, rounded), the other lines' end points and the
// markers' centres, in the order scene_json gave them. `frame` and `c` must be of
// the same trial as the scene message's (the counts do not change within a trial).
void append_view(const sim::WorldModel& model, const render::Frame& frame, const sim::Capture& c,
                 std::string& out);

// Both from a live trial (its capture_now() and render::build_frame).
std::string scene_json(const sim::Trial& trial);
void append_view(const sim::Trial& trial, std::string& out);

}  // namespace keyhole::serve
