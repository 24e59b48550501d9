// One trial's state as plain data, the way MuJoCo keeps mjData beside mjModel: the
// world model (model.hpp) is shared and immutable, a TrialData is built from it per
// trial, and the stages (stages.hpp) and observers (observers.hpp) are free functions
// of (model, data). Grouped by the stage that writes each part; SI units throughout.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "control/controller.hpp"
#include "orifice/orifice.hpp"
#include "robot/apollo.hpp"
#include "sim/model.hpp"
#include "sim/result.hpp"
#include "sensor/sensor.hpp"
#include "sim/target.hpp"
#include "target/target.hpp"

namespace keyhole::sim {

// The clock and what the trial is doing.
struct ClockData {
  double dt = 1e-3;             // s, one step
  std::int64_t k = 0;           // current sample, t = k dt
  std::int64_t steps = 0;       // samples after the first (the trial ends at k = steps)
  Mode mode = Mode::locked;     // the mode being run (locked while settling)
  bool settling = false;        // before t = 0 (or a probe's hold): no metrics, no divergence
  bool done = false;
  double divergence = 0.0;      // m, the tip error that stops an adjust move
};

// The arm, its truth and its torques.
struct ArmData {
  std::unique_ptr<robot::ApolloSim> sim;  // the multibody (robot/ keeps Bullet to itself)
  robot::Joints q, qd;                    // rad, rad/s, read after the last integration
  robot::Joints tau_motor, tau_orifice;   // N m, this step's motor and tissue torques
  Mat6 K_orifice = Mat6::Zero();          // N m/rad, the load's stiffness in joints (when the tissue gave one)
  robot::Frames frames;                   // the links' frames at q
  Vec3 W, Wdot, T;                        // m, m/s: the truth at q, qd
  Mat3 J_r = Mat3::Zero();                // eq. 2 at q, for Wdot and the torques
  Vec3 tau3;                              // N m, motor torques of joints 1-3 after the drives' limits
  Vec3 hand = Vec3::Zero();               // N, a hand's push at the tip (interactive)
};

// The orifice: the tissue's state and its push on the shaft.
struct TissueData {
  orifice::OrificeState state;    // the kind's: nodes, creep arms, stick points; the plant's W0, T0
  orifice::Shaft shaft;           // the instrument as the tissue sees it
  orifice::Load load;             // the last step's force and moment on the shaft
};

// What the controller sees: the encoders, the tip tracker, the target's image.
struct SensedData {
  Vec3 W_m = Vec3::Zero(), T_m = Vec3::Zero();  // m, as measured (the truth without sensors)
  Mat3 R_m = Mat3::Identity();                  // the probe's orientation from the encoders
  sensor::Reader tip;
  sensor::Reader target;
  sensor::Reader encoders;
  // sensors.target.frame: probe: the image gives target - T in the probe's frame,
  // seen within its field of view
  bool probe_image = false;
  sensor::FieldOfView fov;
  bool in_view = true;          // the image's last sample saw the target (fov)
  Vec3 W_hold = Vec3::Zero();   // m, where the tip laws hold while it is out of view
};

// The target: where it truly is, and how it moves.
struct TargetData {
  target::TargetMotion motion;
  bool tracked = false;                 // the target moves or is measured
  Vec3 center = Vec3::Zero();           // m, T0 + delta_T
  Vec3 truth = Vec3::Zero();            // m, at the current instant
  Vec3 held = Vec3::Zero();             // m, the last measured target (for its velocity)
  Vec3 velocity = Vec3::Zero();         // m/s, the true target's
  target::TissuePoint tissue_point;             // a tissue target's tie to the network
};

// The law, its state and this step's command.
struct ControlData {
  control::ControllerParams params;
  control::ControllerState state;       // T_d, W_d, the integral, J_hat and its estimator
  control::Command cmd;                 // this step's force at W
  std::optional<ExternalCommand> pending;  // for the next step only (Trial::set_command)
};

// m, the tip's commanded move: free and locked trials hold the start whatever
// delta_T says
inline Vec3 commanded(const TrialConfig& cfg) { return cfg.mode == Mode::adjust ? cfg.delta_T : Vec3::Zero(); }

struct TrialData {
  TrialConfig cfg;
  std::uint64_t seed = 0;  // of the sensors' noise
  ClockData clock;
  ArmData arm;
  TissueData tissue;
  SensedData sensed;
  TargetData target;
  ControlData control;
  // the result as the stages build it: status and stop reason, the counters they keep
  // (damped solves, saturated time); the observers add the rest
  TrialResult result;

  double time() const { return static_cast<double>(clock.k) * clock.dt; }
};

}  // namespace keyhole::sim
