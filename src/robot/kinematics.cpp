#include "robot/kinematics.hpp"

#include <cmath>
#include <numbers>

namespace keyhole::robot {

std::array<DHRow, 6> apollo_dh() {
  const double pi = std::numbers::pi;
  return {{{0.0, 0.0, 0.0, 0.0},
           {pi / 2, 0.0, 0.0, 0.0},
           {0.0, 0.25, 0.0, 0.0},
           {pi / 2, 0.0, 0.30, 0.0},
           {-pi / 4, 0.0, 0.0, 0.0},
           {-pi / 2, 0.0, 0.0, 0.0}}};
}

namespace {
void fixed_parts(KinematicModel& m) {
  for (int i = 0; i < 6; ++i) {
    Iso3 t = Iso3::Identity();
    t.rotate(Eigen::AngleAxisd(m.dh[i].alpha, Vec3::UnitX()));
    t.translate(Vec3(m.dh[i].a, 0, 0));
    m.dh_fixed[i] = t;
  }
}
}  // namespace

namespace {
// Rx(alpha) Tx(a) (fixed) Rz(theta + q) Tz(d), in that order of operations: Rz
// written out on the fixed part's columns (x' = c x + s y, y' = c y - s x, z' = z)
Iso3 dh_transform(const Iso3& fixed, const DHRow& r, double q) {
  const double c = std::cos(r.theta + q), s = std::sin(r.theta + q);
  const auto F = fixed.linear();
  Iso3 t;
  t.linear().col(0) = c * F.col(0) + s * F.col(1);
  t.linear().col(1) = c * F.col(1) - s * F.col(0);
  t.linear().col(2) = F.col(2);
  t.translation() = fixed.translation() + r.d * F.col(2);
  t.makeAffine();
  return t;
}
}  // namespace

KinematicModel make_kinematic_model(const RobotConfig& robot, const InstrumentConfig& inst) {
  KinematicModel m;
  m.dh = apollo_dh();
  m.links = robot.links;
  const Vec3 axis = inst.axis.normalized();
  m.tip_local = inst.length * axis;
  m.instrument_com = inst.com_distance * axis;
  m.instrument_mass = inst.mass;
  m.gravity = robot.gravity;
  m.gravity_scale = robot.gravity_compensation;
  fixed_parts(m);
  // each joint's transform at q0, computed once: a held joint (the jacobian orifice
  // holds 4-6) stays there, and a step reuses it rather than take its sine and cosine
  for (int i = 0; i < 6; ++i) {
    m.q_cached[i] = robot.q0[i];
    m.dh_cached[i] = dh_transform(m.dh_fixed[i], m.dh[i], robot.q0[i]);
  }
  return m;
}

Mat3 instrument_frame(const Vec3& axis) {
  const Vec3 z = axis.normalized();
  const Vec3 helper = std::abs(z.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 x = helper.cross(z).normalized();
  Mat3 r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

void forward(const KinematicModel& m, const Joints& q, Frames& out) {
  out.f[0] = Iso3::Identity();
  for (int i = 0; i < 6; ++i)
    out.f[i + 1] = out.f[i] * (q[i] == m.q_cached[i] ? m.dh_cached[i] : dh_transform(m.dh_fixed[i], m.dh[i], q[i]));
}

Frames forward(const KinematicModel& m, const Joints& q) {
  Frames fr;
  forward(m, q, fr);
  return fr;
}

Vec3 tip(const KinematicModel& m, const Frames& fr) { return fr.f[6] * m.tip_local; }

Eigen::Matrix<double, 3, 6> point_jacobian(const Frames& fr, const Vec3& p, int last) {
  Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
  for (int i = 0; i < last; ++i) {
    // joint i+1 turns about z of DH frame i+1
    const Vec3 z = fr.f[i + 1].linear().col(2);
    j.col(i) = z.cross(p - fr.f[i + 1].translation());
  }
  return j;
}

Mat3 wrist_jacobian(const Frames& fr) {
  return point_jacobian(fr, fr.wrist(), 3).leftCols<3>();
}

Joints gravity_torque_full(const KinematicModel& m, const Frames& fr) {
  Joints tau = Joints::Zero();
  for (int k = 0; k < 6; ++k) {
    const Vec3 c = fr.f[k + 1] * m.links[k].com;
    tau -= point_jacobian(fr, c, k + 1).transpose() * (m.links[k].mass * m.gravity);
  }
  const Vec3 ci = fr.f[6] * m.instrument_com;
  tau -= point_jacobian(fr, ci, 6).transpose() * (m.instrument_mass * m.gravity);
  return tau;
}

Vec3 gravity_compensation(const KinematicModel& m, const Frames& fr) {
  // tau_j = -z_j . (sum over the bodies joint j carries of m_i (c_i - o_j) x g): the
  // masses and first moments summed from the wrist down, one cross product a joint
  // (gravity_torque_full is the Jacobian-transpose form; a test holds them together)
  double mass = m.links[3].mass + m.links[4].mass + m.links[5].mass + m.instrument_mass;
  Vec3 moment = mass * fr.wrist();
  Vec3 tau;
  for (int k = 2; k >= 0; --k) {
    mass += m.links[k].mass;
    moment += m.links[k].mass * (fr.f[k + 1] * m.links[k].com);
    const Iso3& f = fr.f[k + 1];
    tau[k] = -f.linear().col(2).dot((moment - mass * f.translation()).cross(m.gravity));
  }
  return m.gravity_scale * tau;
}

}  // namespace keyhole::robot
