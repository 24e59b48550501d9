// Scene validation and `--set` overrides. The YAML text becomes a
// source-tracked tree (tree.hpp), overrides are spliced into that tree, and then one
// pass reads it into a Scene that starts from default_scene(). Every problem is
// collected, so a user fixes a scene in one round instead of one error per run.
#include <algorithm>
#include <unordered_map>
#include <charconv>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <Eigen/Eigenvalues>

#include "control/linalg.hpp"
#include "robot/kinematics.hpp"
#include "scene/parse.hpp"
#include "scene/tree.hpp"

namespace keyhole {
namespace {

using scene::SEntry;
using scene::SNode;
using scene::describe;
using scene::flow;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string join(const std::string& path, std::size_t index) {
  return join(path, std::to_string(index));
}

// Shortest text that reads back as the same double ("0.001", "1e+05").
std::string fmt(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string items(std::size_t n) {
  return std::to_string(n) + (n == 1 ? " item" : " items");
}

// A number as YAML writes it. std::from_chars does the real work (no locale, whole
// string); YAML's own .inf/.nan spellings are accepted so that they are reported as
// "must be finite" rather than "not a number".
bool parse_number(const std::string& text, double& v) {
  std::string_view s = text;
  bool neg = false;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    neg = s[0] == '-';
    s.remove_prefix(1);
  }
  if (s == ".inf" || s == ".Inf" || s == ".INF") {
    v = neg ? -kInf : kInf;
    return true;
  }
  if (text == ".nan" || text == ".NaN" || text == ".NAN") {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s.empty() || s[0] == '+' || s[0] == '-') return false;  // "+-1", "--1"
  double x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  v = neg ? -x : x;
  return true;
}

// Accepted interval of a number; the defaults mean "any finite value".
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;  // lo < v instead of lo <= v
  bool hi_open = false;
};
Range closed(double lo, double hi) { return {lo, hi, false, false}; }
Range left_open(double lo, double hi) { return {lo, hi, true, false}; }  // lo < v <= hi
Range at_least(double lo) { return {lo, kInf, false, false}; }
Range any_finite() { return {}; }

class Reader {
 public:
  Reader(std::vector<Diagnostic>& diags, const MeshCheck* meshes) : diags_(diags), meshes_(meshes) {}

  void error(const SourceLoc& loc, const std::string& path, const std::string& msg) {
    diags_.push_back(Diagnostic{loc, path, msg});
  }

  // ---- typed values -------------------------------------------------------------

  bool number(const SNode& n, const std::string& path, const Range& r, double& out) {
    double v = 0;
    if (n.is_scalar() && !n.plain) {
      error(n.loc, path, "expected a number, got the string " + describe(n) + " (quoted or tagged)");
      return false;
    }
    if (!n.is_scalar() || !parse_number(n.text, v)) {
      error(n.loc, path, "expected a number, got " + describe(n));
      return false;
    }
    if (!std::isfinite(v)) {
      error(n.loc, path, "must be finite (got " + n.text + ")");
      return false;
    }
    if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) {
      error(n.loc, path, std::string(r.lo_open ? "must be > " : "must be >= ") + fmt(r.lo) +
                             " (got " + clip(n.text) + ")");
      return false;
    }
    if (r.hi_open ? !(v < r.hi) : !(v <= r.hi)) {
      error(n.loc, path, std::string(r.hi_open ? "must be < " : "must be <= ") + fmt(r.hi) +
                             " (got " + clip(n.text) + ")");
      return false;
    }
    out = v;
    return true;
  }

  // A list of exactly `count` items; `what` names the expected value in messages.
  bool list_of(const SNode& n, const std::string& path, std::size_t count,
               const std::string& what) {
    if (!n.is_sequence()) {
      error(n.loc, path, "expected " + what + ", got " + describe(n));
      return false;
    }
    if (n.items.size() != count) {
      error(n.loc, path, "expected " + what + ", got " + items(n.items.size()));
      return false;
    }
    return true;
  }

  bool numbers(const SNode& n, const std::string& path, std::size_t count, const Range& r,
               double* out) {
    if (!list_of(n, path, count, "a list of " + std::to_string(count) + " numbers")) return false;
    bool ok = true;
    for (std::size_t i = 0; i < count; ++i) ok &= number(n.items[i], join(path, i), r, out[i]);
    return ok;
  }

  // A direction given as a vector: its length must lie in [1e-6, 1e6] (scaled by
  // its largest component first, so that no square overflows or underflows). A length
  // past those is a slip of the pen (1e308, 1e-320), not a direction anyone meant.
  bool direction(const SNode& n, const std::string& path, const Vec3& v, Vec3& out) {
    const double big = v.cwiseAbs().maxCoeff();
    const double norm = big > 0.0 ? big * (v / big).norm() : 0.0;
    if (!(norm >= 1e-6 && norm <= 1e6)) {
      error(n.loc, path, "must be a non-zero direction, of length within [1e-6, 1e6] (got length " + fmt(norm) + ")");
      return false;
    }
    out = v / v.stableNorm();  // as before the range check: the same bits
    return true;
  }

  bool vec3(const SNode& n, const std::string& path, const Range& r, Vec3& out) {
    double v[3];
    if (!numbers(n, path, 3, r, v)) return false;
    out = Vec3(v[0], v[1], v[2]);
    return true;
  }

  bool mat3(const SNode& n, const std::string& path, Mat3& out) {
    const std::string what = "a 3x3 matrix (a list of 3 rows of 3 numbers)";
    if (!n.is_sequence()) {
      error(n.loc, path, "expected " + what + ", got " + describe(n));
      return false;
    }
    if (n.items.size() != 3) {
      error(n.loc, path, "expected " + what + ", got " + std::to_string(n.items.size()) +
                             (n.items.size() == 1 ? " row" : " rows"));
      return false;
    }
    bool ok = true;
    Mat3 m;
    for (std::size_t i = 0; i < 3; ++i) {
      const SNode& row = n.items[i];
      const std::string rpath = join(path, i);
      if (!row.is_sequence() || row.items.size() != 3) {
        error(row.loc, rpath,
              "expected " + what + ", got a row of " +
                  (row.is_sequence() ? items(row.items.size()) : describe(row)));
        ok = false;
        continue;
      }
      for (std::size_t j = 0; j < 3; ++j)
        ok &= number(row.items[j], join(rpath, j), closed(-kMaxJacobianEntry, kMaxJacobianEntry), m(i, j));
    }
    if (ok) out = m;
    return ok;
  }

  // Index of the name written, or -1 (with an error).
  int choice(const SNode& n, const std::string& path, std::initializer_list<const char*> names) {
    return choice(n, path, std::span<const char* const>(names.begin(), names.size()));
  }
  int choice(const SNode& n, const std::string& path, std::span<const char* const> names) {
    std::string list;
    int i = 0;
    for (const char* name : names) {
      if (n.is_scalar() && n.text == name) return i;
      list += (i++ ? ", " : "") + std::string(name);
    }
    const std::string close = n.is_scalar() ? closest_key(n.text, names) : "";
    error(n.loc, path, "expected one of " + list + ", got " + describe(n) +
                           (close.empty() ? "" : ": did you mean '" + close + "'?"));
    return -1;
  }

  // An identifier-like name; it ends up in file and folder names, hence the charset.
  bool name(const SNode& n, const std::string& path, bool allow_dot, std::string& out) {
    if (!n.is_scalar()) {
      error(n.loc, path, "expected a string, got " + describe(n));
      return false;
    }
    const char* pattern = allow_dot ? "[A-Za-z0-9_.-]+" : "[A-Za-z0-9_-]+";
    bool ok = !n.text.empty();
    for (char ch : n.text) {
      const bool alnum = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
      if (!(alnum || ch == '_' || ch == '-' || (allow_dot && ch == '.'))) ok = false;
    }
    if (!ok) {
      error(n.loc, path, std::string("must match ") + pattern + " (got '" + clip(n.text) + "')");
      return false;
    }
    if (n.text == "." || n.text == "..") {  // would name the output folder's parent
      error(n.loc, path, "must not be '.' or '..'");
      return false;
    }
    if (n.text.size() > kMaxNameLength) {
      error(n.loc, path, "must be at most " + std::to_string(kMaxNameLength) + " characters (got " +
                             std::to_string(n.text.size()) + ")");
      return false;
    }
    out = n.text;
    return true;
  }

  // The scene's name when the file gives it: the same rules as `name:`, said so.
  void derived_name(const SNode& root, const std::string& stem, Scene& s) {
    SNode n;
    n.kind = SNode::Kind::scalar;
    n.text = stem;
    n.loc = root.loc;
    std::vector<Diagnostic> why;
    Reader(why, nullptr).name(n, "name", true, s.name);
    for (const Diagnostic& d : why)
      error(root.loc, "name", "the scene's name '" + stem + "', taken from the file name, " +
                                  d.message.substr(0, d.message.find(" (got")) +
                                  ": give the scene a `name:`");
  }

  bool uint64(const SNode& n, const std::string& path, std::uint64_t& out) {
    std::string_view s = n.is_scalar() ? std::string_view(n.text) : std::string_view();
    const bool neg = !s.empty() && s[0] == '-';
    if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.remove_prefix(1);
    const bool digits =
        !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (!n.is_scalar() || !n.plain || !digits) {
      error(n.loc, path, "expected a non-negative integer, got " + describe(n));
      return false;
    }
    if (neg && s.find_first_not_of('0') != std::string_view::npos) {
      error(n.loc, path, "must be >= 0 (got " + n.text + ")");
      return false;
    }
    std::uint64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc()) {
      error(n.loc, path, "must be <= " + std::to_string(std::numeric_limits<std::uint64_t>::max()) +
                             " (got " + clip(n.text) + ")");
      return false;
    }
    out = v;
    return true;
  }

  // ---- maps -----------------------------------------------------------------------

  // n must be a map whose keys are all in `keys`; unknown keys are reported at the key
  // with the valid ones as a hint, and the known ones are still read.
  bool open_map(const SNode& n, const std::string& path, std::initializer_list<const char*> keys) {
    if (!n.is_map()) {
      error(n.loc, path, "expected a map, got " + describe(n));
      return false;
    }
    for (const SEntry& e : n.entries) {
      bool known = false;
      for (const char* k : keys) known = known || e.key == k;
      if (known) continue;
      std::string hint;
      for (const char* k : keys) hint += (hint.empty() ? "" : ", ") + std::string(k);
      // past the first thousand errors nobody reads a guess: spare a hostile file's cost
      const std::string close = diags_.size() < 1000 ? closest_key(e.key, std::span<const char* const>(keys.begin(), keys.size())) : "";
      error(e.key_loc, join(path, e.key),
            "unknown key '" + clip(e.key) + "'" + (close.empty() ? "" : ": did you mean '" + close + "'?") +
                " (valid keys: " + hint + ")");
    }
    return true;
  }

  // The one valid key (or value) a typo is close to: the fewest edits (letter case counts half,
  // a swap of neighbours one), at most 2 and under a third of the key; "" when none or
  // a tie.
  static std::string closest_key(const std::string& typed, std::span<const char* const> keys) {
    const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
    const auto distance = [&](const std::string& a, const std::string& b) {
      // optimal string alignment, in half edits
      std::vector<std::vector<int>> d(a.size() + 1, std::vector<int>(b.size() + 1, 0));
      for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = static_cast<int>(2 * i);
      for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = static_cast<int>(2 * j);
      for (std::size_t i = 1; i <= a.size(); ++i)
        for (std::size_t j = 1; j <= b.size(); ++j) {
          const int sub = a[i - 1] == b[j - 1] ? 0 : lower(a[i - 1]) == lower(b[j - 1]) ? 1 : 2;
          int v = std::min({d[i - 1][j] + 2, d[i][j - 1] + 2, d[i - 1][j - 1] + sub});
          if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) v = std::min(v, d[i - 2][j - 2] + 2);
          d[i][j] = v;
        }
      return d[a.size()][b.size()];
    };
    if (typed.size() > 64) return "";  // no key is that long; spare the table
    std::string best;
    int best_d = 1 << 30;
    bool tie = false;
    for (const char* k : keys) {
      const int dist = distance(typed, k);
      if (dist < best_d) {
        best_d = dist;
        best = k;
        tie = false;
      } else if (dist == best_d) {
        tie = true;
      }
    }
    const int limit = std::min(4, static_cast<int>(2 * best.size()) / 3);  // half edits
    if (tie || best_d > limit) return "";
    return best;
  }

  const SNode* require(const SNode& map, const std::string& path, const char* key) {
    const SNode* n = map.find(key);
    if (!n) error(map.loc, join(path, key), std::string("missing required key '") + key + "'");
    return n;
  }

  // ---- sections -------------------------------------------------------------------

  void read(const SNode& root, const std::string& file, Scene& s) {
    s.file = file;
    const std::string stem = std::filesystem::path(file).stem().string();
    if (!stem.empty()) s.name = stem;
    s.trials.clear();
    // the path ends up in summary.json, which must be UTF-8
    if (!valid_utf8(file))
      error(SourceLoc{file, 0, 0}, "", "the scene's path is not valid UTF-8: rename the file");

    if (!open_map(root, "", {"name", "seed", "time", "robot", "instrument", "orifice",
                             "controller", "metrics", "output", "trials", "campaign", "render",
                             "sensors", "target", "sweep", "plots"}))
      return;
    if (const SNode* n = root.find("name")) name(*n, "name", true, s.name);
    else if (!stem.empty()) derived_name(root, stem, s);
    if (const SNode* n = root.find("seed")) uint64(*n, "seed", s.seed);
    if (const SNode* n = require(root, "", "time")) {
      time(*n, s);
    } else {
      duration_ok_ = dt_ok_ = false;
    }
    if (const SNode* n = root.find("robot")) robot(*n, s.robot);
    if (const SNode* n = root.find("instrument")) instrument(*n, s.instrument);
    if (const SNode* n = root.find("orifice")) orifice(*n, s.orifice);
    // physical orifices settle the probe in the tissue before t = 0 unless told
    if (!settle_written_ && s.orifice.type != OrificeType::jacobian) s.settle = 5.0;
    network_stability(root, s);
    if (const SNode* n = root.find("controller")) controller(*n, "controller", s.controller);
    if (const SNode* n = root.find("metrics")) metrics(*n, s.metrics);
    if (const SNode* n = root.find("sensors")) sensors(*n, s);
    if (const SNode* n = root.find("target")) target(*n, "target", s, s.target);
    output(root.find("output"), s);
    if (const SNode* n = root.find("render")) render(*n, file, s);
    if (const SNode* n = root.find("plots")) plots(*n, s.plots);
    // Last: each trial starts from the scene's controller as written above.
    const SNode* camp = root.find("campaign");
    if (camp) campaign(*camp, s);
    if (const SNode* n = root.find("trials")) trials(*n, s);
    else if (!camp)
      error(root.loc, "trials",
            "missing required key 'trials' (a list of trials), or a 'campaign' that generates them");
    if (camp && s.campaign.enabled) {
      const std::size_t explicit_trials = s.trials.size();
      expand_campaign(s);
      // a generated name must not take an explicit trial's outputs
      for (std::size_t i = explicit_trials; i < s.trials.size(); ++i) {
        const auto it = trial_names_.find(s.trials[i].name);
        if (it != trial_names_.end())
          error(it->second.loc, it->second.path,
                "trial name '" + it->first + "' is also a name the campaign generates");
      }
    }
    if (diags_.empty()) orifice_reach(root, s);
  }

  // The instrument must reach a physical orifice at every trial's start, or the run
  // is meaningless (a fulcrum beyond the tip "diverges" with a J of the wrong sign).
  // Checked on a valid scene only, so the figures are the scene's own.
  void orifice_reach(const SNode& root, const Scene& s) {
    const OrificeConfig& o = s.orifice;
    if (o.type == OrificeType::jacobian) return;
    const SNode* orif = root.find("orifice");
    const SNode* at = orif && orif->is_map() ? (orif->find("point") ? orif->find("point") : orif->find("type")) : nullptr;
    const SourceLoc loc = at ? at->loc : orif ? orif->loc : root.loc;
    const robot::KinematicModel m = robot::make_kinematic_model(s.robot, s.instrument);
    const robot::Frames fr = robot::forward(m, robot::Joints(s.robot.q0.data()));
    const Vec3 w0 = fr.wrist();
    const double length = s.instrument.length;
    // figures for a reader: 4 significant digits
    const auto f = [](double v) {
      char b[32];
      std::snprintf(b, sizeof b, "%.4g", std::abs(v) < 1e-12 ? 0.0 : v);
      return std::string(b);
    };
    const auto point = [&](const Vec3& v) { return "(" + f(v.x()) + ", " + f(v.y()) + ", " + f(v.z()) + ")"; };
    if (o.type == OrificeType::fulcrum) {
      for (const TrialConfig& t : s.trials) {
        const Vec3 w = w0 + t.start_offset;
        const double d = (o.point - w).norm();
        if (d < length) continue;
        error(loc, "orifice.point",
              "the instrument cannot reach the fulcrum: A = " + point(o.point) + " is " + f(d) +
                  " m from W at trial '" + t.name + "''s start, W = " + point(w) +
                  ", not less than instrument.length = " + f(length));
        return;  // one trial says it; the others would repeat it
      }
      return;
    }
    // a channel: the tip at the start pose must be inside it
    const Vec3 t0 = robot::tip(m, fr);
    const double depth = (t0 - o.point).dot(o.axis);
    if (depth > 0.0) return;
    error(loc, "orifice.point",
          "the tip at the start pose, T0 = " + point(t0) + ", is not past the channel entry " + point(o.point) +
              " (it is " + f(-depth) + " m before it along orifice.axis): the instrument does not enter the " +
              to_string(o.type) + " channel");
  }

  void time(const SNode& n, Scene& s) {
    if (!open_map(n, "time", {"duration", "dt", "settle"})) {
      duration_ok_ = dt_ok_ = false;
      return;
    }
    const SNode* dur = require(n, "time", "duration");
    duration_ok_ = dur && number(*dur, "time.duration", left_open(0, 1e5), s.duration);
    const SNode* dt = n.find("dt");
    if (dt) dt_ok_ = number(*dt, "time.dt", closed(1e-5, 0.05), s.dt);
    dt_node_ = dt;
    if (const SNode* st = n.find("settle")) {
      settle_written_ = true;
      if (st->is_map()) {
        // {max, tip_speed, network_rate, hold}: settle until rest, capped at max
        if (open_map(*st, "time.settle", {"max", "tip_speed", "network_rate", "hold"})) {
          if (const SNode* v = st->find("max")) number(*v, "time.settle.max", closed(0, 600), s.settle);
          else s.settle = 5.0;
          if (const SNode* v = st->find("tip_speed"))
            number(*v, "time.settle.tip_speed", left_open(0, 1), s.settle_rest.tip_speed);
          if (const SNode* v = st->find("network_rate"))
            number(*v, "time.settle.network_rate", left_open(0, 1), s.settle_rest.network_rate);
          if (const SNode* v = st->find("hold")) number(*v, "time.settle.hold", closed(0, 60), s.settle_rest.hold);
        }
      } else {
        number(*st, "time.settle", closed(0, 600), s.settle);
      }
    }
    if (duration_ok_ && dt_ok_ && s.duration < s.dt) {  // not even one step
      error(dur->loc, "time.duration",
            "must be >= time.dt = " + fmt(s.dt) + " (got " + dur->text + ")");
      duration_ok_ = false;
    }
    // Bounds the step count (and so run time and memory) whatever the two values are.
    if (duration_ok_ && dt_ok_ && s.duration / s.dt > 1e8) {
      const SNode& at = dt ? *dt : *dur;
      error(at.loc, dt ? "time.dt" : "time.duration",
            "duration/dt must be <= 1e8 steps (got " + fmt(s.duration / s.dt) + ")");
    }
  }

  void robot(const SNode& n, RobotConfig& r) {
    if (!open_map(n, "robot", {"q0", "joint_damping", "q_min", "q_max", "gravity_compensation",
                               "gravity", "links", "wrist", "torque_limit", "speed_limit"}))
      return;
    if (const SNode* w = n.find("wrist")) {
      const int k = choice(*w, "robot.wrist", {"passive", "rigid"});
      if (k >= 0) r.wrist = static_cast<WristKind>(k);
    }
    const SNode* q0 = n.find("q0");
    const SNode* qmin = n.find("q_min");
    const SNode* qmax = n.find("q_max");
    bool q0_ok = true, qmin_ok = true, qmax_ok = true;
    if (q0) q0_ok = numbers(*q0, "robot.q0", 6, any_finite(), r.q0.data());
    if (qmin) qmin_ok = numbers(*qmin, "robot.q_min", 6, any_finite(), r.q_min.data());
    if (qmax) qmax_ok = numbers(*qmax, "robot.q_max", 6, any_finite(), r.q_max.data());
    if (const SNode* d = n.find("joint_damping"))
      numbers(*d, "robot.joint_damping", 6, at_least(0), r.joint_damping.data());
    if (const SNode* g = n.find("gravity_compensation"))
      number(*g, "robot.gravity_compensation", closed(0, 2), r.gravity_compensation);
    if (const SNode* g = n.find("gravity")) {
      Vec3 v;
      if (vec3(*g, "robot.gravity", any_finite(), v)) {
        if (v.norm() > 100)
          error(g->loc, "robot.gravity", "must have |g| <= 100 (got |g| = " + fmt(v.norm()) + ")");
        else
          r.gravity = v;
      }
    }
    if (const SNode* l = n.find("links")) links(*l, r);
    if (const SNode* v = n.find("torque_limit"))
      numbers(*v, "robot.torque_limit", 3, closed(0, 1e6), r.torque_limit.data());
    if (const SNode* v = n.find("speed_limit"))
      numbers(*v, "robot.speed_limit", 3, closed(0, 1e3), r.speed_limit.data());

    // Limits and start pose together; blame what the user wrote, not a default.
    if (!(qmin_ok && qmax_ok) || !(q0 || qmin || qmax)) return;
    for (std::size_t i = 0; i < 6; ++i) {
      const std::string j = std::to_string(i + 1);
      if (!(r.q_min[i] < r.q_max[i])) {
        if (!qmin && !qmax) continue;  // both defaults: not the user's doing
        const bool at_max = qmax != nullptr;
        const SNode& at = at_max ? qmax->items[i] : qmin->items[i];
        error(at.loc, join(at_max ? "robot.q_max" : "robot.q_min", i),
              "q_min must be < q_max for joint " + j + " (q_min = " + fmt(r.q_min[i]) +
                  ", q_max = " + fmt(r.q_max[i]) + ")");
        continue;
      }
      if (!q0_ok || (r.q0[i] >= r.q_min[i] && r.q0[i] <= r.q_max[i])) continue;
      if (q0) {
        error(q0->items[i].loc, join("robot.q0", i),
              "must be within [q_min, q_max] = [" + fmt(r.q_min[i]) + ", " + fmt(r.q_max[i]) +
                  "] (got " + q0->items[i].text + ")");
      } else {
        const bool low = r.q0[i] < r.q_min[i];
        const SNode* lim = low ? qmin : qmax;
        if (!lim) continue;  // the default limit excludes the default q0
        error(lim->items[i].loc, join(lim == qmin ? "robot.q_min" : "robot.q_max", i),
              "excludes the default q0 of joint " + j + " (" + fmt(r.q0[i]) + ")");
      }
    }
  }

  void links(const SNode& n, RobotConfig& r) {
    if (!list_of(n, "robot.links", 6, "a list of 6 link maps")) return;
    for (std::size_t i = 0; i < 6; ++i) {
      const SNode& l = n.items[i];
      const std::string path = join("robot.links", i);
      if (!open_map(l, path, {"mass", "com", "inertia"})) continue;
      LinkParams& p = r.links[i];
      if (const SNode* m = l.find("mass")) number(*m, join(path, "mass"), left_open(0, 1000), p.mass);
      if (const SNode* c = l.find("com")) {
        Vec3 v;
        if (vec3(*c, join(path, "com"), any_finite(), v)) {
          if (v.norm() > 5)
            error(c->loc, join(path, "com"), "must have |com| <= 5 (got " + fmt(v.norm()) + ")");
          else
            p.com = v;
        }
      }
      if (const SNode* in = l.find("inertia")) vec3(*in, join(path, "inertia"), left_open(0, 1000), p.inertia);
    }
  }

  void instrument(const SNode& n, InstrumentConfig& ins) {
    if (!open_map(n, "instrument", {"length", "axis", "mass", "com_distance", "inertia", "radius"})) return;
    if (const SNode* r = n.find("radius")) number(*r, "instrument.radius", left_open(0, 0.1), ins.radius);
    const SNode* len = n.find("length");
    const SNode* cd = n.find("com_distance");
    bool len_ok = true, cd_ok = true;
    if (len) len_ok = number(*len, "instrument.length", closed(0.01, 2), ins.length);
    if (cd) cd_ok = number(*cd, "instrument.com_distance", at_least(0), ins.com_distance);
    if (const SNode* a = n.find("axis")) {
      Vec3 v;
      if (vec3(*a, "instrument.axis", any_finite(), v)) direction(*a, "instrument.axis", v, ins.axis);
    }
    if (const SNode* m = n.find("mass")) number(*m, "instrument.mass", closed(0, 100), ins.mass);
    if (const SNode* in = n.find("inertia")) vec3(*in, "instrument.inertia", closed(0, 100), ins.inertia);
    if (len_ok && cd_ok && ins.com_distance > ins.length) {
      if (cd)
        error(cd->loc, "instrument.com_distance",
              "must be <= instrument.length = " + fmt(ins.length) + " (got " + cd->text + ")");
      else if (len)
        error(len->loc, "instrument.length",
              "must be >= the default com_distance " + fmt(ins.com_distance) + " (got " +
                  len->text + ")");
    }
  }

  void orifice(const SNode& n, OrificeConfig& o) {
    if (!open_map(n, "orifice", {"type", "jacobian", "point", "axis", "fulcrum", "network"})) return;
    bool type_ok = true;
    if (const SNode* t = n.find("type")) {
      const int k = choice(*t, "orifice.type", {"jacobian", "fulcrum", "foam", "rectal"});
      type_ok = k >= 0;
      // each type starts from its own documented defaults; the keys below refine them
      if (type_ok) o = default_orifice(static_cast<OrificeType>(k));
    }
    if (const SNode* j = n.find("jacobian")) {
      if (type_ok && o.type != OrificeType::jacobian)  // a J means nothing to other types
        error(j->loc, "orifice.jacobian", "only allowed with orifice type 'jacobian'");
      else
        mat3(*j, "orifice.jacobian", o.jacobian);
    }
    if (const SNode* p = n.find("point")) {
      Vec3 v;
      if (vec3(*p, "orifice.point", any_finite(), v)) {
        if (v.norm() > 5) error(p->loc, "orifice.point", "must have |point| <= 5 (got " + fmt(v.norm()) + ")");
        else o.point = v;
      }
    }
    if (const SNode* a = n.find("axis")) {
      Vec3 v;
      if (vec3(*a, "orifice.axis", any_finite(), v)) direction(*a, "orifice.axis", v, o.axis);
    }
    if (const SNode* f = n.find("fulcrum")) {
      if (type_ok && o.type != OrificeType::fulcrum) {
        error(f->loc, "orifice.fulcrum", "only allowed with orifice type 'fulcrum'");
      } else if (open_map(*f, "orifice.fulcrum", {"stiffness", "damping", "axial_damping"})) {
        if (const SNode* v = f->find("stiffness")) number(*v, "orifice.fulcrum.stiffness", left_open(0, 1e6), o.fulcrum.stiffness);
        if (const SNode* v = f->find("damping")) number(*v, "orifice.fulcrum.damping", closed(0, 1e4), o.fulcrum.damping);
        if (const SNode* v = f->find("axial_damping")) number(*v, "orifice.fulcrum.axial_damping", closed(0, 1e4), o.fulcrum.axial_damping);
      }
    }
    if (const SNode* nw = n.find("network")) {
      if (type_ok && o.type != OrificeType::foam && o.type != OrificeType::rectal)
        error(nw->loc, "orifice.network", "only allowed with orifice types 'foam' and 'rectal'");
      else
        network(*nw, o.network);
    }
  }

  void network(const SNode& n, NetworkConfig& c) {
    const std::string path = "orifice.network";
    if (!open_map(n, path, {"spacing", "spokes", "outer_radius", "relaxation_time", "contact_stiffness",
                            "lateral_damping", "friction", "static_friction", "friction_stiffness",
                            "axial_damping", "plateau_strain", "plateau_ratio", "long_term_ratio",
                            "creep_time", "sections"}))
      return;
    if (const SNode* v = n.find("long_term_ratio")) {
      double r = 0;
      if (number(*v, join(path, "long_term_ratio"), left_open(0, 1e9), r)) {
        if (r > 1.0)
          error(v->loc, join(path, "long_term_ratio"),
                "the long-term modulus E_inf may not exceed the instantaneous E0: E_inf / E0 must be <= 1 (got " +
                    v->text + ")");
        else
          c.long_term_ratio = r;
      }
    }
    if (const SNode* v = n.find("creep_time")) number(*v, join(path, "creep_time"), left_open(0, 1e4), c.creep_time);
    if (const SNode* v = n.find("friction_stiffness")) {
      fric_k_node_ = v;
      number(*v, join(path, "friction_stiffness"), closed(0, 1e6), c.friction_stiffness);
    }
    if (const SNode* v = n.find("plateau_strain")) number(*v, join(path, "plateau_strain"), closed(0, 0.9), c.plateau_strain);
    if (const SNode* v = n.find("plateau_ratio")) number(*v, join(path, "plateau_ratio"), left_open(0, 1), c.plateau_ratio);
    if (const SNode* v = n.find("spacing")) number(*v, join(path, "spacing"), closed(5e-4, 0.1), c.spacing);
    if (const SNode* v = n.find("spokes")) {
      double k = 0;
      if (number(*v, join(path, "spokes"), closed(3, 64), k)) {
        if (k != std::floor(k)) error(v->loc, join(path, "spokes"), "must be an integer (got " + v->text + ")");
        else c.spokes = static_cast<int>(k);
      }
    }
    if (const SNode* v = n.find("outer_radius")) number(*v, join(path, "outer_radius"), left_open(0, 1), c.outer_radius);
    if (const SNode* v = n.find("relaxation_time")) {
      relax_node_ = v;
      number(*v, join(path, "relaxation_time"), left_open(0, 10), c.relaxation_time);
    }
    if (const SNode* v = n.find("contact_stiffness")) number(*v, join(path, "contact_stiffness"), left_open(0, 1e6), c.contact_stiffness);
    if (const SNode* v = n.find("lateral_damping")) number(*v, join(path, "lateral_damping"), closed(0, 1e4), c.lateral_damping);
    const SNode* mu_k = n.find("friction");
    const SNode* mu_s = n.find("static_friction");
    bool mu_ok = true;
    if (mu_k) mu_ok = number(*mu_k, join(path, "friction"), closed(0, 5), c.friction);
    if (mu_s) mu_ok = number(*mu_s, join(path, "static_friction"), closed(0, 5), c.static_friction) && mu_ok;
    // only mu_k written: static as kinetic unless the default's stiction is above it
    if (mu_k && !mu_s && mu_ok) c.static_friction = std::max(c.static_friction, c.friction);
    if (mu_ok && c.static_friction < c.friction) {
      const SNode& at = mu_s ? *mu_s : *mu_k;
      error(at.loc, join(path, mu_s ? "static_friction" : "friction"),
            "static friction mu_s = " + fmt(c.static_friction) + " must be >= kinetic friction mu_k = " +
                fmt(c.friction));
    }
    if (const SNode* v = n.find("axial_damping")) number(*v, join(path, "axial_damping"), closed(0, 1e4), c.axial_damping);
    if (const SNode* ss = n.find("sections")) {
      const std::string sp = join(path, "sections");
      if (!ss->is_sequence() || ss->items.empty()) {
        error(ss->loc, sp, "expected a non-empty list of section maps, got " + describe(*ss));
        return;
      }
      std::vector<NetworkSection> out;
      for (std::size_t i = 0; i < ss->items.size(); ++i) {
        const SNode& m = ss->items[i];
        const std::string ip = join(sp, i);
        NetworkSection sec = i < c.sections.size() ? c.sections[i] : (c.sections.empty() ? NetworkSection{} : c.sections.back());
        if (open_map(m, ip, {"length", "wall_radius", "modulus", "wall_modulus", "wall_thickness",
                             "anchor_modulus"})) {
          if (const SNode* v = m.find("wall_modulus")) number(*v, join(ip, "wall_modulus"), left_open(0, 1e9), sec.wall_modulus);
          if (const SNode* v = m.find("wall_thickness")) number(*v, join(ip, "wall_thickness"), left_open(0, 0.05), sec.wall_thickness);
          if (const SNode* v = m.find("length")) number(*v, join(ip, "length"), left_open(0, 1), sec.length);
          if (const SNode* v = m.find("wall_radius")) number(*v, join(ip, "wall_radius"), left_open(0, 0.5), sec.wall_radius);
          if (const SNode* v = m.find("modulus")) number(*v, join(ip, "modulus"), left_open(0, 1e9), sec.modulus);
          if (const SNode* v = m.find("anchor_modulus")) {
            double a[3];
            if (numbers(*v, join(ip, "anchor_modulus"), 3, left_open(0, 1e9), a)) {
              sec.anchor_lateral = a[0];
              sec.anchor_anterior = a[1];
              sec.anchor_posterior = a[2];
            }
          }
          if (!(sec.wall_radius < c.outer_radius))
            error(m.loc, join(ip, "wall_radius"), "must be < orifice.network.outer_radius = " + fmt(c.outer_radius));
        }
        out.push_back(sec);
      }
      c.sections = out;
    }
  }

  // The network itself is integrated implicitly, but its friction springs pull the
  // instrument explicitly (Bullet's step): with every wall node stuck the shaft is a
  // mass on n_wall k_t, and symplectic Euler is stable while dt sqrt(n_wall k_t / m) < 2
  // (docs/orifices.md). Reported where the user can fix it.
  void network_stability(const SNode& root, const Scene& s) {
    if (s.orifice.type != OrificeType::foam && s.orifice.type != OrificeType::rectal) return;
    const NetworkConfig& n = s.orifice.network;
    if (!dt_ok_ || n.sections.empty() || n.static_friction <= 0.0) return;
    double total = 0.0;
    for (const auto& sec : n.sections) total += sec.length;
    const double rings = std::max(2.0, std::round(total / n.spacing) + 1.0);
    const double k = rings * n.spokes * n.friction_stiffness;
    const double limit = 2.0 * std::sqrt(s.instrument.mass / k);
    if (s.dt < limit) return;
    const std::string msg = "the friction springs are unstable at this step: time.dt = " + fmt(s.dt) +
                            " must be < 2 sqrt(instrument.mass / (wall nodes x friction_stiffness)) = " +
                            fmt(limit) + " s";
    if (fric_k_node_) error(fric_k_node_->loc, "orifice.network.friction_stiffness", msg);
    else if (dt_node_) error(dt_node_->loc, "time.dt", msg);
    else error(root.loc, "time.dt", msg);
  }

  void campaign(const SNode& n, Scene& s) {
    const std::string path = "campaign";
    CampaignConfig& c = s.campaign;
    if (!open_map(n, path, {"trials_per_controller", "controllers", "distance", "start_box"})) return;
    c.enabled = true;
    if (const SNode* v = n.find("trials_per_controller")) {
      double k = 0;
      if (number(*v, join(path, "trials_per_controller"), closed(1, 10000), k)) {
        if (k != std::floor(k)) error(v->loc, join(path, "trials_per_controller"), "must be an integer (got " + v->text + ")");
        else c.trials_per_controller = static_cast<int>(k);
      }
    }
    if (const SNode* v = n.find("controllers")) {
      if (!v->is_sequence() || v->items.empty()) {
        error(v->loc, join(path, "controllers"), "expected a non-empty list of controller types, got " + describe(*v));
      } else {
        c.controllers.clear();
        for (std::size_t i = 0; i < v->items.size(); ++i) {
          const int k = choice(v->items[i], join(join(path, "controllers"), i), kControllerNames);
          if (k < 0) continue;
          const auto t = static_cast<ControllerType>(k);
          if (t == ControllerType::external) {
            error(v->items[i].loc, join(join(path, "controllers"), i),
                  "a campaign runs the built-in laws; an external controller is driven from Python "
                  "(keyhole.run_trial), one trial at a time");
            continue;
          }
          if (std::find(c.controllers.begin(), c.controllers.end(), t) != c.controllers.end())
            error(v->items[i].loc, join(join(path, "controllers"), i), "listed twice");
          else
            c.controllers.push_back(t);
        }
      }
    }
    if (const SNode* v = n.find("distance")) number(*v, join(path, "distance"), left_open(0, 0.2), c.distance);
    if (const SNode* v = n.find("start_box")) vec3(*v, join(path, "start_box"), closed(0, 0.1), c.start_box);
  }

  // Sets only the keys present, so a trial's map overrides the scene's key by key.
  void controller(const SNode& n, const std::string& path, ControllerConfig& c) {
    if (!open_map(n, path, {"type", "kp", "ki", "kd", "J_hat0", "broyden", "estimator", "anti_windup"})) return;
    if (const SNode* v = n.find("anti_windup")) boolean(*v, join(path, "anti_windup"), c.anti_windup);
    if (const SNode* t = n.find("type")) {
      const int k = choice(*t, join(path, "type"), kControllerNames);
      if (k >= 0) c.type = static_cast<ControllerType>(k);
    }
    if (const SNode* v = n.find("kp")) number(*v, join(path, "kp"), closed(0, 1e5), c.kp);
    if (const SNode* v = n.find("ki")) number(*v, join(path, "ki"), closed(0, 1e5), c.ki);
    if (const SNode* v = n.find("kd")) number(*v, join(path, "kd"), closed(0, 1e5), c.kd);
    if (const SNode* j = n.find("J_hat0")) {
      const std::string jpath = join(path, "J_hat0");
      Mat3 m;
      if (mat3(*j, jpath, m)) {
        // Checked where written: that is the matrix every trial using it inverts. The
        // ratio is invariant to scaling a row; scaled first, huge rows cannot overflow.
        Mat3 scaled = m;
        for (int i = 0; i < 3; ++i) {
          const double big = scaled.row(i).cwiseAbs().maxCoeff();
          if (big > 0) scaled.row(i) /= big;
        }
        const double ratio = control::hadamard_ratio(scaled);
        if (!(ratio >= control::kSingularRatio))
          error(j->loc, jpath,
                "J_hat0 is singular (or nearly): the controller must invert it (Hadamard ratio " +
                    fmt(ratio) + " < " + fmt(control::kSingularRatio) + ")");
        else
          c.J_hat0 = m;
      }
    }
    if (const SNode* b = n.find("broyden")) {
      const std::string bpath = join(path, "broyden");
      if (open_map(*b, bpath, {"alpha", "r_eps", "increment"})) {
        if (const SNode* v = b->find("alpha"))
          number(*v, join(bpath, "alpha"), left_open(0, 1), c.broyden.alpha);
        if (const SNode* v = b->find("r_eps"))
          number(*v, join(bpath, "r_eps"), closed(0, 0.1), c.broyden.r_eps);
        if (const SNode* v = b->find("increment")) {
          const int k = choice(*v, join(bpath, "increment"), {"consecutive", "accumulated"});
          if (k >= 0) c.broyden.increment = static_cast<Increment>(k);
        }
      }
    }
    if (const SNode* e = n.find("estimator")) estimator(*e, join(path, "estimator"), c);
  }

  // A symmetric 3x3 matrix, positive definite (`definite`) or semidefinite.
  bool covariance(const SNode& n, const std::string& path, bool definite, Mat3& out) {
    Mat3 m;
    if (!mat3(n, path, m)) return false;
    if (!(m - m.transpose()).isZero(1e-12 * std::max(1.0, m.cwiseAbs().maxCoeff()))) {
      error(n.loc, path, "must be symmetric");
      return false;
    }
    const Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(m, Eigen::EigenvaluesOnly).eigenvalues();
    const double tol = 1e-12 * std::max(1.0, m.cwiseAbs().maxCoeff());
    if (definite ? !(ev.minCoeff() > 0.0) : !(ev.minCoeff() >= -tol)) {
      error(n.loc, path, std::string("must be positive ") + (definite ? "definite" : "semidefinite") +
                             " (smallest eigenvalue " + fmt(ev.minCoeff()) + ")");
      return false;
    }
    out = m;
    return true;
  }

  // The adaptive law's estimator; each key belongs to the types that read it.
  void estimator(const SNode& n, const std::string& path, ControllerConfig& c) {
    if (!open_map(n, path, {"type", "lambda", "p0", "sigma0", "Q", "R"})) return;
    if (c.type == ControllerType::wrist) {
      error(n.loc, path, "the wrist law is open loop at the tip and estimates nothing: give the estimator to type: adaptive");
      return;
    }
    EstimatorConfig& e = c.estimator;
    if (const SNode* t = n.find("type")) {
      const int k = choice(*t, join(path, "type"), {"fixed", "broyden", "rls", "kalman", "dynamic_broyden"});
      if (k >= 0) e.type = static_cast<EstimatorType>(k);
    }
    const auto only = [&](const char* key, std::initializer_list<EstimatorType> types) -> const SNode* {
      const SNode* v = n.find(key);
      if (!v) return nullptr;
      for (EstimatorType t : types)
        if (t == e.type) return v;
      error(v->loc, join(path, key), std::string("not used by the ") + to_string(e.type) + " estimator");
      return nullptr;
    };
    using E = EstimatorType;
    if (const SNode* v = only("lambda", {E::rls, E::dynamic_broyden}))
      number(*v, join(path, "lambda"), left_open(0, 1), e.lambda);
    if (const SNode* v = only("p0", {E::rls, E::dynamic_broyden}))
      number(*v, join(path, "p0"), left_open(0, 1e20), e.p0);
    if (const SNode* v = only("sigma0", {E::kalman})) number(*v, join(path, "sigma0"), left_open(0, 1e3), e.sigma0);
    if (const SNode* v = only("Q", {E::kalman})) covariance(*v, join(path, "Q"), false, e.Q);
    if (const SNode* v = only("R", {E::kalman})) covariance(*v, join(path, "R"), true, e.R);
  }

  // A time that must be a whole number of time.dt: refused otherwise, not rounded, so
  // the run does what the scene says.
  bool whole_steps(const SNode& n, const std::string& path, double v, const Scene& s, const char* what) {
    if (!dt_ok_) return true;
    const double steps = v / s.dt;
    if (std::abs(steps - std::round(steps)) > 1e-9 * std::max(1.0, steps)) {
      error(n.loc, path, std::string(what) + " must be a whole number of time.dt = " + fmt(s.dt) +
                             " (got " + clip(n.text) + ", " + fmt(steps) + " steps)");
      return false;
    }
    return true;
  }

  // The image's field of view about the tip, in the probe frame.
  void fov(const SNode& n, const std::string& path, const Scene& s, FovConfig& f) {
    if (!open_map(n, path, {"shape", "half_size", "axis", "half_angle_rad", "range"})) return;
    f = FovConfig{};
    f.axis = s.instrument.axis.normalized();
    if (const SNode* t = require(n, path, "shape")) {
      const int k = choice(*t, join(path, "shape"), {"box", "cone"});
      if (k >= 0) f.shape = k == 0 ? FovShape::box : FovShape::cone;
    }
    const auto only = [&](const char* key, FovShape shape) -> const SNode* {
      const SNode* v = n.find(key);
      if (v && f.shape != FovShape::none && f.shape != shape) {
        error(v->loc, join(path, key), std::string("only a ") + (shape == FovShape::box ? "box" : "cone") +
                                           " field of view has '" + key + "'");
        return nullptr;
      }
      return v;
    };
    const auto needs = [&](const char* key, FovShape shape) {
      if (f.shape == shape && !n.find(key))
        error(n.loc, join(path, key), std::string("missing required key '") + key + "' (a " +
                                          (shape == FovShape::box ? "box" : "cone") + " field of view)");
    };
    if (const SNode* v = only("half_size", FovShape::box)) {
      Vec3 h;
      if (vec3(*v, join(path, "half_size"), closed(0, 1), h)) {
        if (!(h.minCoeff() > 0.0)) error(v->loc, join(path, "half_size"), "every half-width must be > 0");
        else f.half_size = h;
      }
    }
    if (const SNode* v = only("axis", FovShape::cone)) {
      Vec3 a;
      if (vec3(*v, join(path, "axis"), closed(-1e3, 1e3), a)) {
        if (!(a.norm() > 1e-9)) error(v->loc, join(path, "axis"), "must not be the zero vector");
        else f.axis = a.normalized();
      }
    }
    if (const SNode* v = only("half_angle_rad", FovShape::cone))
      number(*v, join(path, "half_angle_rad"), left_open(0, 1.5707963267948966), f.half_angle_rad);
    if (const SNode* v = only("range", FovShape::cone)) number(*v, join(path, "range"), left_open(0, 1), f.range);
    needs("half_size", FovShape::box);
    needs("half_angle_rad", FovShape::cone);
    needs("range", FovShape::cone);
  }

  void sensor(const SNode& n, const std::string& path, const Scene& s, SensorConfig& c) {
    const bool image = path == "sensors.target";
    if (!open_map(n, path, {"rate_hz", "latency_s", "noise_sd", "dropout", "frame", "fov"})) return;
    c.enabled = true;
    for (const char* key : {"frame", "fov"})
      if (const SNode* v = n.find(key); v && !image)
        error(v->loc, join(path, key), std::string("only the target's image (sensors.target) has '") + key + "'");
    if (const SNode* v = image ? n.find("frame") : nullptr) {
      const int k = choice(*v, join(path, "frame"), {"robot", "probe"});
      if (k >= 0) c.frame = k == 0 ? SensorFrame::robot : SensorFrame::probe;
    }
    if (const SNode* v = image ? n.find("fov") : nullptr) {
      if (c.frame != SensorFrame::probe)
        error(v->loc, join(path, "fov"), "a field of view needs frame: probe (it is about the tip, in the probe's frame)");
      else
        fov(*v, join(path, "fov"), s, c.fov);
    }
    if (const SNode* v = n.find("rate_hz")) {
      double r = 0;
      const std::string rp = join(path, "rate_hz");
      if (number(*v, rp, left_open(0, 1e6), r)) {
        if (dt_ok_ && r * s.dt > 1.0 + 1e-12)
          error(v->loc, rp, "must be <= the control rate 1 / time.dt = " + fmt(1.0 / s.dt) + " Hz (got " + v->text + ")");
        else if (whole_steps(*v, rp, 1.0 / r, s, "the sample period 1 / rate_hz"))
          c.rate_hz = r;
      }
    }
    if (const SNode* v = n.find("latency_s")) {
      double l = 0;
      const std::string lp = join(path, "latency_s");
      if (number(*v, lp, closed(0, 5), l) && whole_steps(*v, lp, l, s, "the latency")) c.latency_s = l;
    }
    if (const SNode* v = n.find("noise_sd")) number(*v, join(path, "noise_sd"), closed(0, 0.1), c.noise_sd);
    if (const SNode* v = n.find("dropout")) number(*v, join(path, "dropout"), {0, 1, false, true}, c.dropout);
  }

  void sensors(const SNode& n, Scene& s) {
    if (!open_map(n, "sensors", {"tip", "target", "encoders"})) return;
    if (const SNode* t = n.find("tip")) sensor(*t, "sensors.tip", s, s.sensors.tip);
    if (const SNode* t = n.find("target")) sensor(*t, "sensors.target", s, s.sensors.target);
    // in the probe's frame the controller knows only the image error, not T
    if (const SNode* t = n.find("tip"); t && s.sensors.target.frame == SensorFrame::probe)
      error(t->loc, "sensors.tip", "with sensors.target.frame: probe the controller sees only the image error (target - T), not T: no tip sensor");
    if (const SNode* e = n.find("encoders")) {
      if (open_map(*e, "sensors.encoders", {"resolution_rad"}))
        if (const SNode* v = e->find("resolution_rad"))
          number(*v, "sensors.encoders.resolution_rad", left_open(0, 0.1), s.sensors.encoder_resolution);
    }
  }

  bool boolean(const SNode& n, const std::string& path, bool& out) {
    if (n.is_scalar() && n.plain && (n.text == "true" || n.text == "false")) {
      out = n.text == "true";
      return true;
    }
    error(n.loc, path, "expected true or false, got " + describe(n));
    return false;
  }

  // Key by key over the target it starts from (the scene's, for a trial).
  void target(const SNode& n, const std::string& path, const Scene& s, TargetConfig& g) {
    if (!open_map(n, path, {"type", "times", "points", "interpolation", "amplitude", "frequency_hz",
                            "phase_rad", "feed_forward", "point", "nodes"}))
      return;
    if (const SNode* t = n.find("type")) {
      const int k = choice(*t, join(path, "type"), {"static", "path", "sine", "tissue"});
      if (k >= 0) g.type = static_cast<TargetType>(k);
      if (g.type == TargetType::tissue && s.orifice.type != OrificeType::foam && s.orifice.type != OrificeType::rectal)
        error(t->loc, join(path, "type"), std::string("a tissue target is a point of the spring network: orifice.type ") +
                                              to_string(s.orifice.type) + " has none (foam or rectal have one)");
    }
    const auto only = [&](const char* key, TargetType type) -> const SNode* {
      const SNode* v = n.find(key);
      if (v && g.type != type) {
        error(v->loc, join(path, key), std::string("only a ") + to_string(type) + " target has '" + key + "'");
        return nullptr;
      }
      return v;
    };
    if (const SNode* v = n.find("feed_forward")) {
      if (boolean(*v, join(path, "feed_forward"), g.feed_forward) && g.feed_forward &&
          s.sensors.target.frame == SensorFrame::probe)
        error(v->loc, join(path, "feed_forward"), "the target's velocity is not seen with sensors.target.frame: probe (the image gives target - T only)");
    }
    if (const SNode* v = only("amplitude", TargetType::sine)) vec3(*v, join(path, "amplitude"), closed(-0.05, 0.05), g.amplitude);
    if (const SNode* v = only("phase_rad", TargetType::sine)) number(*v, join(path, "phase_rad"), closed(-100, 100), g.phase_rad);
    if (const SNode* v = only("frequency_hz", TargetType::sine)) {
      const double nyquist = dt_ok_ ? 0.5 / s.dt : kInf;
      number(*v, join(path, "frequency_hz"), {0, nyquist, true, true}, g.frequency_hz);
    } else if (g.type == TargetType::sine && !(g.frequency_hz > 0.0)) {
      error(n.loc, join(path, "frequency_hz"), "missing required key 'frequency_hz' (a sine target)");
    }
    if (const SNode* v = only("point", TargetType::tissue)) vec3(*v, join(path, "point"), closed(-0.1, 0.1), g.point);
    if (const SNode* v = only("nodes", TargetType::tissue)) {
      double k = 0;
      const std::string np = join(path, "nodes");
      if (number(*v, np, closed(1, 16), k)) {
        if (k != std::floor(k)) error(v->loc, np, "must be an integer (got " + v->text + ")");
        else g.nodes = static_cast<int>(k);
      }
    }
    if (const SNode* v = only("interpolation", TargetType::path)) {
      const int k = choice(*v, join(path, "interpolation"), {"linear", "cubic"});
      if (k >= 0) g.cubic = k == 1;
    }
    const SNode* times = only("times", TargetType::path);
    const SNode* points = only("points", TargetType::path);
    if (times) {
      const std::string tp = join(path, "times");
      if (!times->is_sequence() || times->items.empty() || times->items.size() > 10000) {
        error(times->loc, tp, "expected a list of 1 to 10000 times (s), got " + describe(*times));
      } else {
        g.times.clear();
        for (std::size_t i = 0; i < times->items.size(); ++i) {
          double v = 0;
          if (!number(times->items[i], join(tp, i), closed(0, 1e6), v)) continue;
          if (!g.times.empty() && !(v > g.times.back()))
            error(times->items[i].loc, join(tp, i), "times must increase (got " + times->items[i].text + " after " + fmt(g.times.back()) + ")");
          g.times.push_back(v);
        }
      }
    }
    if (points) {
      const std::string pp = join(path, "points");
      if (!points->is_sequence() || points->items.empty() || points->items.size() > 10000) {
        error(points->loc, pp, "expected a list of 1 to 10000 points [x, y, z] (m), got " + describe(*points));
      } else {
        g.points.clear();
        for (std::size_t i = 0; i < points->items.size(); ++i) {
          Vec3 p;
          if (vec3(points->items[i], join(pp, i), closed(-0.2, 0.2), p)) g.points.push_back(p);
        }
      }
    }
    if (g.type == TargetType::path) {
      if (g.times.empty() || g.points.empty())
        error(n.loc, path, "a path target needs 'times' and 'points'");
      else if (g.times.size() != g.points.size() && (!times || !points || (g.times.size() == times->items.size() && g.points.size() == points->items.size())))
        error((points ? points : &n)->loc, join(path, "points"),
              "expected one point per time: " + items(g.times.size()) + " in times, " + items(g.points.size()) + " in points");
    }
  }

  void metrics(const SNode& n, MetricsConfig& m) {
    if (!open_map(n, "metrics", {"tolerance", "divergence", "force_limit"})) return;
    if (const SNode* f = n.find("force_limit")) number(*f, "metrics.force_limit", left_open(0, 1e4), m.force_limit);
    bool tol_ok = true;
    if (const SNode* t = n.find("tolerance"))
      tol_ok = number(*t, "metrics.tolerance", left_open(0, 1), m.tolerance);
    if (const SNode* d = n.find("divergence")) {
      double v = 0;
      if (number(*d, "metrics.divergence", left_open(0, 100), v)) {
        if (tol_ok && !(v > m.tolerance))
          error(d->loc, "metrics.divergence",
                "must be > metrics.tolerance = " + fmt(m.tolerance) + " (got " + d->text + ")");
        else
          m.divergence = v;
      }
    }
  }

  void output(const SNode* n, Scene& s) {
    const SNode* log = nullptr;
    if (n && open_map(*n, "output", {"log_dt", "probe_dt", "probe_hold"})) {
      log = n->find("log_dt");
      probe(*n, s);
    }
    if (!log) {
      // Unwritten: keep the default period but fit it to this run's step and length,
      // so a short or coarse scene needs no output section.
      if (duration_ok_ && dt_ok_) s.log_dt = std::clamp(s.log_dt, s.dt, std::max(s.dt, s.duration));
      return;
    }
    double v = 0;
    if (!number(*log, "output.log_dt", {0, kInf, true, false}, v)) return;
    if (dt_ok_ && v < s.dt) {
      error(log->loc, "output.log_dt", "must be >= time.dt = " + fmt(s.dt) + " (got " + log->text + ")");
    } else if (duration_ok_ && v > s.duration) {
      error(log->loc, "output.log_dt",
            "must be <= time.duration = " + fmt(s.duration) + " (got " + log->text + ")");
    } else {
      s.log_dt = v;
    }
  }

  // J probed during a trial: every probe_dt (rounded to whole steps, as log_dt),
  // six settled holds of probe_hold each on a copy of the state
  void probe(const SNode& n, Scene& s) {
    if (const SNode* v = n.find("probe_dt")) {
      double x = 0;
      if (number(*v, "output.probe_dt", {0, kInf, true, false}, x)) {
        if (dt_ok_ && x < s.dt)
          error(v->loc, "output.probe_dt", "must be >= time.dt = " + fmt(s.dt) + " (got " + v->text + ")");
        else if (duration_ok_ && x > s.duration)
          error(v->loc, "output.probe_dt",
                "must be <= time.duration = " + fmt(s.duration) + " (got " + v->text + ")");
        else
          s.probe_dt = x;
      }
    }
    if (const SNode* v = n.find("probe_hold")) {
      double x = 0;
      if (number(*v, "output.probe_hold", closed(0.01, 10), x)) {
        if (dt_ok_ && x < 10 * s.dt)
          error(v->loc, "output.probe_hold",
                "must be >= 10 time.dt = " + fmt(10 * s.dt) + " to settle (got " + v->text + ")");
        else
          s.probe_hold = x;
      }
    }
  }

  void trials(const SNode& n, Scene& s) {
    if (!n.is_sequence()) {
      error(n.loc, "trials", "expected a list of trial maps, got " + describe(n));
      return;
    }
    if (n.items.empty()) {
      error(n.loc, "trials", "must list at least one trial");
      return;
    }
    std::map<std::string, int> first_line;  // trial name -> line of its first use
    for (std::size_t i = 0; i < n.items.size(); ++i) {
      const SNode& t = n.items[i];
      const std::string path = join("trials", i);
      if (!open_map(t, path, {"name", "delta_T", "mode", "controller", "start_offset", "target"})) continue;
      TrialConfig trial;
      trial.loc = t.loc;
      trial.controller = s.controller;
      trial.target = s.target;
      if (const SNode* g = t.find("target")) target(*g, join(path, "target"), s, trial.target);
      if (const SNode* nm = require(t, path, "name")) {
        if (name(*nm, join(path, "name"), false, trial.name)) {
          const auto [it, fresh] = first_line.emplace(trial.name, nm->loc.line);
          if (!fresh)
            error(nm->loc, join(path, "name"),
                  "duplicate trial name '" + trial.name + "' (first at line " +
                      std::to_string(it->second) + ")");
          else
            trial_names_.emplace(trial.name, NameAt{nm->loc, join(path, "name")});
        }
      }
      if (const SNode* d = require(t, path, "delta_T")) {
        Vec3 v;
        if (vec3(*d, join(path, "delta_T"), any_finite(), v)) {
          if (v.norm() > 0.2)
            error(d->loc, join(path, "delta_T"),
                  "must have |delta_T| <= 0.2 (got " + fmt(v.norm()) + ")");
          else
            trial.delta_T = v;
        }
      }
      if (const SNode* o = t.find("start_offset")) vec3(*o, join(path, "start_offset"), closed(-0.1, 0.1), trial.start_offset);
      if (const SNode* m = t.find("mode")) {
        const int k = choice(*m, join(path, "mode"), {"free", "locked", "adjust"});
        if (k >= 0) trial.mode = static_cast<Mode>(k);
      }
      if (const SNode* c = t.find("controller")) controller(*c, join(path, "controller"), trial.controller);
      s.trials.push_back(std::move(trial));
    }
  }

  // ---- plots --------------------------------------------------------------

  void plots(const SNode& n, PlotsConfig& p) {
    const std::string path = "plots";
    if (!open_map(n, path, {"formats"})) return;
    const SNode* f = require(n, path, "formats");
    if (!f) return;
    const std::string fp = join(path, "formats");
    if (!f->is_sequence() || f->items.empty()) {
      error(f->loc, fp, "expected a non-empty list of formats (png, pdf, svg), got " + describe(*f));
      return;
    }
    std::vector<std::string> out;
    for (std::size_t i = 0; i < f->items.size(); ++i) {
      const SNode& it = f->items[i];
      const bool known = it.is_scalar() && std::any_of(kPlotFormats.begin(), kPlotFormats.end(),
                                                       [&](const char* k) { return it.text == k; });
      if (!known) {
        error(it.loc, join(fp, i), "expected png, pdf or svg, got " + describe(it));
      } else if (std::find(out.begin(), out.end(), it.text) != out.end()) {
        error(it.loc, join(fp, i), "'" + clip(it.text) + "' is already in the list");
      } else {
        out.push_back(it.text);
      }
    }
    if (out.size() == f->items.size()) p.formats = out;
  }

  // ---- render -------------------------------------------------------------

  bool pixels(const SNode& n, const std::string& path, int& out) {
    double v = 0;
    if (!number(n, path, closed(16, 4096), v)) return false;
    if (v != std::floor(v)) {
      error(n.loc, path, "must be an integer (got " + n.text + ")");
      return false;
    }
    out = static_cast<int>(v);
    return true;
  }

  // A mesh path: relative to the scene file's folder, absolute as is.
  bool mesh_path(const SNode& n, const std::string& path, const std::filesystem::path& base,
                 std::string& out) {
    if (!n.is_scalar() || n.text.empty()) {
      error(n.loc, path, "expected a mesh file path, got " + describe(n));
      return false;
    }
    const std::filesystem::path p(n.text);
    out = (p.is_absolute() ? p : base / p).lexically_normal().string();
    return true;
  }

  // The mesh must load: checked here so a bad path is a scene error at its line.
  void check_mesh(const SourceLoc& loc, const std::string& path, const std::string& file,
                  const std::string& note) {
    if (!meshes_) return;
    try {
      meshes_->load(file);
    } catch (const std::exception& e) {
      std::string why = e.what();
      const std::string prefix = "mesh '" + file + "': ";  // load_mesh names the path
      if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
      error(loc, path, "cannot load mesh '" + file + "': " + why + note);
    }
  }

  void render(const SNode& n, const std::string& file, Scene& s) {
    const std::string path = "render";
    RenderConfig& r = s.render;
    if (!open_map(n, path, {"times", "width", "height", "camera", "meshes", "video"})) return;
    r.enabled = true;
    const SNode* t = n.find("times");
    if (!t && !n.find("video"))
      error(n.loc, join(path, "times"), "missing required key 'times' (or 'video')");
    if (t) {
      const std::string tp = join(path, "times");
      if (!t->is_sequence() || t->items.empty()) {
        error(t->loc, tp, "expected a non-empty list of times (s), got " + describe(*t));
      } else {
        r.times.clear();
        std::map<std::string, std::size_t> names;  // snapshot name -> index
        const double hi = duration_ok_ ? s.duration : kInf;
        for (std::size_t i = 0; i < t->items.size(); ++i) {
          const SNode& it = t->items[i];
          double v = 0;
          if (!number(it, join(tp, i), closed(0, hi), v)) continue;
          char buf[32];
          std::snprintf(buf, sizeof buf, "%.2f", v);
          const auto [at, fresh] = names.emplace(buf, i);
          if (!fresh) {
            error(it.loc, join(tp, i),
                  "gives the same snapshot name (" + std::string(buf) + " s) as " +
                      join(tp, at->second) + "; times must differ by at least 0.01 s");
            continue;
          }
          r.times.push_back(v);
        }
      }
    }
    if (const SNode* v = n.find("width")) pixels(*v, join(path, "width"), r.width);
    if (const SNode* v = n.find("height")) pixels(*v, join(path, "height"), r.height);
    if (const SNode* v = n.find("video")) video(*v, join(path, "video"), s);
    if (const SNode* c = n.find("camera")) {
      const std::string cp = join(path, "camera");
      if (open_map(*c, cp, {"position", "look_at", "fov"})) {
        RenderCamera cam;
        bool ok = true;
        const SNode* pos = require(*c, cp, "position");
        const SNode* at = require(*c, cp, "look_at");
        ok &= pos && vec3(*pos, join(cp, "position"), closed(-100, 100), cam.position);
        ok &= at && vec3(*at, join(cp, "look_at"), closed(-100, 100), cam.look_at);
        if (const SNode* f = c->find("fov")) ok &= number(*f, join(cp, "fov"), closed(1, 150), cam.fov_deg);
        if (ok && (cam.position - cam.look_at).norm() < 1e-6) {
          error(at->loc, join(cp, "look_at"), "must differ from render.camera.position");
          ok = false;
        }
        if (ok) r.camera = cam;
      }
    }

    // meshes: the scene's (checked where written), the built-in ones for the rest
    const std::filesystem::path base = std::filesystem::path(file).parent_path();
    std::array<const SNode*, 6> link_nodes{};
    const SNode* instrument_node = nullptr;
    const SNode* orifice_node = nullptr;
    const std::string mp = join(path, "meshes");
    if (const SNode* m = n.find("meshes")) {
      if (open_map(*m, mp, {"links", "instrument", "orifice"})) {
        if (const SNode* l = m->find("links")) {
          const std::string lp = join(mp, "links");
          if (list_of(*l, lp, 6, "a list of 6 mesh paths (links 1..6)")) {
            for (std::size_t i = 0; i < 6; ++i)
              if (mesh_path(l->items[i], join(lp, i), base, r.link_meshes[i])) link_nodes[i] = &l->items[i];
          }
        }
        if (const SNode* v = m->find("instrument"))
          if (mesh_path(*v, join(mp, "instrument"), base, r.instrument_mesh)) instrument_node = v;
        if (const SNode* v = m->find("orifice"))
          if (mesh_path(*v, join(mp, "orifice"), base, r.orifice_mesh)) orifice_node = v;
      }
    }
    const std::string builtin = " (a built-in mesh: is KEYHOLE_ASSET_DIR right?)";
    for (std::size_t i = 0; i < 6; ++i) {
      const std::string lp = join(join(mp, "links"), i);
      if (link_nodes[i]) {
        check_mesh(link_nodes[i]->loc, lp, r.link_meshes[i], "");
      } else if (r.link_meshes[i].empty()) {
        if (!meshes_) continue;
        r.link_meshes[i] = meshes_->builtin_link(static_cast<int>(i) + 1);
        check_mesh(n.loc, lp, r.link_meshes[i], builtin);
      }
    }
    if (instrument_node) {
      check_mesh(instrument_node->loc, join(mp, "instrument"), r.instrument_mesh, "");
    } else if (meshes_) {
      r.instrument_mesh = meshes_->builtin_instrument();
      check_mesh(n.loc, join(mp, "instrument"), r.instrument_mesh, builtin);
    }
    if (orifice_node) {
      check_mesh(orifice_node->loc, join(mp, "orifice"), r.orifice_mesh, "");
    } else if (meshes_) {
      r.orifice_mesh = meshes_->builtin_orifice(s.orifice.type);
      if (!r.orifice_mesh.empty()) check_mesh(n.loc, join(mp, "orifice"), r.orifice_mesh, builtin);
    }
    geometry_warnings(n, instrument_node, orifice_node, s);
  }

  void video(const SNode& n, const std::string& path, Scene& s) {
    if (!open_map(n, path, {"fps", "speed", "width", "height", "format"})) return;
    VideoConfig v;
    bool ok = true;
    if (const SNode* f = n.find("fps")) ok &= number(*f, join(path, "fps"), closed(1, 120), v.fps);
    if (const SNode* f = n.find("speed")) ok &= number(*f, join(path, "speed"), closed(0.01, 100), v.speed);
    const SNode* w = n.find("width");
    const SNode* h = n.find("height");
    v.width = s.render.width;
    v.height = s.render.height;
    if (w) ok &= pixels(*w, join(path, "width"), v.width);
    if (h) ok &= pixels(*h, join(path, "height"), v.height);
    if (const SNode* f = n.find("format")) {
      const int k = choice(*f, join(path, "format"), {"mp4", "gif"});
      if (k >= 0) v.format = static_cast<VideoFormat>(k);
      ok &= k >= 0;
    }
    // H.264 in yuv420p, the format every player reads, halves the colour planes
    if (ok && v.format == VideoFormat::mp4) {
      for (const auto& [node, key, val] : {std::tuple{w, "width", v.width}, std::tuple{h, "height", v.height}}) {
        if (val % 2 == 0) continue;
        error(node ? node->loc : n.loc, join(path, key),
              "must be even for mp4 (got " + std::to_string(val) + (node ? "" : ", from render." + std::string(key)) + ")");
        ok = false;
      }
    }
    if (ok && duration_ok_) {
      const double frames = std::floor(s.duration * v.fps / v.speed + 1e-9) + 1;
      if (frames > double(kMaxVideoFrames)) {
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "the video would have %.0f frames per trial (time.duration x fps / speed), above "
                      "%zu: lower fps or raise speed",
                      frames, kMaxVideoFrames);
        error(n.loc, path, buf);
        ok = false;
      }
    }
    if (ok) s.render.video = v;
  }

  // What the pictures cannot show as simulated: the built-in probe is scaled to the
  // instrument and the built-in bodies sized to the orifice, a scene's own meshes are
  // drawn as given.
  void geometry_warnings(const SNode& n, const SNode* instrument_node, const SNode* orifice_node,
                         Scene& s) {
    auto warn = [&](const SourceLoc& loc, const std::string& path, const std::string& msg) {
      s.warnings.push_back(Diagnostic{loc, path, msg, true});
    };
    char buf[256];
    const auto normal = [](const std::string& p) { return std::filesystem::path(p).lexically_normal(); };
    if (instrument_node && meshes_ &&
        normal(s.render.instrument_mesh) != normal(meshes_->builtin_instrument())) {
      Eigen::AlignedBox3d b;
      try {
        b = meshes_->bounds(s.render.instrument_mesh);
      } catch (const std::exception&) {
        // check_mesh has reported it
      }
      if (!b.isEmpty() && std::abs(b.max().z() - s.instrument.length) > 1e-3) {
        std::snprintf(buf, sizeof buf,
                      "drawn as given, not scaled: the mesh ends at z = %.4g m along the shaft, the "
                      "tip is at instrument.length = %.4g m (the built-in probe is scaled to it)",
                      b.max().z(), s.instrument.length);
        warn(instrument_node->loc, "render.meshes.instrument", buf);
      }
    }
    if (orifice_node && !(meshes_ && normal(s.render.orifice_mesh) ==
                                          normal(meshes_->builtin_orifice(s.orifice.type)))) {
      const OrificeType t = s.orifice.type;
      if (t == OrificeType::jacobian || t == OrificeType::fulcrum)
        warn(orifice_node->loc, "render.meshes.orifice",
             std::string("a ") + to_string(t) + " orifice has no body to draw: this mesh is not drawn");
      else
        warn(orifice_node->loc, "render.meshes.orifice",
             "drawn as given on the channel (its +y along orifice.axis), not sized to "
             "orifice.network (the built-in body is)");
    }
    if (s.orifice.type == OrificeType::jacobian)
      warn(n.loc, "render",
           "with a jacobian orifice the tip T is the plant's (T0 + J (W - W0)), not the drawn "
           "probe's end: the red tip marker leaves the probe once W moves");
  }

 private:
  std::vector<Diagnostic>& diags_;
  const MeshCheck* meshes_;
  struct NameAt {
    SourceLoc loc;
    std::string path;
  };
  std::map<std::string, NameAt> trial_names_;  // explicit trial name -> its `name:`
  const SNode* dt_node_ = nullptr;
  const SNode* relax_node_ = nullptr;
  const SNode* fric_k_node_ = nullptr;
  bool settle_written_ = false;
  bool duration_ok_ = true;  // false once a written value failed: skip cross-checks on it
  bool dt_ok_ = true;
};

// ---- overrides ------------------------------------------------------------------

// Splices one `PATH=VALUE` into the tree. Missing map keys are created (then
// validated like any key); indexes must exist. Errors point at the override itself.
bool splice(SNode& root, const std::vector<std::string>& parts, SNode value, const SourceLoc& at,
            const std::string& path, std::vector<Diagnostic>& diags);

void apply_override(SNode& root, const std::string& ov, std::vector<Diagnostic>& diags) {
  // Long overrides are refused before anything copies them (each node made from one
  // carries its text as the file of its location).
  if (ov.size() > kMaxOverrideBytes) {
    const std::string head = escape(ov.substr(0, 40));
    diags.push_back({SourceLoc{"--set " + head + "...", 1, 1}, "",
                     "override longer than " + std::to_string(kMaxOverrideBytes) + " bytes"});
    return;
  }
  const std::string label = "--set " + ov;
  const SourceLoc at{label, 1, 1};
  const std::size_t eq = ov.find('=');
  if (eq == std::string::npos) {
    diags.push_back({at, "", "expected PATH=VALUE, got '" + clip(ov) + "' (no '=')"});
    return;
  }
  const std::string path = ov.substr(0, eq);
  if (path.empty()) {
    diags.push_back({at, "", "expected PATH=VALUE, got an empty PATH"});
    return;
  }
  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const std::size_t dot = path.find('.', start);
    parts.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const std::string& p : parts) {
    if (p.empty()) {
      diags.push_back({at, path, "empty key in the override path"});
      return;
    }
  }
  if (parts.size() > kMaxOverrideDepth) {
    diags.push_back({at, path.substr(0, 60) + "...", "override path deeper than " +
                                                          std::to_string(kMaxOverrideDepth) + " keys"});
    return;
  }

  std::vector<Diagnostic> value_diags;
  SNode value = scene::parse_tree(ov.substr(eq + 1), label, value_diags, path);
  if (!value_diags.empty()) {
    for (Diagnostic& d : value_diags) {
      if (d.path.empty()) d.path = path;
      diags.push_back(std::move(d));
    }
    return;
  }

  splice(root, parts, std::move(value), at, path, diags);
}

// Puts `value` at `parts` in the tree: missing map keys are created, list indexes must
// exist. Errors are located at `at`; false when the path does not fit the tree.
bool splice(SNode& root, const std::vector<std::string>& parts, SNode value, const SourceLoc& at,
            const std::string& path, std::vector<Diagnostic>& diags) {
  SNode* node = &root;
  std::string walked;
  for (const std::string& key : parts) {
    // An empty `key:` in the scene (or a node just created) can take new keys.
    if (node->is_null()) node->kind = SNode::Kind::map;
    if (node->is_map()) {
      SNode* next = node->find(key);
      if (!next) {
        SNode fresh;
        fresh.loc = at;
        node->entries.push_back(SEntry{key, at, std::move(fresh)});
        next = &node->entries.back().value;
      }
      node = next;
    } else if (node->is_sequence()) {
      std::size_t index = 0;
      const auto r = std::from_chars(key.data(), key.data() + key.size(), index);
      const std::string where = walked.empty() ? "the scene" : "'" + walked + "'";
      if (r.ec != std::errc() || r.ptr != key.data() + key.size()) {
        diags.push_back({at, path, where + " is a list: expected an index, got '" + clip(key) + "'"});
        return false;
      }
      if (index >= node->items.size()) {
        diags.push_back({at, path, "index " + clip(key) + " is out of range: " + where + " has " +
                                       items(node->items.size())});
        return false;
      }
      node = &node->items[index];
    } else {
      diags.push_back({at, path, "cannot set '" + clip(key) + "' inside '" + walked +
                                     "': it is a scalar (" + describe(*node) + ")"});
      return false;
    }
    walked = join(walked, key);
  }
  *node = std::move(value);
  return true;
}

// ---- sweeps ---------------------------------------------------------------------

// "<index>_<key>-<value>_..." from the last key of each path, in file-name characters
std::string variant_dir(std::size_t index, std::size_t count, const std::vector<std::pair<std::string, std::string>>& values) {
  std::string d = std::to_string(index);
  const std::size_t width = std::to_string(count > 0 ? count - 1 : 0).size();
  d.insert(0, width - std::min(width, d.size()), '0');
  std::string name;
  for (const auto& [path, value] : values) {
    const std::string key = path.substr(path.rfind('.') == std::string::npos ? 0 : path.rfind('.') + 1);
    std::string v;
    for (char c : value) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-';
      if (ok) v += c;
      else if (!v.empty() && v.back() != '_' && (c == ',' || c == ' ')) v += '_';
    }
    name += (name.empty() ? "" : "_") + key + "-" + v;
  }
  if (name.size() > 80) name.resize(80);
  return d + "_" + name;
}

// A tree as block YAML, the scalars in flow form (see flow).
void block(const SNode& n, int depth, std::string& out) {
  const std::string pad(static_cast<std::size_t>(2 * depth), ' ');
  if (n.is_map() && !n.entries.empty()) {
    for (const SEntry& e : n.entries) {
      out += pad + e.key + ":";
      if ((e.value.is_map() && !e.value.entries.empty()) || (e.value.is_sequence() && !e.value.items.empty())) {
        out += "\n";
        block(e.value, depth + 1, out);
      } else {
        out += " " + flow(e.value) + "\n";
      }
    }
  } else if (n.is_sequence() && !n.items.empty()) {
    for (const SNode& it : n.items) {
      if (it.is_map() || it.is_sequence()) out += pad + "- " + flow(it) + "\n";
      else out += pad + "- " + flow(it) + "\n";
    }
  } else {
    out += pad + flow(n) + "\n";
  }
}

// The base of a sweep as YAML: the tree with `name` explicit and the render meshes'
// paths absolute (they are relative to the scene file's folder).
std::string base_yaml(SNode root, const Scene& base, const std::string& file) {
  if (!root.find("name")) {
    SNode n;
    n.kind = SNode::Kind::scalar;
    n.text = base.name;
    n.plain = false;
    root.entries.insert(root.entries.begin(), SEntry{"name", root.loc, n});
  }
  const std::filesystem::path dir = std::filesystem::path(file).parent_path();
  const auto absolute = [&](SNode& p) {
    if (!p.is_scalar() || p.text.empty()) return;
    const std::filesystem::path f(p.text);
    p.text = std::filesystem::absolute(f.is_absolute() ? f : dir / f).lexically_normal().string();
    p.plain = false;
  };
  if (SNode* r = root.find("render"))
    if (SNode* m = r->find("meshes")) {
      if (SNode* l = m->find("links"))
        for (SNode& it : l->items) absolute(it);
      if (SNode* i = m->find("instrument")) absolute(*i);
      if (SNode* o = m->find("orifice")) absolute(*o);
    }
  std::string out;
  block(root, 0, out);
  return out;
}

struct SweepPoint {
  std::vector<std::string> path;  // dotted
  std::vector<const SNode*> value;
  std::vector<SourceLoc> at;      // where each value was written
};

// Reads `sweep:` into the variants' (path, value) lists; errors at the sweep's keys.
std::vector<SweepPoint> read_sweep(const SNode& n, SweepConfig& sw, std::vector<Diagnostic>& diags) {
  std::vector<SweepPoint> points;
  const auto err = [&](const SourceLoc& loc, const std::string& path, const std::string& msg) {
    diags.push_back({loc, path, msg});
  };
  if (!n.is_map()) {
    err(n.loc, "sweep", "expected a map with 'grid' and/or 'variants', got " + describe(n));
    return points;
  }
  for (const SEntry& e : n.entries)
    if (e.key != "grid" && e.key != "variants" && e.key != "metric")
      err(e.key_loc, "sweep." + e.key, "unknown key '" + e.key + "' (valid keys: grid, variants, metric)");
  const auto check_path = [&](const SEntry& e, const std::string& where) {
    if (e.key.empty() || e.key.front() == '.' || e.key.back() == '.' || e.key.find("..") != std::string::npos) {
      err(e.key_loc, where, "expected a scene path such as controller.broyden.alpha, got '" + e.key + "'");
      return false;
    }
    if (e.key == "sweep" || e.key.rfind("sweep.", 0) == 0) {
      err(e.key_loc, where, "a sweep cannot sweep its own keys");
      return false;
    }
    return true;
  };
  const SNode* grid = n.find("grid");
  const SNode* list = n.find("variants");
  if (!grid && !list) err(n.loc, "sweep", "expected 'grid' and/or 'variants'");
  if (const SNode* m = n.find("metric")) {
    bool ok = false;
    for (const char* k : kSweepMetrics) ok = ok || (m->is_scalar() && m->text == k);
    if (ok) sw.metric = m->text;
    else err(m->loc, "sweep.metric", "expected one of median_convergence_time, converged, median_final_error, rms_tracking_error, got " + describe(*m));
  }
  std::size_t count = 1;
  std::vector<const SEntry*> axes;
  if (grid) {
    if (!grid->is_map() || grid->entries.empty()) {
      err(grid->loc, "sweep.grid", "expected a map of scene paths to lists of values, got " + describe(*grid));
    } else {
      for (const SEntry& e : grid->entries) {
        const std::string where = "sweep.grid." + e.key;
        if (!check_path(e, where)) continue;
        if (!e.value.is_sequence() || e.value.items.empty()) {
          err(e.value.loc, where, "expected a non-empty list of values, got " + describe(e.value));
          continue;
        }
        count *= e.value.items.size();
        if (count > kMaxSweepVariants) {
          err(e.key_loc, where, "the grid has more than " + std::to_string(kMaxSweepVariants) + " variants");
          return {};
        }
        axes.push_back(&e);
        sw.paths.push_back(e.key);
      }
      if (axes.size() == grid->entries.size()) {
        for (std::size_t i = 0; i < count; ++i) {
          SweepPoint p;
          std::size_t rest = i;
          // the first key varies slowest
          std::vector<std::size_t> at(axes.size());
          for (std::size_t a = axes.size(); a-- > 0;) {
            at[a] = rest % axes[a]->value.items.size();
            rest /= axes[a]->value.items.size();
          }
          for (std::size_t a = 0; a < axes.size(); ++a) {
            const SNode& v = axes[a]->value.items[at[a]];
            p.path.push_back(axes[a]->key);
            p.value.push_back(&v);
            p.at.push_back(v.loc);
          }
          points.push_back(std::move(p));
        }
      }
    }
  }
  if (list) {
    if (!list->is_sequence() || list->items.empty()) {
      err(list->loc, "sweep.variants", "expected a non-empty list of maps (scene path: value), got " + describe(*list));
    } else if (points.size() + list->items.size() > kMaxSweepVariants) {
      err(list->loc, "sweep.variants", "the sweep has more than " + std::to_string(kMaxSweepVariants) + " variants");
    } else {
      for (std::size_t i = 0; i < list->items.size(); ++i) {
        const SNode& v = list->items[i];
        const std::string where = "sweep.variants." + std::to_string(i);
        if (!v.is_map() || v.entries.empty()) {
          err(v.loc, where, "expected a map of scene paths to values, got " + describe(v));
          continue;
        }
        SweepPoint p;
        bool ok = true;
        for (const SEntry& e : v.entries) {
          if (!check_path(e, where + "." + e.key)) {
            ok = false;
            continue;
          }
          p.path.push_back(e.key);
          p.value.push_back(&e.value);
          p.at.push_back(e.value.loc);
          if (std::find(sw.paths.begin(), sw.paths.end(), e.key) == sw.paths.end()) sw.paths.push_back(e.key);
        }
        if (ok) points.push_back(std::move(p));
      }
    }
  }
  return points;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& file,
                  const std::vector<std::string>& overrides, const MeshCheck* meshes) {
  std::vector<Diagnostic> diags;
  SNode root = scene::parse_tree(text, file, diags);
  // A syntax error leaves nothing to validate; more errors would only be noise.
  if (root.is_null() && !diags.empty()) throw SceneError(std::move(diags));

  for (const std::string& ov : overrides) apply_override(root, ov, diags);

  Scene s = default_scene();
  if (root.is_null()) {
    diags.push_back({root.loc, "", "the scene is empty: expected a map with at least 'time' and 'trials'"});
  } else if (!root.is_map()) {
    diags.push_back({root.loc, "", "the scene must be a map of keys, got " + describe(root)});
  } else {
    // sweep: the scene without it is the base; each variant is it with the variant's
    // values spliced in, read as a whole scene (errors at the sweep's own lines)
    std::optional<SNode> sweep;
    const auto it = std::find_if(root.entries.begin(), root.entries.end(), [](const SEntry& e) { return e.key == "sweep"; });
    if (it != root.entries.end()) {
      sweep = std::move(it->value);
      root.entries.erase(it);
    }
    Reader(diags, meshes).read(root, file, s);
    if (sweep) {
      s.sweep.enabled = true;
      s.sweep.base_yaml = base_yaml(root, s, file);
      const std::vector<SweepPoint> points = read_sweep(*sweep, s.sweep, diags);
      const std::size_t base_errors = diags.size();
      std::vector<std::string> reported;  // the variants' problems, each once
      for (std::size_t i = 0; i < points.size() && base_errors == 0; ++i) {
        const SweepPoint& p = points[i];
        SNode tree = root;
        std::vector<Diagnostic> vd;
        SweepVariant v;
        bool fits = true;
        for (std::size_t k = 0; k < p.path.size(); ++k) {
          std::vector<std::string> parts;
          for (std::size_t start = 0;;) {
            const std::size_t dot = p.path[k].find('.', start);
            parts.push_back(p.path[k].substr(start, dot == std::string::npos ? std::string::npos : dot - start));
            if (dot == std::string::npos) break;
            start = dot + 1;
          }
          fits &= splice(tree, parts, *p.value[k], p.at[k], p.path[k], vd);
          v.values.emplace_back(p.path[k], flow(*p.value[k]));
        }
        Scene vs = default_scene();
        if (fits) Reader(vd, meshes).read(tree, file, vs);
        // the same problem in many variants is reported once
        for (Diagnostic& d : vd) {
          const std::string key = d.str();
          const bool seen = std::find(reported.begin(), reported.end(), key) != reported.end();
          if (!seen) {
            reported.push_back(key);
            std::string which;
            for (const auto& [path, value] : v.values) which += (which.empty() ? "" : ", ") + path + " = " + value;
            d.message += " (in sweep variant " + std::to_string(i) + ": " + which + ")";
            diags.push_back(std::move(d));
          }
        }
        v.dir = variant_dir(i, points.size(), v.values);
        v.scene = std::make_shared<const Scene>(std::move(vs));
        s.sweep.variants.push_back(std::move(v));
      }
    }
  }
  if (diags.empty()) return s;

  // File order for the scene's own errors; override errors after, in --set order.
  // (ranked once each, through a map: 20 000 overrides with an error each stay linear)
  std::unordered_map<std::string, std::size_t> order;
  for (std::size_t i = overrides.size(); i-- > 0;) order["--set " + overrides[i]] = i + 1;  // the first wins
  std::vector<std::pair<std::size_t, std::size_t>> keys(diags.size());  // rank, index
  for (std::size_t i = 0; i < diags.size(); ++i) {
    const std::string& f = diags[i].loc.file;
    const auto it = f == file ? order.end() : order.find(f);
    keys[i] = {f == file ? 0 : it != order.end() ? it->second : overrides.size() + 1, i};
  }
  std::stable_sort(keys.begin(), keys.end(), [&](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    const SourceLoc &la = diags[a.second].loc, &lb = diags[b.second].loc;
    if (la.line != lb.line) return la.line < lb.line;
    return la.col < lb.col;
  });
  std::vector<Diagnostic> sorted;
  sorted.reserve(diags.size());
  for (const auto& k : keys) sorted.push_back(std::move(diags[k.second]));
  diags = std::move(sorted);
  throw SceneError(std::move(diags));
}

}  // namespace keyhole
