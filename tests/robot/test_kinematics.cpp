// The DH model (what the controller uses) against Bullet's multibody (what the
// simulator integrates) and against finite differences.
#include <gtest/gtest.h>

#include <random>

#include "robot/apollo.hpp"
#include "robot/kinematics.hpp"

namespace keyhole::robot {
namespace {

struct Arm {
  Scene scene = default_scene();
  KinematicModel kin = make_kinematic_model(scene.robot, scene.instrument);
};

Joints random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = u(rng);
  return q;
}

TEST(Kinematics, TableIIIGeometry) {
  // at q = 0 the elbow sits a_2 = 0.25 m out and W d_4 = 0.30 m from the elbow
  Arm a;
  const Frames fr = forward(a.kin, Joints::Zero());
  EXPECT_NEAR(fr.f[3].translation().norm(), 0.25, 1e-15);
  EXPECT_NEAR((fr.wrist() - fr.f[3].translation()).norm(), 0.30, 1e-15);
  // frames 4, 5, 6 share their origin: the wrist centre
  EXPECT_LT((fr.f[5].translation() - fr.wrist()).norm(), 1e-15);
  EXPECT_LT((fr.f[6].translation() - fr.wrist()).norm(), 1e-15);
  // the tip is L from W
  EXPECT_NEAR((tip(a.kin, fr) - fr.wrist()).norm(), a.scene.instrument.length, 1e-15);
}

TEST(Kinematics, NominalPoseHasTheShaftAlongY) {
  Arm a;
  Joints q0;
  for (int i = 0; i < 6; ++i) q0[i] = a.scene.robot.q0[i];
  const Frames fr = forward(a.kin, q0);
  const Vec3 shaft = (tip(a.kin, fr) - fr.wrist()).normalized();
  EXPECT_LT((shaft - Vec3::UnitY()).norm(), 1e-12);
  // mid-range: 90 deg from joint 4's axis, away from the wrist's singular edges
  EXPECT_NEAR(shaft.dot(fr.f[4].linear().col(2)), 0.0, 1e-12);
}

TEST(Kinematics, DHFramesMatchBulletLinkFrames) {
  Arm a;
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Joints q = random_q(rng);
    ApolloSim sim(a.kin, a.scene.robot, a.scene.instrument, q, ApolloOptions{});
    const Frames fr = forward(a.kin, q);
    for (int i = 1; i <= 6; ++i) {
      const Iso3 b = sim.link_frame(i);
      EXPECT_LT((b.translation() - fr.f[i].translation()).norm(), 1e-12) << "frame " << i;
      EXPECT_LT((b.linear() - fr.f[i].linear()).norm(), 1e-12) << "frame " << i;
    }
    EXPECT_LT((sim.tip_point() - tip(a.kin, fr)).norm(), 1e-12);
  }
}

TEST(Kinematics, HeldWristMatchesTheDHModelAtQ0) {
  Arm a;
  Joints q0;
  for (int i = 0; i < 6; ++i) q0[i] = a.scene.robot.q0[i];
  ApolloOptions opt;
  opt.wrist_held = true;
  ApolloSim sim(a.kin, a.scene.robot, a.scene.instrument, q0, opt);
  const Frames fr = forward(a.kin, q0);
  for (int i = 1; i <= 6; ++i)
    EXPECT_LT((sim.link_frame(i).translation() - fr.f[i].translation()).norm(), 1e-12);
  EXPECT_LT((sim.tip_point() - tip(a.kin, fr)).norm(), 1e-12);
}

TEST(Kinematics, WristJacobianMatchesFiniteDifferences) {
  Arm a;
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const Joints q = random_q(rng);
    const Mat3 J = wrist_jacobian(forward(a.kin, q));
    for (int j = 0; j < 3; ++j) {
      Joints qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      const Vec3 d = (forward(a.kin, qp).wrist() - forward(a.kin, qm).wrist()) / (2 * h);
      EXPECT_LT((J.col(j) - d).norm(), 1e-8) << "column " << j;
    }
    // W does not depend on the passive joints
    for (int j = 3; j < 6; ++j) {
      Joints qp = q;
      qp[j] += 0.3;
      EXPECT_LT((forward(a.kin, qp).wrist() - forward(a.kin, q).wrist()).norm(), 1e-14);
    }
  }
}

TEST(Kinematics, FullGravityTorqueHoldsTheBulletArmStill) {
  Arm a;
  for (auto& b : a.scene.robot.joint_damping) b = 0.0;
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    const Joints q = random_q(rng);
    ApolloSim sim(a.kin, a.scene.robot, a.scene.instrument, q, ApolloOptions{});
    const Joints tau = gravity_torque_full(a.kin, forward(a.kin, q));
    Joints qq, qd;
    for (int k = 0; k < 200; ++k) {
      sim.actuate(tau);
      sim.step();
    }
    sim.read(qq, qd);
    EXPECT_LT(qd.norm(), 1e-9);
    EXPECT_LT((qq - q).norm(), 1e-9);
    // and without it, the arm falls: the torque is not trivially zero
    EXPECT_GT(tau.head<3>().norm(), 0.1);
  }
}

TEST(Kinematics, CompensationEqualsFullGravityWhenTheLoadSitsAtW) {
  // a ball-joint wrist carries no moment: with the wrist and instrument masses at W
  // the point-load model of eq. 3 is exact
  Arm a;
  a.scene.instrument.com_distance = 0.0;
  a.kin = make_kinematic_model(a.scene.robot, a.scene.instrument);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const Frames fr = forward(a.kin, random_q(rng));
    const Joints full = gravity_torque_full(a.kin, fr);
    EXPECT_LT((gravity_compensation(a.kin, fr) - full.head<3>()).norm(), 1e-12);
  }
  // the scale models a compensation error
  a.scene.robot.gravity_compensation = 0.9;
  KinematicModel scaled = make_kinematic_model(a.scene.robot, a.scene.instrument);
  const Frames fr = forward(scaled, Joints::Zero());
  EXPECT_LT((gravity_compensation(scaled, fr) - 0.9 * gravity_compensation(a.kin, fr)).norm(), 1e-12);
}

TEST(Kinematics, CompensationIsTheJacobianTransposeOfItsPointLoads) {
  // the step's recursion (masses and first moments summed from the wrist down) against
  // eq. 3 as written: tau = -sum J_c^T m g over links 1-3 at their COMs and the load at W
  Arm a;
  a.scene.robot.gravity_compensation = 0.95;
  a.kin = make_kinematic_model(a.scene.robot, a.scene.instrument);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Frames fr = forward(a.kin, random_q(rng));
    Vec3 ref = Vec3::Zero();
    for (int k = 0; k < 3; ++k)
      ref -= point_jacobian(fr, fr.f[k + 1] * a.kin.links[k].com, k + 1).leftCols<3>().transpose() *
             (a.kin.links[k].mass * a.kin.gravity);
    const double load = a.kin.links[3].mass + a.kin.links[4].mass + a.kin.links[5].mass + a.kin.instrument_mass;
    ref -= wrist_jacobian(fr).transpose() * (load * a.kin.gravity);
    ref *= 0.95;
    EXPECT_LT((gravity_compensation(a.kin, fr) - ref).norm(), 1e-12 * ref.norm());
    EXPECT_GT(ref.norm(), 1.0);  // N m: a real load
  }
}

TEST(Kinematics, PassiveWristSwingsWithoutGainingEnergy) {
  // no torque, no damping: Bullet's semi-implicit Euler may lose a little energy,
  // it must not gain more than its tolerance
  Arm a;
  for (auto& b : a.scene.robot.joint_damping) b = 0.0;
  Joints q;
  q << 0.0, 0.2, 0.3, -1.2, -1.0, 0.4;
  ApolloOptions opt;
  opt.dt = 1e-4;
  ApolloSim sim(a.kin, a.scene.robot, a.scene.instrument, q, opt);
  auto energy = [&] {
    Joints qq, qd;
    sim.read(qq, qd);
    const Frames fr = forward(a.kin, qq);
    double v = 0.0;
    for (int k = 0; k < 6; ++k) v -= a.kin.links[k].mass * a.kin.gravity.dot(fr.f[k + 1] * a.kin.links[k].com);
    v -= a.kin.instrument_mass * a.kin.gravity.dot(fr.f[6] * a.kin.instrument_com);
    return v + sim.kinetic_energy();
  };
  const double e0 = energy();
  double emax = e0;
  for (int k = 0; k < 5000; ++k) {
    sim.actuate(Joints::Zero());
    sim.step();
    emax = std::max(emax, energy());
  }
  EXPECT_LT(emax - e0, 0.05);  // J, over 0.5 s of a fall
  EXPECT_GT(sim.kinetic_energy(), 0.1);  // it did swing
}

}  // namespace
}  // namespace keyhole::robot
