// The stages of one step, free functions of (world model, trial data), in the order
// they run. A trial's cycle is
//
//   sense -> measure -> target | estimate -> control -> actuate -> orifice -> integrate | sense ...
//
// the first three at t = 0 (Trial's constructor), then a step is estimate ... integrate,
// the clock's tick, and sense -> measure -> target at the new instant, after which the
// observers (observers.hpp) see it. Trial (trial.hpp) runs them; settling and the J
// probe's holds run the same stages with clock.settling set.
#pragma once

#include <string>

#include "sim/model.hpp"
#include "sim/trial_data.hpp"

namespace keyhole::sim::stage {

// The trial ends here, diverged, for `reason`.
void stop(TrialData& d, const std::string& reason);

// The joints read from the arm, the kinematics (kinematics()), and at a running
// instant the checks that end a trial (an overflowing error, a joint limit, the
// divergence threshold) and the target's truth. False when the state cannot be used
// (non-finite): nothing after it may read it.
bool sense(const WorldModel& m, TrialData& d);
// sense()'s kinematics: frames, W, T, the shaft, W's rate from q and qd
bool kinematics(const WorldModel& m, TrialData& d);
// The sensors: W_m, T_m from the truth (measure_encoders()), the tip tracker's reading.
void measure(const WorldModel& m, TrialData& d);
// the encoders alone (W_m, T_m, the probe's orientation), quantized when they have a
// resolution
void measure_encoders(const WorldModel& m, TrialData& d);
// T_d from the target as measured (its image, or the truth without one).
void target(const WorldModel& m, TrialData& d);
// The adaptive laws' estimate of J (and an external J_hat for this step).
void estimate(const WorldModel& m, TrialData& d);
// The law of the mode: the command's force at W.
void control(const WorldModel& m, TrialData& d);
// Motor torques: gravity compensation plus J_r^T f, through the drives' limits.
void actuate(const WorldModel& m, TrialData& d);
// The tissue's step and its push on the shaft, as joint torques (and, when the
// tissue gives its load's stiffness, that stiffness in joint space for the arm's
// implicit step).
void orifice(const WorldModel& m, TrialData& d);
// The shaft's motion per joint: column j is (dW, dtheta) / dq_j, W's velocity and
// the shaft's angular velocity; its transpose maps the load (F, M_W) to joint torques.
Mat6 shaft_jacobian(const robot::Frames& f, const Vec3& W);
// The arm under motor, tissue and hand torques: one multibody step.
void integrate(const WorldModel& m, TrialData& d);

// m, the target - T in the probe's frame (truth)
Vec3 image_truth(const TrialData& d);
// m, the true target's offset from T0 + delta_T at the current instant
Vec3 target_offset(const WorldModel& m, const TrialData& d);

}  // namespace keyhole::sim::stage
