// The paper's simulated plant (§III-B): the tip follows the wrist through a given
// constant matrix, T = T0 + J (W - W0). Kinematic only: it exerts no force.
#pragma once

#include "scene/scene.hpp"

namespace keyhole::orifice {

struct JacobianPlant {
  Mat3 J = Mat3::Identity();
  Vec3 W0 = Vec3::Zero();  // m
  Vec3 T0 = Vec3::Zero();  // m

  Vec3 tip(const Vec3& W) const { return T0 + J * (W - W0); }
};

}  // namespace keyhole::orifice
