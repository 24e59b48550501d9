#include "sim/model.hpp"

#include "control/linalg.hpp"

namespace keyhole::sim {

WorldModel build_model(const Scene& scene) {
  WorldModel m;
  m.scene = scene;
  m.kin = robot::make_kinematic_model(scene.robot, scene.instrument);
  for (int i = 0; i < 6; ++i) m.q0[i] = scene.robot.q0[i];
  robot::forward(m.kin, m.q0, m.frames0);
  m.W0 = m.frames0.wrist();
  m.T0 = robot::tip(m.kin, m.frames0);
  m.J_r0 = robot::wrist_jacobian(m.frames0);
  if (control::hadamard_ratio(m.J_r0) < control::kSingularRatio) {
    throw SceneError({Diagnostic{SourceLoc{scene.file, 0, 0}, "robot.q0",
                                 "the arm is singular at q0 (J_r cannot be inverted)"}});
  }
  m.orifice = orifice::build_orifice(scene.orifice);
  m.wireframe = orifice::wireframe(m.orifice);
  m.wrist_held = orifice::holds_wrist(m.orifice) || scene.robot.wrist == WristKind::rigid;
  return m;
}

std::shared_ptr<const WorldModel> make_model(const Scene& scene) {
  return std::make_shared<const WorldModel>(build_model(scene));
}

}  // namespace keyhole::sim
