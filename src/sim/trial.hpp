// One trial: per-trial state built from the world model, advanced by a step made of
// named stages, sense -> estimate -> control -> actuate -> physics -> log.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "orifice/jacobian.hpp"
#include "robot/apollo.hpp"
#include "sim/metrics.hpp"
#include "sim/model.hpp"

namespace keyhole::sim {

enum class Status { converged, not_converged, diverged };
const char* to_string(Status s);

// One logged row (SPEC §6), SI units.
struct Sample {
  double t = 0.0;
  Vec3 W, W_d, T, T_d;
  double e = 0.0;
  Mat3 J_hat;
  Vec3 tau;  // N m, motor torques of joints 1-3 held over the step that ended at t
  Vec3 F;    // force of the orifice on the instrument, N
};

struct TrialResult {
  std::string name;
  ControllerType controller = ControllerType::tip;
  Mode mode = Mode::adjust;
  OrificeType orifice = OrificeType::jacobian;
  Status status = Status::not_converged;
  std::string stop_reason;  // why a diverged trial stopped; empty otherwise
  double end_time = 0.0;    // s, time of the last sample
  MetricsResult metrics;
  double max_orifice_force = 0.0;  // N
  Mat3 final_J_hat = Mat3::Identity();
  std::int64_t J_hat_updates = 0;
  std::int64_t damped_solves = 0;  // control steps where J_hat was too near singular
  std::vector<Sample> log;
};

class Trial {
 public:
  Trial(const WorldModel& model, const TrialConfig& cfg);
  ~Trial();
  Trial(const Trial&) = delete;
  Trial& operator=(const Trial&) = delete;

  // Advances one dt; false once the trial has ended (duration reached or diverged).
  bool step();
  bool done() const { return done_; }
  double time() const { return k_ * dt_; }
  // Runs to the end and returns the result (the trial cannot be stepped after).
  TrialResult finish();

  const Vec3& wrist() const { return W_; }
  const Vec3& tip() const { return T_; }
  const robot::ApolloSim& arm() const { return *arm_; }

 private:
  bool sense();  // false when the state is unusable (non-finite, joint limit, diverged)
  void estimate();
  void control();
  void actuate();
  void physics();
  void log();
  void stop(const std::string& reason);

  const WorldModel& model_;
  const TrialConfig& cfg_;
  std::unique_ptr<robot::ApolloSim> arm_;
  orifice::JacobianPlant plant_;
  control::ControllerParams params_;
  control::ControllerState ctrl_;
  control::Command cmd_;
  MetricsAccumulator metrics_;
  TrialResult result_;

  double dt_;
  std::int64_t k_ = 0;        // current sample index, t = k dt
  std::int64_t steps_;        // samples after the first
  std::int64_t log_every_;
  double divergence_;
  bool done_ = false;

  robot::Joints q_, qd_;
  robot::Frames frames_;
  Vec3 W_, Wdot_, T_, F_;
  Vec3 tau3_;
};

TrialResult run_trial(const WorldModel& model, const TrialConfig& cfg);

}  // namespace keyhole::sim
