// Apollo as a double-precision Bullet btMultiBody (Featherstone): six revolute DH
// links and the instrument fixed to the sixth. One instance per trial, sharing
// nothing mutable. The arm has no colliders and no constraints, so a step is
// Bullet's own Featherstone calls in the order its world makes them (direct_step in
// apollo.cpp), without the world's collision, island and solver passes around them;
// and the bodies on fixed joints (the instrument; the jacobian orifice's held wrist)
// are lumped into the link they hang from, one rigid body, so the articulated-body
// pass walks fewer links (three instead of seven with a held wrist). The world's step
// and the unlumped chain stay available (ApolloOptions), and a test holds the trials'
// arm to them at every step.
#pragma once

#include <array>
#include <memory>

#include "robot/kinematics.hpp"

class btMultiBody;
class btMultiBodyDynamicsWorld;
class btCollisionConfiguration;
class btCollisionDispatcher;
class btBroadphaseInterface;
class btMultiBodyConstraintSolver;

namespace keyhole::robot {

struct ApolloOptions {
  bool wrist_held = false;  // joints 4-6 built as fixed at q0 (the jacobian orifice)
  double dt = 1e-3;         // s
  // step through btMultiBodyDynamicsWorld::stepSimulation (what a scene with colliders
  // or constraints would need; none has them) instead of the direct Featherstone step
  bool world_step = false;
  // bodies on fixed joints (the instrument; a held wrist) lumped into the link they
  // hang from: the same rigid bodies, fewer links to step. Off: one Bullet link per
  // DH link and the instrument (the tests' reference chain).
  bool lump_fixed_links = true;
};

// Which step an arm takes, and why (run.json's "arm_step").
const char* arm_step_reason(const ApolloOptions& opt);

class ApolloSim {
 public:
  ApolloSim(const KinematicModel& kin, const RobotConfig& robot, const InstrumentConfig& inst,
            const Joints& q0, const ApolloOptions& opt);
  ~ApolloSim();
  ApolloSim(const ApolloSim&) = delete;
  ApolloSim& operator=(const ApolloSim&) = delete;

  // encoders: joint angles (rad) and rates (rad/s); held joints read their q0
  void read(Joints& q, Joints& qd) const;
  // sets joint angles and rates of the moving joints (held joints keep q0)
  void set_state(const Joints& q, const Joints& qd);
  // joint torques (N m) for this step; viscous joint damping is added here
  void actuate(const Joints& tau);
  // The joint-space stiffness K_q of the external load for the next step (N m/rad):
  // the step then takes the load as tau(q + dq) = tau(q) - K_q dq, linearly implicit
  // (the velocities solve (I + dt^2 M^-1 K_q) qdot = the explicit step's), so that a
  // stiff tissue on a light instrument does not bound dt. Direct step only; null:
  // off (the explicit step, to the bit).
  void set_load_stiffness(const Mat6* K_q);
  bool held(int joint) const { return wrist_held_ && joint >= 3; }
  // one physics step of dt
  void step();

  // DH frame i (1..6) as Bullet has it, and the instrument tip, in the robot frame
  Iso3 link_frame(int i) const;
  Vec3 tip_point() const;
  // kinetic energy of the arm and instrument, J (tests)
  double kinetic_energy() const;
  btMultiBody& multibody() { return *mb_; }
  int multibody_links() const;
  bool world_step() const { return world_ != nullptr; }

 private:
  void direct_step();
  void implicit_velocities();

  std::unique_ptr<btCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btMultiBodyConstraintSolver> solver_;
  std::unique_ptr<btMultiBodyDynamicsWorld> world_;
  std::unique_ptr<btMultiBody> mb_;
  // DH frame k+1 in Bullet's link `link` (its centre of mass, its axes)
  struct Frame {
    int link = 0;
    Mat3 R;
    Vec3 p;
  };
  std::array<Frame, 6> frame_;
  Vec3 tip_local_;
  Joints q0_;
  std::array<double, 6> damping_;
  bool wrist_held_;
  double dt_;
  // the direct step's scratch, sized once (Bullet resizes them to the same size)
  struct Scratch;
  std::unique_ptr<Scratch> scratch_;
  Mat6 load_stiffness_ = Mat6::Zero();
  bool implicit_ = false;
  std::array<int, 6> dof_{};
};

}  // namespace keyhole::robot
