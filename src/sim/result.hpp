// What a trial produces and what its seams exchange: the logged rows, the J probe,
// the captures for drawing, the result, an external command, a snapshot of the physics.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "orifice/orifice.hpp"
#include "robot/apollo.hpp"
#include "sim/metrics.hpp"
#include "sim/model.hpp"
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

}  // namespace keyhole::sim
