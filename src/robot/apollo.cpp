#include "robot/apollo.hpp"

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLink.h>

#include <Eigen/Eigenvalues>
#include <vector>

namespace keyhole::robot {

struct ApolloSim::Scratch {
  btAlignedObjectArray<btScalar> r;
  btAlignedObjectArray<btVector3> v;
  btAlignedObjectArray<btMatrix3x3> m;
  btVector3 gravity;
};

const char* arm_step_reason(const ApolloOptions& opt) {
  if (opt.world_step) return "world: btMultiBodyDynamicsWorld::stepSimulation (asked for)";
  return opt.lump_fixed_links ? "direct: Bullet's Featherstone step without its world (the arm has no colliders and "
                                "no constraints), the bodies on fixed joints lumped into the links they hang from"
                              : "direct: Bullet's Featherstone step without its world (the arm has no colliders and "
                                "no constraints)";
}

namespace {
btVector3 bt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }
Vec3 eig(const btVector3& v) { return Vec3(v.x(), v.y(), v.z()); }
// Bullet wants the rotation that maps parent-frame vectors into the child frame.
btQuaternion parent_to_this(const Mat3& child_in_parent) {
  const Eigen::Quaterniond q(Mat3(child_in_parent.transpose()));
  return btQuaternion(q.x(), q.y(), q.z(), q.w());
}
}  // namespace

namespace {
// A rigid body in its host link's DH frame: mass, centre of mass, inertia about it.
struct Body {
  double m = 0.0;
  Vec3 c = Vec3::Zero();
  Mat3 I = Mat3::Zero();
};

// Bodies fixed to one another are one rigid body: the masses add, the centre of mass
// is their mean, the inertias add about it (parallel axes).
Body composite(const std::vector<Body>& parts) {
  Body b;
  for (const Body& p : parts) {
    b.m += p.m;
    b.c += p.m * p.c;
  }
  b.c /= b.m;
  for (const Body& p : parts) {
    const Vec3 d = p.c - b.c;
    b.I += p.I + p.m * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
  }
  return b;
}
}  // namespace

ApolloSim::ApolloSim(const KinematicModel& kin, const RobotConfig& robot,
                     const InstrumentConfig& inst, const Joints& q0, const ApolloOptions& opt)
    : tip_local_(kin.tip_local), q0_(q0), wrist_held_(opt.wrist_held), dt_(opt.dt) {
  if (opt.world_step) {
    config_ = std::make_unique<btDefaultCollisionConfiguration>();
    dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
    broadphase_ = std::make_unique<btDbvtBroadphase>();
    solver_ = std::make_unique<btMultiBodyConstraintSolver>();
    world_ = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher_.get(), broadphase_.get(),
                                                        solver_.get(), config_.get());
    world_->setGravity(bt(robot.gravity));
  } else {
    scratch_ = std::make_unique<Scratch>();
    scratch_->gravity = bt(robot.gravity);
  }

  // The chain as DH gives it: link k's frame k+1 in frame k (fixed joints at q0), its
  // body; the instrument a seventh body fixed in frame 6.
  const bool has_instrument = inst.mass > 0.0;
  const int n_bodies = 6 + (has_instrument ? 1 : 0);
  std::array<Iso3, 7> in_parent;  // frame k+1 in frame k; the instrument's in frame 6
  std::array<Body, 7> body;       // in its own frame
  std::array<bool, 7> fixed{};
  for (int k = 0; k < 6; ++k) {
    const DHRow& r = kin.dh[k];
    const LinkParams& lp = kin.links[k];
    damping_[k] = robot.joint_damping[k];
    // frame k+1 origin in frame k: RotX(alpha) TransX(a) ... TransZ(d)
    const Mat3 rx = Eigen::AngleAxisd(r.alpha, Vec3::UnitX()).toRotationMatrix();
    fixed[k] = wrist_held_ && k >= 3;
    const double theta = r.theta + (fixed[k] ? q0[k] : 0.0);
    in_parent[k].linear() = rx * Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
    in_parent[k].translation() = Vec3(r.a, 0, 0) + rx * Vec3(0, 0, r.d);
    body[k] = Body{lp.mass, lp.com, lp.inertia.asDiagonal()};
  }
  if (has_instrument) {
    const Mat3 shaft = instrument_frame(inst.axis);
    fixed[6] = true;
    in_parent[6].linear() = shaft;
    in_parent[6].translation().setZero();
    body[6] = Body{inst.mass, Vec3(0, 0, inst.com_distance), inst.inertia.asDiagonal()};
  }

  // Bullet's links. Unlumped: one per body, each in its DH frame (the instrument's in
  // its shaft frame). Lumped: a body on a fixed joint joins the link it hangs from (the
  // same rigid body, fewer links for the articulated-body pass: the jacobian scene's
  // held wrist and instrument make seven links three); a link of several bodies turns
  // its frame to their principal axes, as Bullet takes a diagonal inertia.
  struct Link {
    int first = 0, last = 0;  // bodies first..last, DH frames first+1..last+1
    bool fixed = false;
    Body b;                   // in the frame of body `first`
    bool turned = false;      // the frame below turned by V to the principal axes
    Mat3 V = Mat3::Identity();
  };
  std::vector<Link> links;
  for (int k = 0; k < n_bodies; ++k) {
    if (opt.lump_fixed_links && fixed[k] && !links.empty()) {
      links.back().last = k;
      continue;
    }
    Link l;
    l.first = l.last = k;
    l.fixed = fixed[k];
    links.push_back(l);
  }
  // each body's frame in its link's first frame
  std::array<Iso3, 7> in_link;
  for (const Link& l : links) {
    in_link[l.first] = Iso3::Identity();
    for (int k = l.first + 1; k <= l.last; ++k) in_link[k] = in_link[k - 1] * in_parent[k];
  }
  for (Link& l : links) {
    if (l.first == l.last) {
      l.b = body[l.first];
      continue;
    }
    std::vector<Body> parts;
    for (int k = l.first; k <= l.last; ++k) {
      const Mat3& R = in_link[k].linear();
      parts.push_back(Body{body[k].m, in_link[k] * body[k].c, R * body[k].I * R.transpose()});
    }
    l.b = composite(parts);
    const Eigen::SelfAdjointEigenSolver<Mat3> eig_I(l.b.I);
    l.V = eig_I.eigenvectors();
    if (l.V.determinant() < 0.0) l.V.col(2) = -l.V.col(2);
    l.b.I = eig_I.eigenvalues().asDiagonal();
    l.turned = true;
  }

  const int n_links = static_cast<int>(links.size());
  // fixed base with its centre of mass at the robot frame's origin
  mb_ = std::make_unique<btMultiBody>(n_links, 1.0, btVector3(1, 1, 1), true, false);
  mb_->setBaseWorldTransform(btTransform::getIdentity());
  // a link's frame below its body-first frame: the principal axes, if turned
  const auto down = [](const Link& l, const Vec3& v) -> Vec3 { return l.turned ? Vec3(l.V.transpose() * v) : v; };
  Vec3 parent_com = Vec3::Zero();  // in the parent's first frame
  const Link* parent = nullptr;
  for (int i = 0; i < n_links; ++i) {
    const Link& l = links[i];
    const Iso3& T = in_parent[l.first];  // the link's first frame in the parent's last frame
    // ... in the parent's first frame
    const Iso3 T_in = parent && parent->last != parent->first ? in_link[parent->last] * T : T;
    const btVector3 pivot_from_parent_com = bt(parent ? down(*parent, T_in.translation() - parent_com)
                                                      : Vec3(T_in.translation() - parent_com));
    Mat3 rot = T_in.linear();
    if (parent && parent->turned) rot = parent->V.transpose() * rot;
    if (l.turned) rot = rot * l.V;
    const btVector3 com = bt(down(l, l.b.c));
    const btVector3 inertia(l.b.I(0, 0), l.b.I(1, 1), l.b.I(2, 2));
    if (l.fixed) {
      mb_->setupFixed(i, l.b.m, inertia, i - 1, parent_to_this(rot), pivot_from_parent_com, com);
    } else {
      mb_->setupRevolute(i, l.b.m, inertia, i - 1, parent_to_this(rot), bt(down(l, Vec3::UnitZ())),
                         pivot_from_parent_com, com, true);
    }
    // DH frames first+1..last+1 in the link's (Bullet's) frame, at its centre of mass
    for (int k = l.first; k <= l.last && k < 6; ++k) {
      Frame& f = frame_[k];
      f.link = i;
      f.R = l.turned ? Mat3(l.V.transpose() * in_link[k].linear()) : in_link[k].linear();
      f.p = k == l.first && !l.turned ? Vec3(-l.b.c) : down(l, in_link[k].translation() - l.b.c);
    }
    parent_com = l.b.c;
    parent = &l;
  }
  // Bullet's defaults quietly remove energy (0.04 damping) and clamp joint speed:
  // keyhole models damping itself, as joint torques.
  mb_->setLinearDamping(0.0);
  mb_->setAngularDamping(0.0);
  mb_->setMaxCoordinateVelocity(1e6);
  mb_->setUseGyroTerm(true);
  mb_->setCanSleep(false);
  mb_->finalizeMultiDof();
  // each joint's dof (a fixed joint has none): the implicit step's rows
  for (int i = 0; i < 6; ++i)
    dof_[i] = i < mb_->getNumLinks() && mb_->getLink(i).m_dofCount == 1 ? mb_->getLink(i).m_dofOffset : -1;
  for (int k = 0; k < 6; ++k) {
    if (!held(k)) {
      mb_->setJointPos(k, q0[k]);
      mb_->setJointVel(k, 0.0);
    }
  }
  if (world_) world_->addMultiBody(mb_.get());
}

ApolloSim::~ApolloSim() {
  if (world_ && mb_) world_->removeMultiBody(mb_.get());
}

void ApolloSim::read(Joints& q, Joints& qd) const {
  for (int k = 0; k < 6; ++k) {
    if (wrist_held_ && k >= 3) {
      q[k] = q0_[k];
      qd[k] = 0.0;
    } else {
      q[k] = mb_->getJointPos(k);
      qd[k] = mb_->getJointVel(k);
    }
  }
}

void ApolloSim::set_state(const Joints& q, const Joints& qd) {
  for (int k = 0; k < 6; ++k) {
    if (held(k)) continue;
    mb_->setJointPos(k, q[k]);
    mb_->setJointVel(k, qd[k]);
  }
}

void ApolloSim::actuate(const Joints& tau) {
  mb_->clearForcesAndTorques();
  for (int k = 0; k < 6; ++k) {
    if (wrist_held_ && k >= 3) continue;
    // viscous joint friction, explicit: Bullet's own joint damping is not simulated
    mb_->addJointTorque(k, tau[k] - damping_[k] * mb_->getJointVel(k));
  }
}

void ApolloSim::step() {
  if (world_) world_->stepSimulation(dt_, 0, dt_);
  else direct_step();
}

// What btMultiBodyDynamicsWorld::stepSimulation does to a multibody without colliders
// or constraints, sleeping never, RK4 off, no joint feedback (Bullet 3.24,
// btMultiBodyDynamicsWorld.cpp): solveExternalForces adds gravity to the base and
// each link, computes the articulated-body accelerations and adds them times dt to
// the velocities, and clears the forces; the constraint pass adds its (zero) delta-v;
// integrateMultiBodyTransforms steps the positions. The rest of the world's step
// (broadphase, narrowphase, islands, the solver's setup, the collider transforms)
// has nothing to act on. The same calls, in the same order, give the same bits
// (tests/robot/test_arm_step.cpp holds them to it).
void ApolloSim::direct_step() {
  Scratch& s = *scratch_;
  btMultiBody& mb = *mb_;
  mb.clearConstraintForces();
  mb.addBaseForce(s.gravity * mb.getBaseMass());
  for (int j = 0; j < mb.getNumLinks(); ++j) mb.addLinkForce(j, s.gravity * mb.getLinkMass(j));
  mb.computeAccelerationsArticulatedBodyAlgorithmMultiDof(dt_, s.r, s.v, s.m, false, false, false);
  mb.clearForcesAndTorques();
  mb.processDeltaVeeMultiDof2();
  if (implicit_) implicit_velocities();
  mb.stepPositionsMultiDof(dt_);
}

// Out of the step's line: a scene without a stiff load pays one test for it.
[[gnu::noinline]] void ApolloSim::implicit_velocities() {
  Scratch& s = *scratch_;
  btMultiBody& mb = *mb_;
  // M^-1 column by column (the articulated-body quantities are the step's), then
  // qdot' = (I + dt^2 M^-1 K_q)^-1 qdot
  // (joints 1-6; a fixed joint has no dof: its row and column stay zero)
  const std::array<int, 6>& dof = dof_;
  Mat6 Minv = Mat6::Zero();
  double force[6 + 6] = {}, out[6 + 6] = {};
  for (int j = 0; j < 6; ++j) {
    if (dof[j] < 0) continue;
    force[6 + dof[j]] = 1.0;
    mb.calcAccelerationDeltasMultiDof(force, out, s.r, s.v);
    force[6 + dof[j]] = 0.0;
    for (int i = 0; i < 6; ++i) Minv(i, j) = dof[i] < 0 ? 0.0 : out[6 + dof[i]];
  }
  Eigen::Matrix<double, 6, 1> v = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < 6; ++i) v(i) = dof[i] < 0 ? 0.0 : mb.getJointVel(i);
  const Mat6 A = Mat6::Identity() + dt_ * dt_ * Minv * load_stiffness_;
  const Eigen::Matrix<double, 6, 1> v1 = A.partialPivLu().solve(v);
  for (int i = 0; i < 6; ++i)
    if (dof[i] >= 0) mb.setJointVel(i, v1(i));
}

void ApolloSim::set_load_stiffness(const Mat6* K_q) {
  implicit_ = K_q != nullptr;
  if (implicit_) load_stiffness_ = *K_q;
}

Iso3 ApolloSim::link_frame(int i) const {
  const Frame& f = frame_[i - 1];
  const btMatrix3x3 R(f.R(0, 0), f.R(0, 1), f.R(0, 2), f.R(1, 0), f.R(1, 1), f.R(1, 2), f.R(2, 0), f.R(2, 1),
                      f.R(2, 2));
  const btMatrix3x3 r = mb_->localFrameToWorld(f.link, R);
  Iso3 t = Iso3::Identity();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) t.linear()(a, b) = r[a][b];
  t.translation() = eig(mb_->localPosToWorld(f.link, bt(f.p)));
  return t;
}

int ApolloSim::multibody_links() const { return mb_->getNumLinks(); }

Vec3 ApolloSim::tip_point() const { return link_frame(6) * tip_local_; }

double ApolloSim::kinetic_energy() const {
  // Bullet keeps spatial velocities per link after a step; recompute from them
  double e = 0.0;
  btAlignedObjectArray<btVector3> omega, vel;
  omega.resize(mb_->getNumLinks() + 1);
  vel.resize(mb_->getNumLinks() + 1);
  mb_->compTreeLinkVelocities(&omega[0], &vel[0]);
  for (int k = 0; k < mb_->getNumLinks(); ++k) {
    const btMultibodyLink& l = mb_->getLink(k);
    // velocities are in link-local coordinates, inertia is principal in the same axes
    const btVector3 w = omega[k + 1], v = vel[k + 1];
    e += 0.5 * l.m_mass * v.length2();
    e += 0.5 * (l.m_inertiaLocal.x() * w.x() * w.x() + l.m_inertiaLocal.y() * w.y() * w.y() +
                l.m_inertiaLocal.z() * w.z() * w.z());
  }
  return e;
}

}  // namespace keyhole::robot
