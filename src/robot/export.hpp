// The scene's robot and instrument as MJCF (MuJoCo) or URDF (ROS, PyBullet): the
// same bodies, inertias, joints, damping and limits that keyhole simulates, built
// from the modified DH table. See docs/scene-format.md.
#pragma once

#include <string>

#include "scene/scene.hpp"

namespace keyhole::robot {

// MJCF: bodies link1..link6 and instrument, hinges q1..q6 (damping and range from the
// scene: the passive joints' damping too), sites W (the wrist centre) and T (the tip),
// Euler at time.dt, gravity, contacts off; geoms for drawing only (no mass), the
// instrument's capsule of the scene's radius and length; a keyframe "q0" at the
// scene's robot.q0; motors tau1..tau3 on the active joints (gear 1, N m; ctrlrange
// from robot.torque_limit where one is set). A rigid wrist has no hinges 4-6: its
// bodies are welded at q0.
std::string export_mjcf(const Scene& scene);

// URDF: links base, link1..link6, instrument and tip (a massless frame at T), revolute
// joints q1..q6 with limits and damping (fixed ones for a rigid wrist), fixed joints
// for the instrument and the tip. W is link4's origin. Each link has a collision
// cylinder from its frame to the next one's origin (0.02 m, MJCF's capsules), the
// instrument one of its radius and length; with `mesh_dir` (keyhole's
// assets/apollo, absolute), link i's visual is mesh_dir/link<i>.obj in its DH frame,
// else the collision cylinder.
std::string export_urdf(const Scene& scene, const std::string& mesh_dir = "");

}  // namespace keyhole::robot
