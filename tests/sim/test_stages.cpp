// The orifice stage's map between the shaft and the joints (sim/stages.hpp
// shaft_jacobian): the shaft's motion per joint against the forward kinematics'
// finite differences, and its transpose against the stage's torques.
#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "io/scene_file.hpp"
#include "robot/kinematics.hpp"
#include "sim/model.hpp"
#include "sim/stages.hpp"

namespace keyhole {
namespace {

TEST(ShaftJacobian, IsTheForwardKinematicsDerivative) {
  const Scene s = load_scene(std::string(KEYHOLE_SOURCE_DIR) + "/scenes/orifices/rectal.yaml");
  const auto model = sim::make_model(s);
  robot::Joints q = model->q0;
  q += robot::Joints(0.05, -0.04, 0.03, 0.2, -0.1, 0.3);  // off the start pose, every joint turned
  const robot::Frames f = robot::forward(model->kin, q);
  const Mat6 J = sim::stage::shaft_jacobian(f, f.wrist());
  const double h = 1e-7;
  for (int j = 0; j < 6; ++j) {
    robot::Joints qp = q, qm = q;
    qp[j] += h;
    qm[j] -= h;
    const robot::Frames fp = robot::forward(model->kin, qp), fm = robot::forward(model->kin, qm);
    const Vec3 dW = (fp.wrist() - fm.wrist()) / (2.0 * h);
    // the shaft's (link 6's) rotation over the step, as a rotation vector
    const Eigen::AngleAxisd aa(fp.f[6].linear() * fm.f[6].linear().transpose());
    const Vec3 dtheta = aa.angle() * aa.axis() / (2.0 * h);
    EXPECT_LE((J.col(j).head<3>() - dW).norm(), 1e-6 * std::max(1.0, dW.norm())) << "joint " << j + 1;
    EXPECT_LE((J.col(j).tail<3>() - dtheta).norm(), 1e-6) << "joint " << j + 1;
  }
}

TEST(ShaftJacobian, ItsTransposeIsTheStagesTorques) {
  const Scene s = load_scene(std::string(KEYHOLE_SOURCE_DIR) + "/scenes/orifices/foam.yaml");
  const auto model = sim::make_model(s);
  const robot::Frames f = robot::forward(model->kin, model->q0);
  const Vec3 W = f.wrist(), F(0.3, -1.2, 0.7), M(0.02, 0.05, -0.01);
  Eigen::Matrix<double, 6, 1> load;
  load << F, M;
  const robot::Joints tau = sim::stage::shaft_jacobian(f, W).transpose() * load;
  for (int j = 0; j < 6; ++j) {
    // the stage's torque: z_j . (M_W + (W - o_j) x F)
    const Vec3 z = f.f[j + 1].linear().col(2);
    EXPECT_NEAR(tau[j], z.dot(M + (W - f.f[j + 1].translation()).cross(F)), 1e-14) << "joint " << j + 1;
  }
}

}  // namespace
}  // namespace keyhole
