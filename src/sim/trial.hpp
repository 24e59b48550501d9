// One trial: per-trial state built from the world model, advanced by a step made of
// named stages, sense (truth) -> measure (sensors) -> target -> estimate -> control ->
// actuate -> orifice -> integrate (and log).
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "orifice/jacobian.hpp"
#include "orifice/orifice.hpp"
#include "robot/apollo.hpp"
#include "sim/metrics.hpp"
#include "sim/model.hpp"
#include "sim/sensor.hpp"
#include "sim/target.hpp"

namespace keyhole::sim {

enum class Status { converged, not_converged, diverged };
const char* to_string(Status s);

// One logged row, SI units.
struct Sample {
  double t = 0.0;
  Vec3 W, W_d, T, T_d;
  double e = 0.0;
  Mat3 J_hat;
  Vec3 tau;  // N m, motor torques of joints 1-3 held over the step that ended at t
  Vec3 F;    // N, force of the orifice on the instrument over that step
  robot::Joints q;  // rad, joints 1-6
  // m, T_d - T along the channel axis (orifice.axis, the insertion axis) and the norm
  // of the rest, across it
  double e_axial = 0.0, e_lateral = 0.0;
  Mat3 J_p = Mat3::Zero();  // the last probed J (only with output.probe_dt)
  Vec3 W_m = Vec3::Zero(), T_m = Vec3::Zero();  // m, what the controller measured (sensors)
  Vec3 X = Vec3::Zero();  // m, the true target (T_d follows its measurement)
};

// Receives a trial's rows as they are logged (e.g. a CSV file being written).
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void write(const Sample& s) = 0;
};

// What a trial does with its rows. TrialResult::log keeps every row by default; a
// long run thins it to a bounded copy (for plots and snapshot trails) and streams the
// full rows to a sink instead.
struct LogPolicy {
  SampleSink* sink = nullptr;  // every row, as it is logged
  // 0: result.log keeps every row. Else at most about this many: every n-th row (n
  // from the trial's length) and the last, or with `recent` the latest rows only
  // (between max_kept and 2 max_kept of them, for an open-ended trial).
  std::size_t max_kept = 0;
  bool recent = false;
};

// J measured by small settled W displacements (finite differences).
struct Probe {
  Mat3 J = Mat3::Zero();
  Vec3 W = Vec3::Zero(), T = Vec3::Zero();
  Vec3 pivot = Vec3::Zero();  // instantaneous centre of rotation on the shaft, m
};

// The state needed to draw one instant of a trial (rendered after the run, on the
// main thread, so the physics never waits for a GPU).
struct Capture {
  double t = 0.0;                  // s
  robot::Joints q;                 // rad
  std::vector<Vec3> nodes;         // spring network node positions, m
  Vec3 W = Vec3::Zero(), T = Vec3::Zero(), T_d = Vec3::Zero();
  Vec3 F = Vec3::Zero();           // N, orifice force on the instrument
};

struct TrialResult {
  std::string name;
  std::optional<CampaignSlot> campaign;  // the trial's (group, index) in a campaign
  ControllerType controller = ControllerType::tip;
  Mode mode = Mode::adjust;
  OrificeType orifice = OrificeType::jacobian;
  Status status = Status::not_converged;
  std::string stop_reason;  // why a diverged trial stopped; empty otherwise
  double end_time = 0.0;    // s, time of the last sample
  MetricsResult metrics;
  double max_orifice_force = 0.0;  // N
  // tissue safety: peak normal contact force over the wall patch it loads (Pa), peak
  // |spring strain|, time the orifice force spent above metrics.force_limit (s)
  double peak_contact_pressure = 0.0;
  double peak_strain = 0.0;
  double time_over_force_limit = 0.0;
  // robot.torque_limit / speed_limit: the limits are set, and the time a drive of
  // joints 1-3 spent saturated (s)
  bool limited = false;
  double time_saturated = 0.0;
  double settle_time = 0.0;  // s spent settling before t = 0
  Mat3 final_J_hat = Mat3::Identity();
  std::int64_t J_hat_updates = 0;
  std::int64_t damped_solves = 0;  // control steps where J_hat was too near singular
  std::optional<Probe> probe_start;  // J measured at t = 0
  bool probed = false;               // output.probe_dt is on: samples carry J_p
  bool measured = false;             // sensors are on: the CSV logs W_m, T_m
  std::optional<TrackingResult> tracking;  // a moving or measured target
  // s the true target spent outside the image's field of view (sensors.target.fov only)
  std::optional<double> time_out_of_view;
  std::optional<Probe> probe_final;  // the last J probed (at the last sample)
  double probe_final_t = 0.0;        // s, when it was probed
  std::vector<Sample> log;
  std::vector<Capture> captures;     // at the scene's render times that the trial reached
};

// A command from outside the scene's controller for one step (the Python binding's
// trial.step(f_W=..., W_d=..., J_hat=...)); see Trial::set_command.
struct ExternalCommand {
  std::optional<Vec3> f_W;    // N, force at W, added to gravity compensation
  std::optional<Vec3> W_d;    // m, target of the scene's PI at W (eq. 3)
  std::optional<Mat3> J_hat;  // replaces the estimate the scene's tip law uses
};

// Everything needed to restart the physics from an instant (the full tissue state:
// nodes, creep arms, friction stick points).
struct Snapshot {
  robot::Joints q, qd;
  orifice::OrificeState tissue;
  Vec3 f_integral = Vec3::Zero();  // N, the PI's integral force ki * int(eps)
  // the integral itself and the gain it was taken with: restore() into a trial with
  // the same ki takes it exactly (ki * x / ki is not always x)
  Vec3 integral = Vec3::Zero();  // m s
  double ki = 0.0;               // N/(m s)
};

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
  bool done() const { return done_; }
  double time() const { return static_cast<double>(k_) * dt_; }
  // Runs to the end and returns the result (the trial cannot be stepped after).
  TrialResult finish();
  // The result of the steps so far, finished as finish() would (the trial goes on).
  TrialResult result() const;

  const WorldModel& model() const { return model_; }
  const std::shared_ptr<const WorldModel>& model_ptr() const { return model_ptr_; }
  const TrialConfig& config() const { return cfg_; }
  const Vec3& wrist() const { return W_; }
  const Vec3& wrist_velocity() const { return Wdot_; }
  const Vec3& wrist_measured() const { return Wm_; }
  const Vec3& tip_measured() const { return Tm_; }
  const robot::Joints& joint_velocities() const { return qd_; }
  // m s, the PI's integral of eps_W (its force is ki times it)
  const Vec3& integral() const { return ctrl_.integral; }
  const control::ControllerParams& gains() const { return params_; }
  const Vec3& tip() const { return T_; }
  const Vec3& orifice_force() const { return load_.F; }
  const robot::ApolloSim& arm() const { return *arm_; }
  const robot::Frames& frames() const { return frames_; }
  const orifice::OrificeState& tissue() const { return tissue_; }
  const orifice::Shaft& shaft() const { return shaft_; }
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
  Mode mode() const { return mode_; }
  // Adjust mode towards T + delta_T (m) with the trial's law, from the current state;
  // the PI's integral and J_hat carry over.
  void command(const Vec3& delta_T);
  // A hand on the instrument: a constant force (N) at the tip until changed.
  void push(const Vec3& F);
  // Lifts the duration limit (an open-ended session).
  void unlimited();
  const Vec3& target() const { return ctrl_.T_d; }
  const Vec3& tip_target() const { return ctrl_.T_d; }  // T_d (target() is also a stage)
  const Mat3& J_hat() const { return ctrl_.est.J_hat; }
  const robot::Joints& joints() const { return q_; }
  // The current state as a capture, and the result so far (for drawing).
  Capture capture_now() const;
  const TrialResult& result_so_far() const { return result_; }
  // the last J probed during the trial (output.probe_dt), if any
  const std::optional<Probe>& last_probe() const { return probe_; }
  // total mechanical energy: arm kinetic + gravity potential + tissue springs, J
  double energy() const;

 private:
  bool sense();
  // sense()'s kinematics: frames, W, T, the shaft, W's rate from q and qd
  bool kinematics();
  // measure()'s encoders (W_m, T_m, the probe's orientation), without the tip tracker
  void measure_encoders();
  // set_state()'s and restore()'s checks of q and qd, and the joints placed there
  void check_joint_state(const robot::Joints& q, const robot::Joints& qd) const;
  void place_joints(const robot::Joints& q, const robot::Joints& qd);  // false when the state is unusable (non-finite, joint limit, diverged)
  void measure();  // the sensors: Wm_, Tm_ from the truth W_, T_
  void target();   // T_d from the (measured) target
  void estimate();
  Vec3 image_truth() const;  // m, the target - T in the probe's frame (truth)
  Vec3 target_offset() const;  // m, the true target's offset from T0 + delta_T now
  void control();
  void actuate();
  void saturate(const Vec3& grav);  // the drives' torque and speed limits, anti-windup
  void orifice();    // the tissue's step and its load on the shaft
  void integrate();  // the arm under motor, tissue and hand torques, one Bullet step
  void log();
  // the finishing touches of a result (last row, metrics, status), shared by finish()
  // and result()
  void complete(TrialResult& r, const std::optional<Sample>& unkept) const;
  void stop(const std::string& reason);
  void build(const robot::Joints& q);  // arm, tissue and plant at q
  control::ControllerParams enter_hold();
  void settle(double duration, const Vec3& offset);
  void settle_to_rest(double cap, const Vec3& offset);
  void start_clock();
  void capture();
  void probe_now();  // J measured on a copy of the current state (output.probe_dt)

  std::shared_ptr<const WorldModel> model_ptr_;
  const WorldModel& model_;  // *model_ptr_
  TrialConfig cfg_;
  std::uint64_t seed_ = 0;   // of the sensors' noise
  std::optional<ExternalCommand> pending_;  // for the next step() (set_command)
  std::unique_ptr<robot::ApolloSim> arm_;
  orifice::JacobianPlant plant_;
  orifice::OrificeState tissue_;
  orifice::Shaft shaft_;
  orifice::Load load_;
  control::ControllerParams params_;
  control::ControllerState ctrl_;
  control::Command cmd_;
  MetricsAccumulator metrics_;
  TrialResult result_;

  Mode mode_;                 // the mode being run (locked while settling)
  bool settling_ = false;
  double dt_;
  std::int64_t k_ = 0;        // current sample index, t = k dt
  std::int64_t steps_ = 0;    // samples after the first
  std::int64_t log_every_ = 1;
  LogPolicy log_policy_;
  std::int64_t rows_ = 0;        // rows logged so far
  std::int64_t keep_every_ = 1;  // result_.log keeps rows with rows_ % keep_every_ == 0
  std::optional<Sample> unkept_; // the latest row not kept (kept at the end: the last row)
  std::vector<std::int64_t> capture_steps_;  // sample indexes to capture, ascending
  std::size_t next_capture_ = 0;
  std::int64_t probe_every_ = 0;  // samples between probes, 0 = off
  std::optional<Probe> probe_;
  double probe_t_ = 0.0;
  double divergence_ = 0.0;
  bool done_ = false;

  robot::Joints q_, qd_, tau_motor_, tau_orifice_;
  robot::Frames frames_;
  Vec3 W_, Wdot_, T_;         // the truth
  Vec3 Wm_ = Vec3::Zero(), Tm_ = Vec3::Zero();  // as measured (= the truth without sensors)
  PositionSensor tip_sensor_;
  PositionSensor target_sensor_;
  TargetMotion target_;
  bool tracked_ = false;       // the target moves or is measured
  Vec3 target_center_ = Vec3::Zero();  // m, T0 + delta_T
  Vec3 target_true_ = Vec3::Zero();    // m, at time()
  Vec3 target_held_ = Vec3::Zero();    // m, the last measured target (for its velocity)
  TrackingAccumulator tracking_;
  TissuePoint tissue_point_;            // a tissue target's tie to the network
  Vec3 target_velocity_ = Vec3::Zero(); // m/s, the true target's, at time()
  // sensors.target.frame: probe: the image gives target - T in the probe's frame
  bool probe_image_ = false;
  bool in_view_ = true;        // the image's last sample saw the target (fov)
  std::int64_t out_of_view_steps_ = 0;  // steps that ended with the true target out of the fov
  Vec3 W_hold_ = Vec3::Zero(); // m, where the tip laws hold while it is out of view
  Mat3 R_m_ = Mat3::Identity();  // the probe's orientation as the encoders give it
  Mat3 J_r_ = Mat3::Zero();  // eq. 2 at the sensed q, for Wdot and the torques
  Vec3 hand_ = Vec3::Zero();  // N, external push at the tip (interactive)
  Vec3 tau3_;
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
