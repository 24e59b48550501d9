// Apollo's kinematics from the modified (Craig) DH table of the paper's Table III,
// and the model-based gravity torques. Pure Eigen, no Bullet: this is the robot's
// own controller-side model (what the encoders and the DH table give).
#pragma once

#include <array>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "scene/scene.hpp"

namespace keyhole::robot {

using Joints = Eigen::Matrix<double, 6, 1>;  // rad (or rad/s, N m)

// One row i of a modified DH table: frame i+1 from frame i is
// RotX(alpha) TransX(a) RotZ(theta + q) TransZ(d).
struct DHRow {
  double alpha;  // rad
  double a;      // m
  double d;      // m
  double theta;  // rad, constant offset added to the joint angle
};

// Table III: a_2 = 0.25 m, d_4 = 0.30 m, alpha_4 = -pi/4.
std::array<DHRow, 6> apollo_dh();

// The parameters the kinematics needs, taken from the scene once.
struct KinematicModel {
  std::array<DHRow, 6> dh;
  // each row's part that q does not change, Rx(alpha) then Tx(a): computed once by
  // make_kinematic_model, not at every step
  std::array<Iso3, 6> dh_fixed;
  // each joint's whole transform at q_cached (robot.q0), for the joints that sit there
  // (held joints do): the same bits as computing it again
  Joints q_cached = Joints::Constant(std::numeric_limits<double>::quiet_NaN());  // none, until set
  std::array<Iso3, 6> dh_cached;
  std::array<LinkParams, 6> links;
  Vec3 tip_local;           // T in frame 6, m
  Vec3 instrument_com;      // instrument COM in frame 6, m
  double instrument_mass;   // kg
  Vec3 gravity;             // m/s^2
  double gravity_scale;     // scale on the compensation (model error)
};

KinematicModel make_kinematic_model(const RobotConfig& robot, const InstrumentConfig& inst);

// The instrument's principal axes in the link-6 frame: z along the shaft `axis`, x
// and y any orthonormal pair across it (ApolloSim and the MuJoCo peer share it).
Mat3 instrument_frame(const Vec3& axis);

// Frames 0..6 in the robot (base) frame for joint angles q.
struct Frames {
  std::array<Iso3, 7> f;  // f[0] = identity, f[i] = DH frame i
  Vec3 wrist() const { return f[4].translation(); }  // W: frames 4, 5, 6 meet there
};

void forward(const KinematicModel& m, const Joints& q, Frames& out);
Frames forward(const KinematicModel& m, const Joints& q);

Vec3 tip(const KinematicModel& m, const Frames& fr);  // T, m

// J_r of eq. 2: dW/d(q1, q2, q3), 3x3.
Mat3 wrist_jacobian(const Frames& fr);

// Geometric position Jacobian (3x6) of a point p attached after joint `last`
// (columns beyond `last` are zero).
Eigen::Matrix<double, 3, 6> point_jacobian(const Frames& fr, const Vec3& p, int last);

// Gravity torques of the whole model (every link and the instrument, at their COMs):
// the torque that holds the arm still at q. Used to start trials in equilibrium and
// by tests.
Joints gravity_torque_full(const KinematicModel& m, const Frames& fr);

// tau_grav of eq. 3 for joints 1-3: the arm links 1-3 at their COMs, links 4-6 and
// the instrument as a point load at W (a ball-joint wrist carries no moment), times
// the scene's compensation scale.
Vec3 gravity_compensation(const KinematicModel& m, const Frames& fr);

}  // namespace keyhole::robot
