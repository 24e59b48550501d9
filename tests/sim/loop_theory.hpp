// The loop the sensor and tracking tests check against theory: the tip law with
// J_hat = J on the jacobian plant is, in W, m W'' + c W' = kp (W_d - W_measured),
// c = kd + the joints' friction seen at W (J_r^-T D J_r^-1, near isotropic at q0 and
// small beside kd).
#pragma once

#include <Eigen/LU>

#include "scene/scene.hpp"
#include "sim/model.hpp"

namespace keyhole::testing {

inline constexpr double kKp = 600.0, kKd = 300.0;

// default_scene() with those gains, dt 1 ms and one trial of that controller
inline Scene loop_scene_base(double ki) {
  Scene s = default_scene();
  s.name = "loop";
  s.dt = 1e-3;
  s.controller.kp = kKp;
  s.controller.ki = ki;
  s.controller.kd = kKd;
  TrialConfig t;
  t.name = "t";
  t.controller = s.controller;
  s.trials = {t};
  return s;
}

// the joints' viscous friction seen at W: tau = D qdot = D J_r^-1 W', f = J_r^-T tau
inline Mat3 friction_at_w(const sim::WorldModel& m) {
  const Mat3 Jr_inv = m.J_r0.inverse();
  Mat3 D = Mat3::Zero();
  for (int j = 0; j < 3; ++j) D(j, j) = m.scene.robot.joint_damping[j];
  return Jr_inv.transpose() * D * Jr_inv;
}

// c: kd plus the mean friction the joints add at W
inline double w_damping(const sim::WorldModel& m) { return kKd + friction_at_w(m).trace() / 3.0; }

}  // namespace keyhole::testing
