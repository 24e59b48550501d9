// One trial: its data (trial_data.hpp) built from the shared world model, advanced
// by the stages of stages.hpp and watched by the observers of observers.hpp. Trial
// owns the three and is the seam that the CLI, the console, the page and Python use.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "orifice/orifice.hpp"
#include "robot/apollo.hpp"
#include "sim/model.hpp"
#include "sim/observers.hpp"
#include "sim/result.hpp"
#include "sim/trial_data.hpp"

namespace keyhole::sim {

// A trial shares its model (never copied: trials of one scene read the same one) and
// keeps it alive, so the model can outlive whoever built it (a Python Scene dropped
// while its Trial runs).
class Trial {
 public:
  // Settles in the locked mode at W0 + start_offset for time.settle, then t = 0.
  // `seed`, when given, replaces the scene's seed for this trial's sensor noise.
  Trial(std::shared_ptr<const WorldModel> model, TrialConfig cfg, const LogPolicy& log = {},
        std::optional<std::uint64_t> seed = {});
  // A locked hold of W_hold from a snapshot, with the given gains (probe moves).
  Trial(std::shared_ptr<const WorldModel> model, TrialConfig cfg, const Snapshot& from,
        const Vec3& W_hold, const control::ControllerParams& gains);
  ~Trial();
  Trial(const Trial&) = delete;
  Trial& operator=(const Trial&) = delete;

  // Advances one dt; false once the trial has ended (duration reached or diverged).
  // The step is the seam for a controller outside the scene, as MuJoCo's mj_step1 /
  // mj_step2: read the state (the accessors below), set_command(), step(). Throws
  // std::logic_error, changing nothing, when the trial needs a command (an external
  // controller in adjust mode) and none was set.
  bool step();
  // The command for the next step() only: a force at W or a target for the PI at W
  // (one of them, for controller.type external; other laws ignore them), and/or a
  // J_hat for the tip law. Throws std::invalid_argument, changing nothing, for a
  // non-finite value or both f_W and W_d.
  void set_command(const ExternalCommand& c);
  // step() needs a command first: an external controller in adjust mode
  bool needs_command() const;
  bool done() const { return d_.clock.done; }
  double time() const { return d_.time(); }
  // Runs to the end and returns the result (the trial cannot be stepped after).
  TrialResult finish();
  // The result of the steps so far, finished as finish() would (the trial goes on).
  TrialResult result() const;

  const WorldModel& model() const { return *model_ptr_; }
  const std::shared_ptr<const WorldModel>& model_ptr() const { return model_ptr_; }
  const TrialConfig& config() const { return d_.cfg; }
  const Vec3& wrist() const { return d_.arm.W; }
  const Vec3& wrist_velocity() const { return d_.arm.Wdot; }
  const Vec3& wrist_measured() const { return d_.sensed.W_m; }
  const Vec3& tip_measured() const { return d_.sensed.T_m; }
  const robot::Joints& joint_velocities() const { return d_.arm.qd; }
  // m s, the PI's integral of eps_W (its force is ki times it)
  const Vec3& integral() const { return d_.control.state.integral; }
  const control::ControllerParams& gains() const { return d_.control.params; }
  const Vec3& tip() const { return d_.arm.T; }
  const Vec3& orifice_force() const { return d_.tissue.load.F; }
  const robot::ApolloSim& arm() const { return *d_.arm.sim; }
  const robot::Frames& frames() const { return d_.arm.frames; }
  const orifice::OrificeState& tissue() const { return d_.tissue.state; }
  const orifice::Shaft& shaft() const { return d_.tissue.shaft; }
  Snapshot snapshot() const;
  // Sets the joints' positions and velocities at the current instant, as MuJoCo's
  // qpos / qvel followed by mj_forward: the frames, W, T, the shaft and the encoders'
  // readings follow at once; the clock, the controller, the metrics and the tissue do
  // not (the tissue answers the shaft where it now is at the next step; restore() sets
  // it too); a tip tracker's next reading comes with the next step. Throws
  // std::invalid_argument, changing nothing, for a non-finite value, a joint at or
  // past its limit, or held joints (the jacobian plant holds 4-6) given other values;
  // std::logic_error once the trial has ended.
  void set_state(const robot::Joints& q, const robot::Joints& qd);
  // The physics back at a snapshot's instant (this trial's or another trial's of the
  // same model): the joints as set_state() sets them, the whole tissue state, the PI's
  // integral force. The same checks, and std::invalid_argument for a tissue of
  // another model.
  void restore(const Snapshot& s);

  // ---- the interactive session: change what the trial does mid-run ----
  // Switches mode from the current state: locked holds the current W, free leaves
  // gravity compensation alone, adjust keeps the current target.
  void set_mode(Mode m);
  Mode mode() const { return d_.clock.mode; }
  // Adjust mode towards T + delta_T (m) with the trial's law, from the current state;
  // the PI's integral and J_hat carry over.
  void command(const Vec3& delta_T);
  // A hand on the instrument: a constant force (N) at the tip until changed.
  void push(const Vec3& F);
  // Lifts the duration limit (an open-ended session).
  void unlimited();
  const Vec3& target() const { return d_.control.state.T_d; }
  const Vec3& tip_target() const { return d_.control.state.T_d; }  // T_d, as target()
  const Mat3& J_hat() const { return d_.control.state.est.J_hat; }
  const robot::Joints& joints() const { return d_.arm.q; }
  // The current state as a capture, and the result so far (for drawing).
  Capture capture_now() const;
  const TrialResult& result_so_far() const { return d_.result; }
  // the last J probed during the trial (output.probe_dt), if any
  const std::optional<Probe>& last_probe() const { return obs_.probe; }
  // total mechanical energy: arm kinetic + gravity potential + tissue springs, J
  double energy() const;

 // the trial's data and observers, read-only (tests, tools that draw a trial)
  const TrialData& data() const { return d_; }
  const Observers& observers() const { return obs_; }

 private:
  // set_state()'s and restore()'s checks of q and qd, and the joints placed there
  void check_joint_state(const robot::Joints& q, const robot::Joints& qd) const;
  void place_joints(const robot::Joints& q, const robot::Joints& qd);
  void build(const robot::Joints& q);  // arm, tissue and plant at q
  control::ControllerParams enter_hold();
  // the stages of one step before the clock ticks, and those after it
  void advance();
  bool sense_now();
  void hold_step();
  void settle(double duration, const Vec3& offset);
  void settle_to_rest(double cap, const Vec3& offset);
  void start_clock();

  std::shared_ptr<const WorldModel> model_ptr_;
  TrialData d_;
  Observers obs_;
};

// Thrown by run_trial when its cancel flag is set.
struct Cancelled {};

// Runs one trial (and its J measurement at t = 0). `cancel`, when given, is polled
// every step. The caller keeps `model` alive for the call.
TrialResult run_trial(const WorldModel& model, const TrialConfig& cfg, const LogPolicy& log = {},
                      const std::atomic<bool>* cancel = nullptr);

// The J measurement's holds (measure_jacobian), each output.probe_hold long.
inline constexpr int kProbeHolds = 6;

// The stiff W hold used to settle before a trial and to probe J.
control::ControllerParams probe_hold_gains();

// Measures J at the snapshot: W moved by +-h along each axis, each hold settled for
// the scene's output.probe_hold. `cancel`, when given, is polled every step (Cancelled).
// The caller keeps `model` alive for the call.
Probe measure_jacobian(const WorldModel& model, const TrialConfig& cfg, const Snapshot& at);
Probe measure_jacobian(const std::shared_ptr<const WorldModel>& model, const TrialConfig& cfg,
                       const Snapshot& at, const std::atomic<bool>* cancel = nullptr);

}  // namespace keyhole::sim
