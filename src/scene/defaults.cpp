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

  s.orifice = default_orifice(OrificeType::jacobian);

  s.controller.type = ControllerType::tip;
  // low impedance at W (paper §II-B): a 10 mm error pulls with 0.6 N
  s.controller.kp = 60.0;
  s.controller.ki = 20.0;
  s.controller.kd = 30.0;
  s.controller.J_hat0 = s.orifice.jacobian;
  s.controller.broyden = BroydenConfig{};

  s.metrics.tolerance = 5e-4;
  return s;
}

// The default robot holds the shaft along +y from W0 = (0.25, 0, -0.30) to
// T0 = (0.25, 0.30, -0.30); each orifice sits on that shaft.
OrificeConfig default_orifice(OrificeType type) {
  OrificeConfig o;
  o.type = type;
  o.jacobian << -0.5, 0, 0, 0, 1, 0, 0, 0, -0.5;  // eq. 8
  o.axis = Vec3(0, 1, 0);
  switch (type) {
    case OrificeType::jacobian:
      o.point = Vec3::Zero();
      break;
    case OrificeType::fulcrum:
      // A 0.10 m from the tip: the lever of eq. 7 gives J = diag(-0.5, 1, -0.5)
      o.point = Vec3(0.25, 0.20, -0.30);
      break;
    case OrificeType::foam: {
      // paper §V: a clamping jaw covered with ~2 cm of foam; its near face 0.10 m
      // from the tip. Flexible polyurethane foam: E of order 10-100 kPa (Gibson &
      // Ashby, Cellular Solids, 2nd ed., 1997); 30 kPa here. The jaw lightly squeezes
      // the foam, 0.5 mm onto the 11 mm probe (wall at 10.5 mm).
      o.point = Vec3(0.25, 0.20, -0.30);
      // NetworkConfig's own defaults: rings every 5 mm, 8 spokes, held at 40 mm,
      // 10 ms relaxation, 2000 N/m contacts, a gel-lubricated probe (friction 0.1)
      NetworkConfig& n = o.network;
      // flexible PU foam is linear to ~5 % compression, then follows a plateau of
      // roughly a tenth of its initial stiffness (Gibson & Ashby, ch. 5)
      n.plateau_strain = 0.05;
      n.plateau_ratio = 0.1;
      // creep and stiction: see docs/orifices.md (values not checked against a
      // measurement of this foam)
      n.long_term_ratio = 0.8;
      n.creep_time = 2.0;
      n.static_friction = 0.15;
      // the wall layer: half the foam between the channel and the middle ring
      n.sections = {NetworkSection{0.02, 0.0105, 30e3, 30e3, 0.00775, 30e3, 30e3, 30e3}};
      break;
    }
    case OrificeType::rectal: {
      // the anal verge 0.13 m from the tip, the channel along the probe. Sphincter:
      // 30 mm of relaxed muscle (E ~ 30 kPa: shear modulus ~10 kPa by supersonic shear imaging, Gennisson et al., Ultrasound Med
      // Biol 36:789, 2010, times 3) squeezing the probe 3 mm. Rectum: a wider channel
      // (12 mm) held by perirectal fat (3.25 kPa, Samani et al., Phys Med Biol 52:1565,
      // 2007) laterally and posteriorly, and by the prostate anteriorly (55-63 kPa,
      // Krouskop et al., Ultrasonic Imaging 20:260, 1998). The rectal wall itself is a
      // 3 mm layer of 5.18 MPa (human rectal and sigmoid tissue in tension, Christensen
      // et al., SpringerPlus 4, 2015, doi:10.1186/s40064-015-0922-x): a tube that moves
      // as a whole in the soft fat.
      o.point = Vec3(0.25, 0.17, -0.30);
      // NetworkConfig's defaults but for a coarser, wider channel
      NetworkConfig& n = o.network;
      n.spacing = 0.01;
      n.outer_radius = 0.05;
      // quasi-linear viscoelastic wall (see docs/orifices.md): relaxes to half its
      // instantaneous stiffness in ~5 s; lubricated stiction above sliding
      n.long_term_ratio = 0.5;
      n.creep_time = 5.0;
      n.static_friction = 0.15;
      n.sections = {NetworkSection{0.03, 0.008, 30e3, 30e3, 0.005, 30e3, 30e3, 30e3},
                    NetworkSection{0.10, 0.012, 10e3, 5.18e6, 0.003, 3.25e3, 60e3, 3.25e3}};
      break;
    }
  }
  return o;
}

const char* to_string(WristKind w) { return w == WristKind::passive ? "passive" : "rigid"; }

}  // namespace keyhole
