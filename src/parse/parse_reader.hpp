// The scene reader's internals, shared by the files that read each part of a scene
// (parse_values.cpp: typed values and maps; parse_robot.cpp: time, robot, instrument,
// orifice, campaign; parse_control.cpp: controllers, estimators, sensors, targets,
// metrics, outputs, trials; parse_render.cpp: plots and pictures) and parse.cpp
// (overrides, sweeps, the entry point). Not part of the parser's interface: that is
// parse.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "core/text.hpp"
#include "parse/parse.hpp"
#include "parse/tree.hpp"
#include "sensor/sensor.hpp"

namespace keyhole::scene_detail {

using scene::SEntry;
using scene::SNode;
using scene::describe;
using scene::flow;

inline constexpr double kInf = std::numeric_limits<double>::infinity();

std::string join(const std::string& path, const std::string& key);
std::string join(const std::string& path, std::size_t index);
// Shortest text that reads back as the same double ("0.001", "1e+05").
std::string items(std::size_t n);
// A number as YAML writes it (YAML's own .inf/.nan spellings included).
bool parse_number(const std::string& text, double& v);

// Accepted interval of a number; the defaults mean "any finite value".
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;  // lo < v instead of lo <= v
  bool hi_open = false;
};
inline Range closed(double lo, double hi) { return {lo, hi, false, false}; }
inline Range left_open(double lo, double hi) { return {lo, hi, true, false}; }  // lo < v <= hi
inline Range at_least(double lo) { return {lo, kInf, false, false}; }
inline Range any_finite() { return {}; }

// One pass over a scene's tree into a Scene: every problem is collected as a
// Diagnostic at its key and line.
class Reader {
 public:
  Reader(std::vector<Diagnostic>& diags, const MeshCheck* meshes) : diags_(diags), meshes_(meshes) {}

  void error(const SourceLoc& loc, const std::string& path, const std::string& msg);

  // ---- typed values -------------------------------------------------------------

  bool number(const SNode& n, const std::string& path, const Range& r, double& out);

  // A list of exactly `count` items; `what` names the expected value in messages.
  bool list_of(const SNode& n, const std::string& path, std::size_t count,
               const std::string& what);

  bool numbers(const SNode& n, const std::string& path, std::size_t count, const Range& r,
               double* out);

  // A direction given as a vector: its length must lie in [1e-6, 1e6] (scaled by
  // its largest component first, so that no square overflows or underflows). A length
  // past those is a slip of the pen (1e308, 1e-320), not a direction anyone meant.
  bool direction(const SNode& n, const std::string& path, const Vec3& v, Vec3& out);

  bool vec3(const SNode& n, const std::string& path, const Range& r, Vec3& out);

  bool mat3(const SNode& n, const std::string& path, Mat3& out);

  // Index of the name written, or -1 (with an error).
  int choice(const SNode& n, const std::string& path, std::initializer_list<const char*> names);
  int choice(const SNode& n, const std::string& path, std::span<const char* const> names);

  // An identifier-like name; it ends up in file and folder names, hence the charset.
  bool name(const SNode& n, const std::string& path, bool allow_dot, std::string& out);

  // The scene's name when the file gives it: the same rules as `name:`, said so.
  void derived_name(const SNode& root, const std::string& stem, Scene& s);

  bool uint64(const SNode& n, const std::string& path, std::uint64_t& out);

  // ---- maps -----------------------------------------------------------------------

  // n must be a map whose keys are all in `keys`; unknown keys are reported at the key
  // with the valid ones as a hint, and the known ones are still read.
  bool open_map(const SNode& n, const std::string& path, std::initializer_list<const char*> keys);
  bool open_map(const SNode& n, const std::string& path, std::span<const char* const> keys);

  // The one valid key (or value) a typo is close to: the fewest edits (letter case counts half,
  // a swap of neighbours one), at most 2 and under a third of the key; "" when none or
  // a tie.
  static std::string closest_key(const std::string& typed, std::span<const char* const> keys);

  const SNode* require(const SNode& map, const std::string& path, const char* key);

  // ---- sections -------------------------------------------------------------------

  void read(const SNode& root, const std::string& file, Scene& s);

  // The instrument must reach a physical orifice at every trial's start, or the run
  // is meaningless (a fulcrum beyond the tip "diverges" with a J of the wrong sign).
  // Checked on a valid scene only, so the figures are the scene's own.
  void orifice_reach(const SNode& root, const Scene& s);

  void time(const SNode& n, Scene& s);

  void robot(const SNode& n, RobotConfig& r);

  void links(const SNode& n, RobotConfig& r);

  void instrument(const SNode& n, InstrumentConfig& ins);

  // The type, where it sits, and its kind's keys (orifice/<kind>.cpp lists them).
  void orifice(const SNode& n, const std::string& file, OrificeConfig& o);
  // The kind's tet_mesh key in its map `block` (at `path`): the file relative to the
  // scene's, read by the mesh reader (a mesh it cannot use is an error at the key)
  void tet_mesh(const SNode& block, const std::string& path, std::span<const ParamSpec> params,
                const std::string& file, OrificeConfig& o);
  static OrificeType orifice_type(const std::string& name);

  // What each kind checks across its keys and the scene (orifice::Kind::check), on a
  // scene read without errors, reported at the first key path the scene writes.
  void kind_checks(const SNode& root, const Scene& s);
  // The node at a dotted key path (list items by index), or null.
  static const SNode* at_path(const SNode& root, const std::string& dotted);

  // A kind's map of keys (as its list gives them): each key's value into its slots,
  // a list of maps into `records` (each map starting from the record at its index,
  // past the last from the last one, none from the list's defaults); then each key's
  // `at_least`.
  void param_map(const SNode& n, const std::string& path, std::span<const ParamSpec> params, ParamValues& v,
                 std::vector<ParamValues>* records, std::vector<std::vector<double>>* lists = nullptr);
  // One key's value (a list's items into `lists`, at the key's list_index): false
  // (with an error) when it is not valid.
  bool param_value(const SNode& n, const std::string& path, std::span<const ParamSpec> params, std::size_t i,
                   ParamValues& v, std::vector<ParamValues>* records, std::vector<std::vector<double>>* lists = nullptr);
  // param_value without marking the key written
  bool read_param(const SNode& n, const std::string& path, std::span<const ParamSpec> params, std::size_t i,
                  ParamValues& v, std::vector<ParamValues>* records, std::vector<std::vector<double>>* lists);
  // What each target in the scene checks (target::Kind::check), with kind_checks.
  void target_checks(const SNode& root, const Scene& s);
  // each problem at the first of its paths the scene writes
  void report(const SNode& root, const std::vector<KeyProblem>& problems);

  void campaign(const SNode& n, Scene& s);

  // Sets only the keys present, so a trial's map overrides the scene's key by key.
  void controller(const SNode& n, const std::string& path, ControllerConfig& c);

  // A symmetric 3x3 matrix, positive definite (`definite`) or semidefinite.
  bool covariance(const SNode& n, const std::string& path, bool definite, Mat3& out);

  // The adaptive law's estimator; each key belongs to the kinds that list it.
  void estimator(const SNode& n, const std::string& path, ControllerConfig& c);

  // A kind's keys, as its list (core/schema.hpp) gives them, from a map that open_map
  // checked against `known` (every kind's keys): a known key the kind lacks is
  // `not_used`; "type" is the caller's.
  void kind_params(const SNode& n, const std::string& path, std::span<const ParamSpec> params,
                   std::span<const char* const> known, const std::string& not_used, ParamValues& out);

  // A time that must be a whole number of time.dt: refused otherwise, not rounded, so
  // the run does what the scene says.
  bool whole_steps(const SNode& n, const std::string& path, double v, const Scene& s, const char* what);

  // The image's field of view about the tip, in the probe frame.
  // one role's sensor: its type (the role's default kind when not written) and that
  // kind's keys; the rules across keys and roles come with the kinds' checks
  void sensor(const SNode& n, sensor::Role role, const Scene& s, SensorConfig& c);
  void sensors(const SNode& n, Scene& s);

  bool boolean(const SNode& n, const std::string& path, bool& out);

  // Key by key over the target it starts from (the scene's, for a trial).
  void target(const SNode& n, const std::string& path, const Scene& s, TargetConfig& g);

  void metrics(const SNode& n, MetricsConfig& m);

  void output(const SNode* n, Scene& s);

  // J probed during a trial: every probe_dt (rounded to whole steps, as log_dt),
  // six settled holds of probe_hold each on a copy of the state
  void probe(const SNode& n, Scene& s);

  void trials(const SNode& n, Scene& s);

  // ---- plots --------------------------------------------------------------

  void plots(const SNode& n, PlotsConfig& p);

  // ---- render -------------------------------------------------------------

  bool pixels(const SNode& n, const std::string& path, int& out);

  // A mesh path: relative to the scene file's folder, absolute as is.
  bool mesh_path(const SNode& n, const std::string& path, const std::filesystem::path& base,
                 std::string& out);

  // The mesh must load: checked here so a bad path is a scene error at its line.
  void check_mesh(const SourceLoc& loc, const std::string& path, const std::string& file,
                  const std::string& note);

  void render(const SNode& n, const std::string& file, Scene& s);

  void video(const SNode& n, const std::string& path, Scene& s);

  // What the pictures cannot show as simulated: the built-in probe is scaled to the
  // instrument and the built-in bodies sized to the orifice, a scene's own meshes are
  // drawn as given.
  void geometry_warnings(const SNode& n, const SNode* instrument_node, const SNode* orifice_node,
                         Scene& s);

 private:
  std::vector<Diagnostic>& diags_;
  const MeshCheck* meshes_;
  struct NameAt {
    SourceLoc loc;
    std::string path;
  };
  std::map<std::string, NameAt> trial_names_;  // explicit trial name -> its `name:`
  bool settle_written_ = false;
  bool duration_ok_ = true;  // false once a written value failed: skip cross-checks on it
  bool dt_ok_ = true;
};

}  // namespace keyhole::scene_detail
