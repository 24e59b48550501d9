// The validated scene: plain data read from a YAML scene file (SPEC §4), SI units.
// Everything downstream (world model, trials, outputs) is built from this and never
// looks at YAML again.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace keyhole {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Where a value came from: a scene file, or one `--set` override. Lines and columns
// are 1-based, as editors show them.
struct SourceLoc {
  std::string file;
  int line = 0;
  int col = 0;
};

// One problem with the input, printed as `FILE:LINE:COL: error: KEY.PATH: message`.
struct Diagnostic {
  SourceLoc loc;
  std::string path;  // dotted key path with list indexes, e.g. trials.0.delta_T
  std::string message;
  std::string str() const;
};

// Thrown for bad input; carries every problem found, in file order.
class SceneError : public std::runtime_error {
 public:
  explicit SceneError(std::vector<Diagnostic> diags);
  const std::vector<Diagnostic>& diagnostics() const { return diags_; }

 private:
  std::vector<Diagnostic> diags_;
};

enum class OrificeType { jacobian, fulcrum, foam, rectal };
enum class ControllerType { wrist, tip, adaptive };
enum class Increment { consecutive, accumulated };
// Paper §II-B: free = gravity compensation only, locked = PI at W holding W0,
// adjust = move the tip by delta_T with the trial's controller.
enum class Mode { free, locked, adjust };

const char* to_string(OrificeType t);
const char* to_string(ControllerType t);
const char* to_string(Increment i);
const char* to_string(Mode m);

// One body of the arm, in its modified-DH link frame.
struct LinkParams {
  double mass = 1.0;             // kg
  Vec3 com = Vec3::Zero();       // m, centre of mass in the DH frame of the link
  Vec3 inertia = Vec3::Ones();   // kg m^2, principal moments about the COM, link axes
};

struct RobotConfig {
  std::array<double, 6> q0{};             // rad, joint angles at the start of a trial
  std::array<LinkParams, 6> links{};      // links 1..6 (index 0 = link 1)
  std::array<double, 6> joint_damping{};  // N m s/rad, viscous, every joint
  std::array<double, 6> q_min{};          // rad, joint limits (a trial that reaches one diverges)
  std::array<double, 6> q_max{};
  double gravity_compensation = 1.0;      // scale on tau_grav (1 = exact model)
  Vec3 gravity = Vec3(0, 0, -9.81);       // m/s^2, robot frame
};

// The ultrasound probe, rigidly mounted on link 6, its axis through W.
struct InstrumentConfig {
  double length = 0.30;          // m, L = |T - W|
  Vec3 axis = Vec3(0, 0, 1);     // unit, shaft direction W->T in the link-6 frame
  double mass = 0.30;            // kg
  double com_distance = 0.15;    // m, from W along the axis
  Vec3 inertia = Vec3(2.3e-3, 2.3e-3, 1.0e-4);  // kg m^2 about the COM (x, y across, z along)
};

struct OrificeConfig {
  OrificeType type = OrificeType::jacobian;
  Mat3 jacobian = Mat3::Identity();  // jacobian orifice: T = T0 + J (W - W0)
};

struct BroydenConfig {
  double alpha = 0.5;                          // eq. 12 gain, (0, 1]
  double r_eps = 1e-4;                         // m, eq. 14 threshold
  Increment increment = Increment::consecutive;
};

struct ControllerConfig {
  ControllerType type = ControllerType::tip;
  double kp = 60.0;    // N/m, proportional gain at W (eq. 3)
  double ki = 20.0;    // N/(m s), integral gain at W
  double kd = 30.0;    // N s/m, damping of the impedance at W (not in eq. 3; see README)
  Mat3 J_hat0 = Mat3::Identity();
  BroydenConfig broyden;
};

struct TrialConfig {
  std::string name;
  Vec3 delta_T = Vec3::Zero();  // m, commanded tip displacement
  Mode mode = Mode::adjust;
  ControllerConfig controller;  // the scene's controller with the trial's overrides
  SourceLoc loc;                // where the trial is defined (for late errors)
};

struct MetricsConfig {
  double tolerance = 5e-4;            // m
  std::optional<double> divergence;   // m; default max(50 mm, 5 |dT|) per trial
};

struct Scene {
  std::string name;       // `name:` or the file's stem
  std::string file;       // path as given
  std::uint64_t seed = 0;
  double duration = 10.0;  // s
  double dt = 1e-3;        // s, physics and control step
  double log_dt = 0.01;    // s, CSV sample period
  RobotConfig robot;
  InstrumentConfig instrument;
  OrificeConfig orifice;
  ControllerConfig controller;  // scene default
  MetricsConfig metrics;
  std::vector<TrialConfig> trials;
};

// The documented default of every key (Apollo from Table III, a tip controller, a
// jacobian orifice with the paper's J). The parser starts from this.
Scene default_scene();

// Reads, overrides and validates a scene. `overrides` are `PATH=VALUE` strings
// (SPEC §5) applied before validation. Throws SceneError with every problem found.
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});

// Same, from text already in memory (`file` names it in messages).
Scene parse_scene(const std::string& text, const std::string& file,
                  const std::vector<std::string>& overrides = {});

}  // namespace keyhole
