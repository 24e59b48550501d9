// The immutable world model: everything a trial needs, built once from a scene.
// Trials read it concurrently and never change it.
#pragma once

#include <memory>

#include "orifice/orifice.hpp"
#include "robot/kinematics.hpp"
#include "scene/scene.hpp"

namespace keyhole::sim {

struct WorldModel {
  Scene scene;
  robot::KinematicModel kin;
  robot::Joints q0;        // rad
  robot::Frames frames0;   // DH frames at q0
  Vec3 W0 = Vec3::Zero();  // m, wrist centre at q0
  Vec3 T0 = Vec3::Zero();  // m, instrument tip at q0 (the plant's T0 too)
  Mat3 J_r0 = Mat3::Zero();
  orifice::OrificeModel orifice;
  orifice::Wireframe wireframe;  // the orifice's lines, once (the page draws them)
  // joints 4-6 built fixed: the jacobian plant holds them, and a rigid holder too
  bool wrist_held = true;
};

// Throws SceneError (located at the robot keys) when the start pose is unusable,
// e.g. J_r singular at q0.
WorldModel build_model(const Scene& scene);
// The same, shared: what a Trial holds (it keeps its model alive).
std::shared_ptr<const WorldModel> make_model(const Scene& scene);

}  // namespace keyhole::sim
