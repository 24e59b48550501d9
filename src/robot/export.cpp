#include "robot/export.hpp"

#include <cstdio>
#include <sstream>

#include <Eigen/Geometry>

#include "robot/kinematics.hpp"

namespace keyhole::robot {
namespace {

// Every double as the 17 significant digits that read back to it.
std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }
std::string quat(const Mat3& r) {
  const Eigen::Quaterniond q(r);
  return num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z());
}
// URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
std::string rpy(const Mat3& r) {
  const Vec3 ypr = r.eulerAngles(2, 1, 0);
  return num(ypr[2]) + " " + num(ypr[1]) + " " + num(ypr[0]);
}

// Body k+1 in body k at q = 0 (or q0 for a welded joint): modified DH RotX(alpha)
// TransX(a) RotZ(theta) TransZ(d), so pos = (a, 0, 0) + RotX(alpha) (0, 0, d) and
// rot = RotX(alpha) RotZ(theta).
struct Placement {
  Vec3 pos;
  Mat3 rot;
};
Placement placement(const DHRow& r, double q) {
  const Mat3 rx = Eigen::AngleAxisd(r.alpha, Vec3::UnitX()).toRotationMatrix();
  return {Vec3(r.a, 0, 0) + rx * Vec3(0, 0, r.d), rx * Eigen::AngleAxisd(r.theta + q, Vec3::UnitZ()).toRotationMatrix()};
}

bool welded(const Scene& s, int k) { return s.robot.wrist == WristKind::rigid && k >= 3; }

// the model's name: the scene's, which is already a safe identifier
std::string model_name(const Scene& s) { return s.name.empty() ? "apollo" : s.name; }

}  // namespace

std::string export_mjcf(const Scene& scene) {
  const RobotConfig& robot = scene.robot;
  const InstrumentConfig& inst = scene.instrument;
  const KinematicModel kin = make_kinematic_model(robot, inst);
  std::ostringstream x;
  x << "<!-- keyhole export of scene '" << model_name(scene)
    << "': Apollo's modified DH table, the scene's links, joints and instrument. -->\n"
    << "<mujoco model=\"" << model_name(scene) << "\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    << "  <option timestep=\"" << num(scene.dt) << "\" integrator=\"Euler\" gravity=\"" << vec(robot.gravity)
    << "\">\n"
    // keyhole's arm touches nothing; with contacts on, MuJoCo's collision pass alone
    // costs a quarter of a step
    << "    <flag contact=\"disable\"/>\n"
    << "  </option>\n"
    << "  <default>\n"
    << "    <geom contype=\"0\" conaffinity=\"0\" group=\"1\" rgba=\"0.7 0.7 0.75 1\"/>\n"
    << "  </default>\n"
    << "  <worldbody>\n";
  std::string indent = "    ";
  for (int k = 0; k < 6; ++k) {
    const LinkParams& lp = kin.links[k];
    const Placement p = placement(kin.dh[k], welded(scene, k) ? robot.q0[k] : 0.0);
    x << indent << "<body name=\"link" << k + 1 << "\" pos=\"" << vec(p.pos) << "\" quat=\"" << quat(p.rot) << "\">\n";
    indent += "  ";
    x << indent << "<inertial pos=\"" << vec(lp.com) << "\" mass=\"" << num(lp.mass) << "\" diaginertia=\""
      << vec(lp.inertia) << "\"/>\n";
    if (!welded(scene, k))
      x << indent << "<joint name=\"q" << k + 1 << "\" type=\"hinge\" axis=\"0 0 1\" damping=\""
        << num(robot.joint_damping[k]) << "\" limited=\"true\" range=\"" << num(robot.q_min[k]) << " "
        << num(robot.q_max[k]) << "\"/>\n";
    // drawn: the link from its frame to the next one's origin
    if (k < 5) {
      const Vec3 next = placement(kin.dh[k + 1], 0.0).pos;
      if (next.norm() > 0.0)
        x << indent << "<geom type=\"capsule\" size=\"0.02\" fromto=\"0 0 0 " << vec(next) << "\"/>\n";
    }
    if (k == 3) x << indent << "<site name=\"W\" pos=\"0 0 0\"/>\n";
  }
  x << indent << "<site name=\"T\" pos=\"" << vec(kin.tip_local) << "\"/>\n";
  x << indent << "<geom name=\"probe\" type=\"capsule\" size=\"" << num(inst.radius) << "\" fromto=\"0 0 0 "
    << vec(kin.tip_local) << "\" rgba=\"0.3 0.5 0.9 1\"/>\n";
  if (inst.mass > 0.0) {
    // its principal axes: z along the shaft
    x << indent << "<body name=\"instrument\" quat=\"" << quat(instrument_frame(inst.axis)) << "\">\n"
      << indent << "  <inertial pos=\"0 0 " << num(inst.com_distance) << "\" mass=\"" << num(inst.mass)
      << "\" diaginertia=\"" << vec(inst.inertia) << "\"/>\n"
      << indent << "</body>\n";
  }
  for (int k = 5; k >= 0; --k) {
    indent.resize(indent.size() - 2);
    x << indent << "</body>\n";
  }
  x << "  </worldbody>\n";
  // the scene's start pose: mj_resetDataKeyframe(m, d, 0) loads it
  x << "  <keyframe>\n    <key name=\"q0\" qpos=\"";
  bool first = true;
  for (int k = 0; k < 6; ++k) {
    if (welded(scene, k)) continue;
    x << (first ? "" : " ") << num(robot.q0[k]);
    first = false;
  }
  x << "\"/>\n  </keyframe>\n";
  // the active joints' drives: a torque each (keyhole's tau_j), limited as the scene's
  x << "  <actuator>\n";
  for (int k = 0; k < 3; ++k) {
    x << "    <motor name=\"tau" << k + 1 << "\" joint=\"q" << k + 1 << "\" gear=\"1\"";
    if (robot.torque_limit[k] > 0.0)
      x << " ctrllimited=\"true\" ctrlrange=\"" << num(-robot.torque_limit[k]) << " " << num(robot.torque_limit[k])
        << "\"";
    else
      x << " ctrllimited=\"false\"";
    x << "/>\n";
  }
  x << "  </actuator>\n</mujoco>\n";
  return x.str();
}

namespace {
// A cylinder from the frame's origin to `to` (URDF cylinders lie along their z):
// its origin at the middle, z turned onto the segment.
std::string cylinder(const Vec3& to, double radius, const std::string& in) {
  const double length = to.norm();
  const Mat3 turn = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), to / length).toRotationMatrix();
  return in + "  <origin xyz=\"" + vec(0.5 * to) + "\" rpy=\"" + rpy(turn) + "\"/>\n" + in +
         "  <geometry><cylinder radius=\"" + num(radius) + "\" length=\"" + num(length) + "\"/></geometry>\n";
}
}  // namespace

std::string export_urdf(const Scene& scene, const std::string& mesh_dir) {
  const RobotConfig& robot = scene.robot;
  const InstrumentConfig& inst = scene.instrument;
  const KinematicModel kin = make_kinematic_model(robot, inst);
  std::ostringstream x;
  const auto inertial = [&](const std::string& in, const Vec3& at, const Mat3& axes, double mass, const Vec3& I) {
    x << in << "<inertial>\n"
      << in << "  <origin xyz=\"" << vec(at) << "\" rpy=\"" << rpy(axes) << "\"/>\n"
      << in << "  <mass value=\"" << num(mass) << "\"/>\n"
      << in << "  <inertia ixx=\"" << num(I.x()) << "\" ixy=\"0\" ixz=\"0\" iyy=\"" << num(I.y())
      << "\" iyz=\"0\" izz=\"" << num(I.z()) << "\"/>\n"
      << in << "</inertial>\n";
  };
  x << "<?xml version=\"1.0\"?>\n"
    << "<!-- keyhole export of scene '" << model_name(scene)
    << "': Apollo's modified DH table, the scene's links, joints and instrument. Gravity "
    << vec(robot.gravity) << " m/s^2 (URDF has no gravity). keyhole has no effort or speed limit:\n"
    << "     the limits' effort and velocity are large numbers that never bind. -->\n"
    << "<robot name=\"" << model_name(scene) << "\">\n"
    << "  <link name=\"base\"/>\n";
  std::string parent = "base";
  for (int k = 0; k < 6; ++k) {
    const std::string link = "link" + std::to_string(k + 1);
    const LinkParams& lp = kin.links[k];
    x << "  <link name=\"" << link << "\">\n";
    inertial("    ", lp.com, Mat3::Identity(), lp.mass, lp.inertia);
    // its body: the segment to the next frame's origin (link 6 holds the instrument)
    const Vec3 next = k < 5 ? placement(kin.dh[k + 1], 0.0).pos : Vec3::Zero();
    const std::string body = next.norm() > 0.0 ? cylinder(next, 0.02, "    ") : std::string();
    if (!mesh_dir.empty())
      x << "    <visual>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><mesh filename=\"file://"
        << mesh_dir << "/link" << k + 1 << ".obj\"/></geometry>\n    </visual>\n";
    else if (!body.empty())
      x << "    <visual>\n" << body << "    </visual>\n";
    if (!body.empty()) x << "    <collision>\n" << body << "    </collision>\n";
    x << "  </link>\n";
    const Placement p = placement(kin.dh[k], welded(scene, k) ? robot.q0[k] : 0.0);
    x << "  <joint name=\"q" << k + 1 << "\" type=\"" << (welded(scene, k) ? "fixed" : "revolute") << "\">\n"
      << "    <parent link=\"" << parent << "\"/>\n"
      << "    <child link=\"" << link << "\"/>\n"
      << "    <origin xyz=\"" << vec(p.pos) << "\" rpy=\"" << rpy(p.rot) << "\"/>\n";
    if (!welded(scene, k))
      x << "    <axis xyz=\"0 0 1\"/>\n"
        << "    <limit lower=\"" << num(robot.q_min[k]) << "\" upper=\"" << num(robot.q_max[k])
        << "\" effort=\"1e6\" velocity=\"1e3\"/>\n"
        << "    <dynamics damping=\"" << num(robot.joint_damping[k]) << "\" friction=\"0\"/>\n";
    x << "  </joint>\n";
    parent = link;
  }
  // massless links get an explicit zero inertial: some loaders (PyBullet) give a
  // link without one a mass of 1 kg
  const Vec3 none = Vec3::Zero();
  x << "  <link name=\"instrument\">\n";
  if (inst.mass > 0.0) inertial("    ", kin.instrument_com, instrument_frame(inst.axis), inst.mass, inst.inertia);
  else inertial("    ", none, Mat3::Identity(), 0.0, none);
  const std::string shaft = cylinder(kin.tip_local, inst.radius, "    ");
  x << "    <visual>\n" << shaft << "    </visual>\n"
    << "    <collision>\n" << shaft << "    </collision>\n"
    << "  </link>\n"
    << "  <joint name=\"instrument_mount\" type=\"fixed\">\n"
    << "    <parent link=\"link6\"/>\n    <child link=\"instrument\"/>\n"
    << "    <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n"
    << "  </joint>\n"
    << "  <link name=\"tip\">\n";
  inertial("    ", none, Mat3::Identity(), 0.0, none);
  x << "  </link>\n"
    << "  <joint name=\"tip_frame\" type=\"fixed\">\n"
    << "    <parent link=\"instrument\"/>\n    <child link=\"tip\"/>\n"
    << "    <origin xyz=\"" << vec(kin.tip_local) << "\" rpy=\"0 0 0\"/>\n"
    << "  </joint>\n"
    << "</robot>\n";
  return x.str();
}

}  // namespace keyhole::robot
