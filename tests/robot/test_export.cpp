// `keyhole export`: the MJCF loaded into MuJoCo (Debian's libmujoco-dev) has keyhole's
// dynamics (mass matrix, gravity torque and joint accelerations at three poses, and a
// 2 s torque sequence stepped in both), and the URDF parsed by urdfdom has keyhole's
// kinematics, masses, limits and damping. Each part is skipped where its library was
// not found at build time.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "io/scene_file.hpp"
#include "render/assets.hpp"
#include "robot/apollo.hpp"
#include "robot/export.hpp"
#include "robot/kinematics.hpp"
#include "scene/scene.hpp"

#ifdef KEYHOLE_TEST_MUJOCO
#include <mujoco/mujoco.h>
#endif
#ifdef KEYHOLE_TEST_URDFDOM
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>
#endif

namespace keyhole::robot {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;

Scene scene_with_a_trial() {
  return parse_scene("time: {duration: 2.0}\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n", "export.yaml", {},
                     nullptr);
}

// Three poses: the nominal one and two away from it (every joint moved).
std::array<Joints, 3> poses(const Scene& s) {
  Joints q0(s.robot.q0.data());
  Joints a, b;
  a << 0.3, -0.4, 0.5, -1.2, -1.9, 0.7;
  b << -0.8, 0.6, -0.3, -2.0, -1.1, -1.4;
  return {q0, a, b};
}

double rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

// Bullet's joint accelerations: one semi-implicit Euler step from (q, qd) gives
// qd1 = qd + dt qdd exactly as the integrator computed it.
Joints bullet_qdd(ApolloSim& sim, const Joints& q, const Joints& qd, const Joints& tau, double dt) {
  sim.set_state(q, qd);
  sim.actuate(tau);  // adds -b qd, as every trial does
  sim.step();
  Joints q1, qd1;
  sim.read(q1, qd1);
  return (qd1 - qd) / dt;
}

#ifdef KEYHOLE_TEST_MUJOCO
struct Mj {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  ~Mj() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

std::unique_ptr<Mj> load_mjcf(const std::string& xml) {
  const std::string path = ::testing::TempDir() + "keyhole_export_test.xml";
  std::ofstream(path) << xml;
  auto mj = std::make_unique<Mj>();
  char err[1000] = "";
  mj->m = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
  EXPECT_NE(mj->m, nullptr) << err;
  if (mj->m) mj->d = mj_makeData(mj->m);
  return mj;
}

// MuJoCo with its joint damping zeroed and -b qd applied as a force, as keyhole does
void mj_set(Mj& mj, const Scene& s, const Joints& q, const Joints& qd, const Joints& tau) {
  for (int k = 0; k < 6; ++k) {
    mj.m->dof_damping[k] = 0.0;
    mj.d->qpos[k] = q[k];
    mj.d->qvel[k] = qd[k];
    mj.d->qfrc_applied[k] = tau[k] - s.robot.joint_damping[k] * qd[k];
  }
}

Joints mj_vec(const mjtNum* v) { return Joints(v); }

TEST(ExportMjcf, MassMatrixGravityAndAccelerationsAreKeyholes) {
  const Scene s = scene_with_a_trial();
  const auto mj = load_mjcf(export_mjcf(s));
  ASSERT_TRUE(mj->m);
  ASSERT_EQ(mj->m->nv, 6);
  const KinematicModel kin = make_kinematic_model(s.robot, s.instrument);
  ApolloSim sim(kin, s.robot, s.instrument, Joints(s.robot.q0.data()), {false, s.dt});
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_m = 0, worst_g = 0, worst_a = 0;
  for (const Joints& q : poses(s)) {
    const Joints zero = Joints::Zero();
    // M from MuJoCo; M^-1 column by column from Bullet
    mj_set(*mj, s, q, zero, zero);
    mj_forward(mj->m, mj->d);
    Mat6 m_mj;
    mjtNum full[36];
    mj_fullM(mj->m, full, mj->d->qM);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) m_mj(i, j) = full[6 * i + j];
    const Joints free_fall = bullet_qdd(sim, q, zero, zero, s.dt);
    Mat6 m_inv;
    for (int i = 0; i < 6; ++i) m_inv.col(i) = bullet_qdd(sim, q, zero, Joints::Unit(i), s.dt) - free_fall;
    const Mat6 m_bullet = m_inv.inverse();
    worst_m = std::max(worst_m, rel(m_bullet, m_mj));
    // the torque that holds the arm: MuJoCo's bias at rest, keyhole's model, Bullet's
    const Joints g_mj = mj_vec(mj->d->qfrc_bias);
    const Joints g_model = gravity_torque_full(kin, forward(kin, q));
    const Joints g_bullet = -m_bullet * free_fall;
    worst_g = std::max({worst_g, rel(g_model, g_mj), rel(g_bullet, g_mj)});
    // qdd(q, qd, tau) with the arm moving: Coriolis, damping and torques
    Joints qd, tau;
    for (int k = 0; k < 6; ++k) {
      qd[k] = u(g);
      tau[k] = g_model[k] + 2.0 * u(g);
    }
    mj_set(*mj, s, q, qd, tau);
    mj_forward(mj->m, mj->d);
    worst_a = std::max(worst_a, rel(bullet_qdd(sim, q, qd, tau, s.dt), mj_vec(mj->d->qacc)));
  }
  std::printf("MuJoCo vs keyhole at 3 poses, relative: M %.2g, gravity torque %.2g, qdd %.2g\n", worst_m, worst_g,
              worst_a);
  EXPECT_LE(worst_m, 1e-10);
  EXPECT_LE(worst_g, 1e-10);
  EXPECT_LE(worst_a, 1e-10);
}

struct Gap {
  double q = 0, tip = 0;
};

// 2 s at dt = 1 ms, gravity on, the passive wrist free: joints 1-3 get the gravity
// hold of q0 plus sines, joints 4-6 nothing. MuJoCo's Euler with the MJCF's damping
// (`implicit_damping`) or with it zeroed and -b qd applied as keyhole applies it.
// The wrist swings past +-pi: keyhole's limits end a trial but are no force, MuJoCo's
// push back, so they are set out of reach here.
Gap trajectory_gap(bool implicit_damping) {
  Scene s = scene_with_a_trial();
  s.robot.q_min.fill(-20.0);
  s.robot.q_max.fill(20.0);
  const auto mj = load_mjcf(export_mjcf(s));
  const KinematicModel kin = make_kinematic_model(s.robot, s.instrument);
  const Joints q0(s.robot.q0.data());
  ApolloSim sim(kin, s.robot, s.instrument, q0, {false, s.dt});
  const Joints hold = gravity_torque_full(kin, forward(kin, q0));
  for (int k = 0; k < 6; ++k) mj->d->qpos[k] = q0[k];
  const int site_t = mj_name2id(mj->m, mjOBJ_SITE, "T");
  Gap gap;
  for (int n = 0; n < 2000; ++n) {
    const double t = n * s.dt;
    Joints tau = Joints::Zero();
    for (int k = 0; k < 3; ++k) tau[k] = hold[k] + 0.5 * std::sin(2.0 * M_PI * (0.7 + 0.3 * k) * t + k);
    sim.actuate(tau);
    sim.step();
    for (int k = 0; k < 6; ++k) {
      if (!implicit_damping) mj->m->dof_damping[k] = 0.0;
      mj->d->qfrc_applied[k] = tau[k] - (implicit_damping ? 0.0 : s.robot.joint_damping[k] * mj->d->qvel[k]);
    }
    mj_step(mj->m, mj->d);
    mj_kinematics(mj->m, mj->d);
    Joints q, qd;
    sim.read(q, qd);
    gap.q = std::max(gap.q, (q - mj_vec(mj->d->qpos)).cwiseAbs().maxCoeff());
    gap.tip = std::max(gap.tip, (sim.tip_point() - Vec3(mj->d->site_xpos + 3 * site_t)).norm());
  }
  return gap;
}

TEST(ExportMjcf, ATorqueSequenceGivesTheSameMotion) {
  const Gap explicit_b = trajectory_gap(false);
  const Gap implicit_b = trajectory_gap(true);
  std::printf("2 s torque sequence, MuJoCo Euler vs keyhole: -b qd explicit: q %.2g rad, T %.2g m; "
              "MJCF damping (implicit): q %.2g rad, T %.2g m\n",
              explicit_b.q, explicit_b.tip, implicit_b.q, implicit_b.tip);
  EXPECT_LE(explicit_b.q, 1e-9);
  EXPECT_LE(explicit_b.tip, 1e-10);
  // MuJoCo integrates the MJCF's damping implicitly: a first-order gap in dt, far
  // above the explicit one (which is why the check zeroes it)
  EXPECT_GE(implicit_b.tip, 1e3 * std::max(explicit_b.tip, 1e-15));
}

TEST(ExportMjcf, SitesFollowKeyholesKinematicsAndARigidWristHasNoHinges) {
  Scene s = scene_with_a_trial();
  const KinematicModel kin = make_kinematic_model(s.robot, s.instrument);
  const auto mj = load_mjcf(export_mjcf(s));
  ASSERT_TRUE(mj->m);
  const int w = mj_name2id(mj->m, mjOBJ_SITE, "W"), t = mj_name2id(mj->m, mjOBJ_SITE, "T");
  for (const Joints& q : poses(s)) {
    for (int k = 0; k < 6; ++k) mj->d->qpos[k] = q[k];
    mj_kinematics(mj->m, mj->d);
    const Frames fr = forward(kin, q);
    EXPECT_LE((Vec3(mj->d->site_xpos + 3 * w) - fr.wrist()).norm(), 1e-12);
    EXPECT_LE((Vec3(mj->d->site_xpos + 3 * t) - tip(kin, fr)).norm(), 1e-12);
  }
  // limits and damping as the scene says
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(mj->m->jnt_range[2 * k], s.robot.q_min[k]);
    EXPECT_EQ(mj->m->jnt_range[2 * k + 1], s.robot.q_max[k]);
    EXPECT_EQ(mj->m->dof_damping[k], s.robot.joint_damping[k]);
  }
  s.robot.wrist = WristKind::rigid;
  const auto rigid = load_mjcf(export_mjcf(s));
  ASSERT_TRUE(rigid->m);
  EXPECT_EQ(rigid->m->nq, 3);
  const Joints q0(s.robot.q0.data());
  for (int k = 0; k < 3; ++k) rigid->d->qpos[k] = q0[k];
  mj_kinematics(rigid->m, rigid->d);
  const int tr = mj_name2id(rigid->m, mjOBJ_SITE, "T");
  EXPECT_LE((Vec3(rigid->d->site_xpos + 3 * tr) - tip(kin, forward(kin, q0))).norm(), 1e-12);
}
TEST(ExportMjcf, KeyframeIsQ0AndMotorsDriveTheActiveJoints) {
  Scene s = scene_with_a_trial();
  s.robot.torque_limit = {30.0, 40.0, 0.0};
  const KinematicModel kin = make_kinematic_model(s.robot, s.instrument);
  const auto mj = load_mjcf(export_mjcf(s));
  ASSERT_TRUE(mj->m);
  ASSERT_EQ(mj->m->nkey, 1);
  mj_resetDataKeyframe(mj->m, mj->d, 0);
  mj_forward(mj->m, mj->d);
  const Joints q0(s.robot.q0.data());
  for (int k = 0; k < 6; ++k) EXPECT_EQ(mj->d->qpos[k], q0[k]) << k;
  const int t = mj_name2id(mj->m, mjOBJ_SITE, "T");
  EXPECT_LE((Vec3(mj->d->site_xpos + 3 * t) - tip(kin, forward(kin, q0))).norm(), 1e-9);
  // three motors, one per active joint, gear 1, limited as robot.torque_limit says
  ASSERT_EQ(mj->m->nu, 3);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(mj->m->actuator_trnid[2 * k], mj_name2id(mj->m, mjOBJ_JOINT, (std::string(1, 'q') + std::to_string(k + 1)).c_str()));
    EXPECT_EQ(mj->m->actuator_gear[6 * k], 1.0);
    EXPECT_EQ(bool(mj->m->actuator_ctrllimited[k]), s.robot.torque_limit[k] > 0.0) << k;
    if (s.robot.torque_limit[k] > 0.0) {
      EXPECT_EQ(mj->m->actuator_ctrlrange[2 * k], -s.robot.torque_limit[k]);
      EXPECT_EQ(mj->m->actuator_ctrlrange[2 * k + 1], s.robot.torque_limit[k]);
    }
  }
  // a control is the same torque on its joint as a generalized force: the same qacc
  const double tau[3] = {3.0, -2.0, 1.5};
  for (int k = 0; k < 3; ++k) mj->d->ctrl[k] = tau[k];
  mj_forward(mj->m, mj->d);
  Joints by_motor(mj->d->qacc), by_force;
  for (int k = 0; k < 3; ++k) {
    mj->d->ctrl[k] = 0.0;
    mj->d->qfrc_applied[k] = tau[k];
  }
  mj_forward(mj->m, mj->d);
  by_force = Joints(mj->d->qacc);
  EXPECT_LE((by_motor - by_force).norm(), 1e-9 * by_force.norm());
  EXPECT_GT(by_force.norm(), 0.0);
  // a rigid wrist: the keyframe holds the three hinges there are
  s.robot.wrist = WristKind::rigid;
  const auto rigid = load_mjcf(export_mjcf(s));
  ASSERT_TRUE(rigid->m);
  ASSERT_EQ(rigid->m->nkey, 1);
  mj_resetDataKeyframe(rigid->m, rigid->d, 0);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(rigid->d->qpos[k], q0[k]);
}
#else
TEST(ExportMjcf, MassMatrixGravityAndAccelerationsAreKeyholes) { GTEST_SKIP() << "built without MuJoCo"; }
#endif

#ifdef KEYHOLE_TEST_URDFDOM
// Forward kinematics of a URDF chain: each joint's origin, then its rotation.
Iso3 urdf_frame(const urdf::ModelInterface& model, const std::string& link, const Joints& q) {
  Iso3 t = Iso3::Identity();
  for (auto l = model.getLink(link); l && l->parent_joint; l = l->getParent()) {
    const urdf::Joint& j = *l->parent_joint;
    const urdf::Pose& o = j.parent_to_joint_origin_transform;
    Iso3 step = Iso3::Identity();
    step.translation() = Vec3(o.position.x, o.position.y, o.position.z);
    step.linear() = Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z).toRotationMatrix();
    if (j.type == urdf::Joint::REVOLUTE) {
      const int k = std::stoi(j.name.substr(1)) - 1;
      step.rotate(Eigen::AngleAxisd(q[k], Vec3(j.axis.x, j.axis.y, j.axis.z)));
    }
    t = step * t;
  }
  return t;
}

TEST(ExportUrdf, UrdfdomReadsKeyholesRobot) {
  Scene s = scene_with_a_trial();
  s.robot.joint_damping = {0.4, 0.3, 0.2, 0.03, 0.02, 0.01};
  s.instrument.length = 0.35;
  s.instrument.com_distance = 0.2;
  const KinematicModel kin = make_kinematic_model(s.robot, s.instrument);
  const auto model = urdf::parseURDF(export_urdf(s));
  ASSERT_TRUE(model);
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  double worst = 0;
  for (int n = 0; n < 20; ++n) {
    Joints q;
    for (int k = 0; k < 6; ++k) q[k] = n == 0 ? s.robot.q0[k] : u(g);
    const Frames fr = forward(kin, q);
    worst = std::max(worst, (urdf_frame(*model, "link4", q).translation() - fr.wrist()).norm());
    worst = std::max(worst, (urdf_frame(*model, "tip", q).translation() - tip(kin, fr)).norm());
    for (int i = 1; i <= 6; ++i)
      worst = std::max(worst, (urdf_frame(*model, "link" + std::to_string(i), q).matrix() - fr.f[i].matrix()).norm());
  }
  EXPECT_LE(worst, 1e-12) << "URDF forward kinematics against keyhole's DH frames";
  for (int k = 0; k < 6; ++k) {
    const std::string joint = std::string(1, 'q') + std::to_string(k + 1);  // (GCC 12 warns on "q" + ...)
    const auto j = model->getJoint(joint);
    ASSERT_TRUE(j && j->limits && j->dynamics);
    EXPECT_EQ(j->type, urdf::Joint::REVOLUTE);
    EXPECT_EQ(j->limits->lower, s.robot.q_min[k]);
    EXPECT_EQ(j->limits->upper, s.robot.q_max[k]);
    EXPECT_EQ(j->dynamics->damping, s.robot.joint_damping[k]);
    const auto l = model->getLink("link" + std::to_string(k + 1));
    EXPECT_EQ(l->inertial->mass, s.robot.links[k].mass);
    EXPECT_EQ(l->inertial->origin.position.x, s.robot.links[k].com.x());
    EXPECT_EQ(l->inertial->ixx, s.robot.links[k].inertia.x());
    EXPECT_EQ(l->inertial->izz, s.robot.links[k].inertia.z());
  }
  const auto ins = model->getLink("instrument");
  EXPECT_EQ(ins->inertial->mass, s.instrument.mass);
  EXPECT_LE((Vec3(ins->inertial->origin.position.x, ins->inertial->origin.position.y, ins->inertial->origin.position.z) -
             kin.instrument_com).norm(), 1e-15);
  EXPECT_EQ(model->getLink("tip")->inertial->mass, 0.0);  // a frame, not a body

  s.robot.wrist = WristKind::rigid;
  const auto rigid = urdf::parseURDF(export_urdf(s));
  ASSERT_TRUE(rigid);
  EXPECT_EQ(rigid->getJoint("q5")->type, urdf::Joint::FIXED);
  const Joints q0(s.robot.q0.data());
  EXPECT_LE((urdf_frame(*rigid, "tip", q0).translation() - tip(kin, forward(kin, q0))).norm(), 1e-12);
}

TEST(ExportUrdf, LinksHaveCollisionGeometryAndTheirMeshes) {
  const Scene s = scene_with_a_trial();
  const KinematicModel kin = make_kinematic_model(s.robot, s.instrument);
  const std::string meshes = std::filesystem::absolute(render::asset_dir() + "/apollo").lexically_normal().string();
  const auto model = urdf::parseURDF(export_urdf(s, meshes));
  ASSERT_TRUE(model);
  int collided = 0;
  for (int k = 0; k < 6; ++k) {
    const auto l = model->getLink("link" + std::to_string(k + 1));
    ASSERT_TRUE(l && l->visual && l->visual->geometry);
    ASSERT_EQ(l->visual->geometry->type, urdf::Geometry::MESH);
    const auto& mesh = static_cast<const urdf::Mesh&>(*l->visual->geometry);
    EXPECT_EQ(mesh.filename, "file://" + meshes + "/link" + std::to_string(k + 1) + ".obj");
    EXPECT_TRUE(std::filesystem::is_regular_file(mesh.filename.substr(7))) << mesh.filename;
    // the segment to the next frame's origin, where there is one
    if (!l->collision) continue;
    ++collided;
    ASSERT_EQ(l->collision->geometry->type, urdf::Geometry::CYLINDER);
    const auto& c = static_cast<const urdf::Cylinder&>(*l->collision->geometry);
    const Vec3 next = forward(kin, Joints::Zero()).f[k + 1].inverse() * forward(kin, Joints::Zero()).f[k + 2].translation();
    EXPECT_NEAR(c.length, next.norm(), 1e-12) << k;
    const urdf::Pose& o = l->collision->origin;
    EXPECT_LE((Vec3(o.position.x, o.position.y, o.position.z) - 0.5 * next).norm(), 1e-12) << k;
    // the cylinder's axis (its z) along the segment
    const Mat3 R = Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z).toRotationMatrix();
    EXPECT_LE((R.col(2) - next.normalized()).norm(), 1e-9) << k;
  }
  EXPECT_GE(collided, 2);  // Apollo's arm has two long segments
  const auto ins = model->getLink("instrument");
  ASSERT_TRUE(ins->collision && ins->collision->geometry->type == urdf::Geometry::CYLINDER);
  const auto& shaft = static_cast<const urdf::Cylinder&>(*ins->collision->geometry);
  EXPECT_EQ(shaft.radius, s.instrument.radius);
  EXPECT_NEAR(shaft.length, kin.tip_local.norm(), 1e-12);
  // without a mesh folder the visuals are the collision cylinders
  const auto plain = urdf::parseURDF(export_urdf(s));
  ASSERT_TRUE(plain);
  for (int k = 0; k < 6; ++k) {
    const auto l = plain->getLink("link" + std::to_string(k + 1));
    EXPECT_EQ(bool(l->visual), bool(l->collision)) << k;
  }
}

TEST(ExportUrdf, CheckUrdfAcceptsIt) {
  if (std::system("command -v check_urdf >/dev/null 2>&1") != 0) GTEST_SKIP() << "check_urdf (liburdfdom-tools) not installed";
  const std::string path = ::testing::TempDir() + "keyhole_export_test.urdf";
  std::ofstream(path) << export_urdf(scene_with_a_trial());
  EXPECT_EQ(std::system(("check_urdf " + path + " >/dev/null").c_str()), 0);
  const std::string meshes = std::filesystem::absolute(render::asset_dir() + "/apollo").string();
  std::ofstream(path) << export_urdf(scene_with_a_trial(), meshes);
  EXPECT_EQ(std::system(("check_urdf " + path + " >/dev/null").c_str()), 0);
}
#else
TEST(ExportUrdf, UrdfdomReadsKeyholesRobot) { GTEST_SKIP() << "built without urdfdom"; }
#endif

}  // namespace
}  // namespace keyhole::robot
