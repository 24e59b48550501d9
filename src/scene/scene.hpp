// The validated scene: plain data read from a YAML scene file, SI units.
// Everything downstream (world model, trials, outputs) is built from this and never
// looks at YAML again.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/schema.hpp"
#include "core/types.hpp"

namespace keyhole {

// Where a value came from: a scene file, or one `--set` override. Lines and columns
// are 1-based, as editors show them.
struct SourceLoc {
  std::string file;
  int line = 0;
  int col = 0;
};

// Limits on input, so that hostile input fails fast and in bounded memory (see
// docs/reliability.md; the tree's own limits are in tree.hpp).
inline constexpr std::size_t kMaxSceneBytes = 1 << 20;     // a scene file
inline constexpr std::size_t kMaxOverrideBytes = 4096;     // one `--set PATH=VALUE`
inline constexpr std::size_t kMaxOverrideDepth = 16;       // keys in an override's PATH
inline constexpr std::size_t kMaxNameLength = 100;         // scene and trial names
inline constexpr std::size_t kMaxShownDiagnostics = 20;    // then "... and N more"
inline constexpr double kMaxJacobianEntry = 1e3;           // |J_ij|, orifice and J_hat0

// True when `s` is well-formed UTF-8.
bool valid_utf8(std::string_view s);
// `s` for one line of a message: newlines, control bytes and bytes that are not
// UTF-8 written as \n, \t, \r, \xNN.
std::string escape(std::string_view s);
// At most `max` bytes of `s` (cut before a UTF-8 sequence, never inside one), then
// "..." and the whole length: what a message echoes of the user's input.
std::string clip(std::string_view s, std::size_t max = 80);

// One problem with the input, printed as `FILE:LINE:COL: error: KEY.PATH: message`.
struct Diagnostic {
  SourceLoc loc;
  std::string path;  // dotted key path with list indexes, e.g. trials.0.delta_T
  std::string message;
  bool warning = false;     // printed as `warning:`; a warning never stops a run
  std::string str() const;  // escaped: always one line
};

// The first kMaxShownDiagnostics lines, then "... and N more errors".
std::string format_diagnostics(const std::vector<Diagnostic>& diags);

// Thrown for bad input; carries every problem found, in file order.
class SceneError : public std::runtime_error {
 public:
  explicit SceneError(std::vector<Diagnostic> diags);
  const std::vector<Diagnostic>& diagnostics() const { return diags_; }

 private:
  std::vector<Diagnostic> diags_;
};

// one id per line of scene/orifices.def (the table of orifice types)
enum class OrificeType {
#define KEYHOLE_ORIFICE(id, name, kind) id,
#include "scene/orifices.def"
#undef KEYHOLE_ORIFICE
};
// every orifice.type, in the table's order
inline constexpr const char* kOrificeNames[] = {
#define KEYHOLE_ORIFICE(id, name, kind) name,
#include "scene/orifices.def"
#undef KEYHOLE_ORIFICE
};
// one id per line of scene/laws.def (the table of controllers)
enum class ControllerType {
#define KEYHOLE_LAW(id, name, law, estimates, caption, colour) id,
#include "scene/laws.def"
#undef KEYHOLE_LAW
};
// every controller.type, in the table's order
inline constexpr const char* kControllerNames[] = {
#define KEYHOLE_LAW(id, name, law, estimates, caption, colour) name,
#include "scene/laws.def"
#undef KEYHOLE_LAW
};
enum class Increment { consecutive, accumulated };
// one id per line of scene/targets.def (the table of target motions)
enum class TargetType {
#define KEYHOLE_TARGET(id, name, kind) id,
#include "scene/targets.def"
#undef KEYHOLE_TARGET
};
// every target.type, in the table's order
inline constexpr const char* kTargetNames[] = {
#define KEYHOLE_TARGET(id, name, kind) name,
#include "scene/targets.def"
#undef KEYHOLE_TARGET
};
// one id per line of scene/sensors.def (the table of sensor kinds)
enum class SensorType {
#define KEYHOLE_SENSOR(id, name, kind) id,
#include "scene/sensors.def"
#undef KEYHOLE_SENSOR
};
// every sensors.<role>.type, in the table's order
inline constexpr const char* kSensorNames[] = {
#define KEYHOLE_SENSOR(id, name, kind) name,
#include "scene/sensors.def"
#undef KEYHOLE_SENSOR
};
const char* to_string(SensorType t);
// How the adaptive law estimates J (see docs/estimators-sensors-targets.md): one id
// per line of scene/estimators.def (the table of estimators)
enum class EstimatorType {
#define KEYHOLE_ESTIMATOR(id, name) id,
#include "scene/estimators.def"
#undef KEYHOLE_ESTIMATOR
};
// every controller.estimator.type, in the table's order
inline constexpr const char* kEstimatorNames[] = {
#define KEYHOLE_ESTIMATOR(id, name) name,
#include "scene/estimators.def"
#undef KEYHOLE_ESTIMATOR
};
// Paper §II-B: free = gravity compensation only, locked = PI at W holding W0,
// adjust = move the tip by delta_T with the trial's controller.
enum class Mode { free, locked, adjust };

const char* to_string(OrificeType t);
const char* to_string(ControllerType t);
const char* to_string(Increment i);
const char* to_string(EstimatorType e);
const char* to_string(Mode m);

enum class WristKind { passive, rigid };
const char* to_string(WristKind w);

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
  // passive: joints 4-6 turn freely (the free wrist); rigid: they are locked at q0,
  // a rigid instrument holder (the paper's opening comparison)
  WristKind wrist = WristKind::passive;
  Vec3 gravity = Vec3(0, 0, -9.81);       // m/s^2, robot frame
  // The drives of joints 1-3 (0: no limit, the default): the most torque each gives
  // (N m), and the speed above which it adds no torque in the direction of motion
  // beyond gravity compensation (rad/s).
  std::array<double, 3> torque_limit{};
  std::array<double, 3> speed_limit{};
  bool limited() const {
    for (int j = 0; j < 3; ++j)
      if (torque_limit[j] > 0.0 || speed_limit[j] > 0.0) return true;
    return false;
  }
};

// The ultrasound probe, rigidly mounted on link 6, its axis through W.
struct InstrumentConfig {
  double length = 0.30;          // m, L = |T - W|
  Vec3 axis = Vec3(0, 0, 1);     // unit, shaft direction W->T in the link-6 frame
  double mass = 0.30;            // kg
  double com_distance = 0.15;    // m, from W along the axis
  Vec3 inertia = Vec3(2.3e-3, 2.3e-3, 1.0e-4);  // kg m^2 about the COM (x, y across, z along)
  double radius = 0.011;         // m, shaft radius (a transrectal probe is ~22 mm across)
};

// The orifice: its type (a line of scene/orifices.def), where it sits, and its kind's
// keys (orifice::kind_of(type).params(): the fulcrum's constraint, the network's
// tissue), their values in the list's slots, at the type's defaults until a scene sets
// them (orifice::default_config), and its one list of maps (the network's sections).
// A tetrahedral mesh a scene names (a kind's tet_mesh key: orifice.fem.mesh), as read
// from its file, in the file's unit: linear tetrahedra, each in a volume's physical
// group; the triangles of every surface physical group (the boundaries a kind holds or
// lets the tool touch). Tags are the file's own; names "" where the file has none.
struct TissueMesh {
  std::vector<Vec3> x;
  std::vector<std::array<std::int32_t, 4>> tets;  // node indices, positive volume
  std::vector<std::int32_t> tet_group;            // the volume group of each tetrahedron
  std::vector<std::array<std::int32_t, 3>> faces;
  std::vector<std::int32_t> face_group;           // the surface group of each triangle
  struct Group {
    int dim, tag;
    std::string name;
  };
  std::vector<Group> groups;  // every physical group, by dimension then tag
};

struct OrificeConfig {
  OrificeType type = OrificeType::jacobian;
  Vec3 point = Vec3::Zero();         // m: fulcrum A, or the channel's entry (robot frame)
  Vec3 axis = Vec3(0, 1, 0);         // channel direction into the body (unit)
  ParamValues values;                // written for another list (or none): the kind's defaults
  std::vector<ParamValues> records;  // one per map of the kind's list-of-maps key
  std::vector<std::vector<double>> lists;  // per list key, in the kind's order (empty: not written)
  // the kind's tet_mesh key: the file (absolute; empty: not written) and what it holds
  // (null until a mesh reader has read it: parse_scene without one)
  std::string mesh_file;
  std::shared_ptr<const TissueMesh> mesh;
};

// The paper's J (eq. 8), the jacobian orifice's default and J_hat0's.
Mat3 paper_jacobian();

// controller.broyden: eq. 12's gain (the broyden estimator's) and eq. 14's gate,
// which every estimator but `fixed` passes its increments through (the key's name is
// the paper's)
struct BroydenConfig {
  double alpha = 0.5;                          // eq. 12 gain, (0, 1]
  double r_eps = 1e-4;                         // m, eq. 14 threshold (every estimator's)
  Increment increment = Increment::consecutive;
};

// The adaptive law's estimator. Every estimator but `fixed` updates only when the
// increment passes broyden.r_eps (eq. 14), with broyden.increment's rule. Its own
// keys are its kind's (control/<kind>.cpp lists them: control::estimator_kind(type));
// their values sit in the list's slots, at the kind's defaults until a scene sets them.
struct EstimatorConfig {
  EstimatorType type = EstimatorType::broyden;
  ParamValues values;
};

struct ControllerConfig {
  ControllerType type = ControllerType::tip;
  double kp = 60.0;    // N/m, proportional gain at W (eq. 3)
  double ki = 20.0;    // N/(m s), integral gain at W
  double kd = 30.0;    // N s/m, damping of the impedance at W (not in eq. 3; see docs/scene-format.md)
  Mat3 J_hat0 = Mat3::Identity();
  // while a drive saturates (robot.torque_limit, speed_limit) the PI stops integrating
  // (clamping); false lets the integral wind up, for comparison
  bool anti_windup = true;
  BroydenConfig broyden;
  EstimatorConfig estimator;
};

// Where a generated trial sits in its campaign: group = the position of its controller
// in campaign.controllers, index = its start and move (the same across groups).
struct CampaignSlot {
  int group = 0;
  int index = 0;
};

// The target's motion about T0 + delta_T (m, robot frame): its type (a line of
// scene/targets.def: static, a path through waypoints, a sine per axis, a material
// point of the tissue) and its kind's keys (target/<kind>.cpp lists them), their
// numbers in the list's slots and their lists (a path's times and points).
const char* to_string(TargetType t);
struct TargetConfig {
  TargetType type = TargetType::static_target;
  ParamValues values;                      // written for another list (or none): the kind's defaults
  std::vector<std::vector<double>> lists;  // per list key, in the kind's order (a point list: 3 numbers a point)
  // the tip law adds the target's velocity brought to W through J_hat, times kd, to
  // the PI's force: the damping then acts on the error of W's velocity, not on W's
  bool feed_forward = false;
};

struct TrialConfig {
  std::string name;
  Vec3 delta_T = Vec3::Zero();  // m, commanded tip displacement
  Mode mode = Mode::adjust;
  ControllerConfig controller;  // the scene's controller with the trial's overrides
  Vec3 start_offset = Vec3::Zero();  // m, W start relative to the scene's W0 (settled there)
  TargetConfig target;          // the scene's target unless the trial gives its own
  SourceLoc loc;                // where the trial is defined (for late errors)
  std::optional<CampaignSlot> campaign;  // set by expand_campaign, else a `trials:` entry
};

// A campaign generates trials from the seed (paper §V): for each controller, the same
// `trials_per_controller` starts (W offsets drawn uniformly in +-start_box) and moves
// of `distance` in a direction drawn uniformly across the insertion axis.
struct CampaignConfig {
  bool enabled = false;
  int trials_per_controller = 20;
  std::vector<ControllerType> controllers{ControllerType::tip, ControllerType::adaptive};
  double distance = 0.02;              // m
  Vec3 start_box = Vec3(0.01, 0.01, 0.01);  // m, half-widths
};

// Settle-until-rest (physical orifices): the stiff hold before t = 0 ends once the tip
// speed and the network's fastest node stay below these for `hold`, or at the cap.
struct SettleConfig {
  double tip_speed = 1e-5;     // m/s
  double network_rate = 1e-5;  // m/s
  double hold = 0.2;           // s
};

// What the controller is told, by role: `sensors.tip` (a tracker on the tip, robot
// frame), `sensors.target` (the target's image), `sensors.encoders` (the joints). A
// role the scene writes names its kind (`type`, a line of scene/sensors.def; the kind's
// file in sensor/ lists its keys) and holds its keys' numbers in the kind's slots. A
// role not written tells the truth, every control step.
struct SensorConfig {
  bool enabled = false;                   // the role is written
  SensorType type = SensorType::sampled;
  ParamValues values;                     // written for another kind (or none): the kind's defaults
};

struct SensorsConfig {
  SensorConfig tip;                       // sampled
  SensorConfig target;                    // sampled
  SensorConfig encoders{false, SensorType::quantized, {}};
  bool any() const { return tip.enabled || target.enabled || encoders.enabled; }
};

struct MetricsConfig {
  double tolerance = 5e-4;            // m
  double force_limit = 5.0;           // N, orifice force above which time is counted
  std::optional<double> divergence;   // m; default max(50 mm, 5 |dT|) per trial
};

// Off-screen snapshots: each trial is captured at `times` and drawn as
// snapshots/<trial>_<time>s.png after the run (the time zero-padded to sort).
struct RenderCamera {
  Vec3 position = Vec3(0.9, -0.6, 0.3);   // m, robot frame
  Vec3 look_at = Vec3(0.25, 0.15, -0.3);  // m
  double fov_deg = 40.0;                  // vertical field of view
};

// render.video: videos/<trial>.mp4 (or .gif) after the run, one frame every
// speed / fps of trial time, drawn from captures like the snapshots.
enum class VideoFormat { mp4, gif };
const char* to_string(VideoFormat f);
inline constexpr std::size_t kMaxVideoFrames = 36000;  // per trial: 20 minutes at 30 fps
struct VideoConfig {
  double fps = 30.0;        // video frames per second, [1, 120]
  double speed = 1.0;       // trial seconds per video second, [0.01, 100]
  int width = 0, height = 0;  // pixels; the parser puts render.width / height for 0
  VideoFormat format = VideoFormat::mp4;
  // the trial times the video spans, [from, to] (to < 0: time.duration); set by
  // `keyhole render --from --to`, not a scene key
  double from = 0.0, to = -1.0;
};
struct RenderConfig {
  bool enabled = false;
  std::vector<double> times;            // s, trial time of each snapshot
  int width = 640, height = 480;        // pixels
  std::optional<RenderCamera> camera;   // default: framing the instrument and orifice
  // meshes (paths relative to the scene file's folder, or absolute); empty = built-in
  std::array<std::string, 6> link_meshes;
  std::string instrument_mesh;
  std::string orifice_mesh;
  std::optional<VideoConfig> video;
};

// `plots: {formats: [png, pdf, svg]}`: every plot in each format, from one script.
inline constexpr std::array<const char*, 3> kPlotFormats{"png", "pdf", "svg"};
struct PlotsConfig {
  std::vector<std::string> formats{"png"};  // distinct, of kPlotFormats, in the scene's order
};

struct Scene;

// One variant of a sweep: the scene with `values` spliced in (each a scene path and
// its value as YAML flow text), validated like the scene itself.
struct SweepVariant {
  std::string dir;  // <index>_<short name>: its folder under variants/
  std::vector<std::pair<std::string, std::string>> values;
  std::shared_ptr<const Scene> scene;
};

// `sweep:` (see docs/sweeps-and-clusters.md): a grid (cartesian product, the first key varying
// slowest) over scene paths, then explicit variants.
struct SweepConfig {
  bool enabled = false;
  std::vector<std::string> paths;  // every swept path, grid ones first
  std::string metric = "median_convergence_time";  // drawn against each swept path
  std::vector<SweepVariant> variants;
  // the scene as written, after overrides, without `sweep:` (block YAML, `name`
  // explicit, mesh paths absolute): the base the variants' values are spliced into,
  // so that scene.resolved.yaml gives each variant the same scene again (every
  // variant's own folder has its scene with every default written out)
  std::string base_yaml;
};
// The metrics a sweep can plot.
inline constexpr std::array<const char*, 4> kSweepMetrics{"median_convergence_time", "converged",
                                                          "median_final_error", "rms_tracking_error"};
inline constexpr std::size_t kMaxSweepVariants = 10000;

struct Scene {
  std::string name;       // `name:` or the file's stem
  std::string file;       // path as given
  std::uint64_t seed = 0;
  double duration = 10.0;  // s
  double dt = 1e-3;        // s, physics and control step
  double log_dt = 0.01;    // s, CSV sample period
  double settle = 0.0;     // s, locked settling before t = 0: its cap (physical orifices)
  SettleConfig settle_rest;  // when a physical orifice's settle may end early
  // s, measure the orifice's J every probe_dt of trial time on a copy of the state
  // (0 = off), each of its six holds lasting probe_hold (also the start probe's)
  double probe_dt = 0.0;
  double probe_hold = 1.0;
  RobotConfig robot;
  InstrumentConfig instrument;
  OrificeConfig orifice;
  ControllerConfig controller;  // scene default
  MetricsConfig metrics;
  SensorsConfig sensors;
  TargetConfig target;  // every trial's, unless it gives its own
  CampaignConfig campaign;
  RenderConfig render;
  PlotsConfig plots;
  // what the renderer cannot draw as simulated (located, `warning:`); the scene
  // still runs
  std::vector<Diagnostic> warnings;
  std::vector<TrialConfig> trials;
  SweepConfig sweep;  // the variants carry their own scenes (without sweep:)
};

// The trial times of a video's frames: from, from + speed / fps, ... up to `to` (or
// time.duration); empty without render.video.
std::vector<double> video_frame_times(const Scene& scene);

// The CSV carries the measured W, T and the true target: with sensors or a moving
// target in any trial.
bool logs_measurements(const Scene& s);

// The documented default of every key (Apollo from Table III, a tip controller, a
// jacobian orifice with the paper's J). The parser starts from this.
Scene default_scene();

// Appends the campaign's generated trials (names <controller>_<index>).
void expand_campaign(Scene& s);

// The file's text, at most kMaxSceneBytes; SceneError when unreadable or larger.
std::string read_scene_file(const std::string& path);

}  // namespace keyhole
