// What the renderer draws: a backend-neutral description of one instant of a trial,
// in the robot frame (m). The simulator fills it; a backend turns it into pixels.
#pragma once

#include <string>
#include <vector>

#include "core/types.hpp"

namespace keyhole::render {

struct Rgb {
  float r = 0.f, g = 0.f, b = 0.f;  // linear 0..1
};

// A mesh file (path as given in the scene, resolved by the caller) scaled by
// `scale` along its own axes, then placed by `pose` (mesh coordinates -> robot
// frame), drawn lit and shaded in `colour`, or unlit in exactly `colour` when `flat`
// (so that a test can find it by its pixels).
struct MeshInstance {
  std::string mesh;
  Iso3 pose = Iso3::Identity();
  Rgb colour{0.7f, 0.7f, 0.72f};
  Vec3 scale = Vec3::Ones();
  bool flat = false;
};

struct Segment {  // e.g. one spring, coloured by strain
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();
  Rgb colour;
};

struct Marker {  // a small sphere: the target, W, the tip
  Vec3 p = Vec3::Zero();
  double radius = 0.003;  // m
  Rgb colour;
};

struct Camera {
  Vec3 position = Vec3(0.9, -0.6, 0.3);
  Vec3 look_at = Vec3(0.25, 0.15, -0.3);
  Vec3 up = Vec3(0, 0, 1);
  double fov_deg = 40.0;  // vertical field of view
  double z_near = 0.02;   // m, depth range of the projection
  double z_far = 20.0;    // m
};

struct Frame {
  std::vector<MeshInstance> meshes;
  std::vector<Segment> lines;
  std::vector<Marker> markers;
  std::vector<Vec3> trail;  // the tip's past positions, oldest first
  Rgb trail_colour{0.95f, 0.75f, 0.1f};
  Rgb background{0.12f, 0.13f, 0.16f};
};

}  // namespace keyhole::render
