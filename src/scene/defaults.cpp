// Documented defaults of every scene key. Apollo's link masses and inertias are not
// published; these are plausible values for a light arm of this size (aluminium
// links of 0.25 m and 0.30 m, a small gimbal wrist, a 0.3 kg ultrasound probe),
// with rod inertias m l^2 / 12 about the COM. docs/scene-reference.md lists them.
#include <numbers>

#include "scene/scene.hpp"

namespace keyhole {

Scene default_scene() {
  const double pi = std::numbers::pi;
  Scene s;
  s.name = "scene";
  s.seed = 0;
  s.duration = 10.0;
  s.dt = 1e-3;
  s.log_dt = 0.01;

  RobotConfig& r = s.robot;
  // nominal pose: upper arm horizontal, forearm down (elbow at 90 deg, where J_r is
  // best conditioned), W 0.25 m out and 0.30 m below the shoulder, the wrist mid-range
  // (q5 = -pi/2 puts the shaft 90 deg from joint 4's axis, away from the wrist's
  // singular edge) and the shaft along +y, the insertion axis of the paper.
  r.q0 = {0.0, 0.0, 0.0, -pi / 2, -pi / 2, 0.0};
  // link 1: shoulder housing turning about the vertical axis
  r.links[0] = {4.0, Vec3(0, 0, 0), Vec3(0.02, 0.02, 0.02)};
  // link 2: upper arm along x2, 0.25 m
  r.links[1] = {2.0, Vec3(0.125, 0, 0), Vec3(0.002, 0.0104, 0.0104)};
  // link 3: forearm along -y3 to W, 0.30 m
  r.links[2] = {1.5, Vec3(0, -0.15, 0), Vec3(0.01125, 0.0015, 0.01125)};
  // links 4-6: the gimbal of the passive wrist, centred on W
  r.links[3] = {0.30, Vec3::Zero(), Vec3(5e-4, 5e-4, 5e-4)};
  r.links[4] = {0.20, Vec3::Zero(), Vec3(3e-4, 3e-4, 3e-4)};
  r.links[5] = {0.10, Vec3::Zero(), Vec3(1e-4, 1e-4, 1e-4)};
  // motor + gearbox viscous friction on the active joints gives the low-impedance
  // PI its damping; the passive wrist turns freely with a little damping
  r.joint_damping = {0.5, 0.5, 0.3, 0.01, 0.01, 0.01};
  r.q_min = {-pi, -pi, -pi, -pi, -pi, -pi};
  r.q_max = {pi, pi, pi, pi, pi, pi};
  r.gravity_compensation = 1.0;
  r.gravity = Vec3(0, 0, -9.81);

  InstrumentConfig& in = s.instrument;
  in.length = 0.30;
  in.axis = Vec3(0, 0, 1);
  in.mass = 0.30;
  in.com_distance = 0.15;
  // a 0.3 m, 0.3 kg probe as a rod: m l^2 / 12 across, thin along
  in.inertia = Vec3(2.25e-3, 2.25e-3, 1.0e-4);

  // the jacobian orifice, at its kind's defaults (orifice/jacobian.cpp: the paper's J)
  s.orifice = OrificeConfig{};

  s.controller.type = ControllerType::tip;
  // low impedance at W (paper §II-B): a 10 mm error pulls with 0.6 N
  s.controller.kp = 60.0;
  s.controller.ki = 20.0;
  s.controller.kd = 30.0;
  s.controller.J_hat0 = paper_jacobian();
  s.controller.broyden = BroydenConfig{};

  s.metrics.tolerance = 5e-4;
  return s;
}

Mat3 paper_jacobian() {
  Mat3 J;
  J << -0.5, 0, 0, 0, 1, 0, 0, 0, -0.5;  // eq. 8
  return J;
}

const char* to_string(WristKind w) { return w == WristKind::passive ? "passive" : "rigid"; }

}  // namespace keyhole
