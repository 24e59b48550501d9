// The physical orifices: what the tissue does to the instrument shaft.
// Pure Eigen, no Bullet: the simulator passes the shaft's pose and velocity in and
// applies the returned load to the multibody.
//
//  - fulcrum: a stiff soft constraint pulls the shaft's closest point to A
//    (fulcrum.cpp).
//  - foam, rectal: a spring network around a channel (network.cpp). Nodes are
//    overdamped with stiffness-proportional damping C = relaxation_time x K (K the
//    tangent stiffness of the springs, anchors and active contacts), so every mode
//    relaxes with relaxation_time; each step is one linearised implicit solve.
//    Springs and anchors are standard linear solids (creep), and the shaft holds
//    each wall node in contact by a stick-slip friction spring (Coulomb with
//    stiction). See docs/orifices.md.
#pragma once

#include <any>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/own.hpp"
#include "scene/scene.hpp"

namespace keyhole::orifice {

// The shaft as the simulator sees it: from W along u for L, and its rigid motion.
struct Shaft {
  Vec3 W = Vec3::Zero();      // m
  Vec3 u = Vec3::UnitY();     // unit axis, W -> T
  double length = 0.3;        // m
  double radius = 0.011;      // m
  Vec3 v_W = Vec3::Zero();    // m/s
  Vec3 omega = Vec3::Zero();  // rad/s, angular velocity of the instrument
  Mat3 R = Mat3::Identity();  // the instrument's orientation (friction stick points ride on it)
  Vec3 velocity(const Vec3& p) const { return v_W + omega.cross(p - W); }
};

// What the orifice does to the shaft this step: total force and its moment about W,
// and the tissue-safety figures of the step.
struct Load {
  Vec3 F = Vec3::Zero();    // N
  Vec3 M_W = Vec3::Zero();  // N m about W
  int contacts = 0;         // wall nodes touching the shaft
  double peak_pressure = 0.0;  // Pa, largest normal contact force / wall patch area
  double peak_strain = 0.0;    // largest |spring strain|
  double node_rate = 0.0;      // m/s, fastest node of the network this step
  // d(F, M_W) = -K d(W, theta): the load's stiffness against the shaft's motion (a
  // small displacement of W and rotation theta), for a tissue stiff enough that the
  // arm's step must take it implicitly; none of today's kinds gives one (the damped
  // network's high-frequency stiffness is its soft penalties)
  bool has_stiffness = false;
  Mat6 stiffness = Mat6::Zero();
};

struct Spring {
  std::int32_t i, j;  // nodes
  double k;           // N/m, instantaneous (E0)
  double rest;        // m
  // N/m, shear of the block across the spring (G A / l), on the relative displacement
  // normal to it; 0 for a plain spring
  double shear = 0.0;
};

// A node's tie to the fixed frame: F = -k (x - rest), the bulk of tissue between the
// node and the jaw (pelvis) at `point`, where it is drawn to.
struct Anchor {
  std::int32_t i;     // node
  Vec3 point;         // m, on the jaw / pelvis (drawing only)
  double k;           // N/m, instantaneous (E0)
};

// What the renderer draws of an orifice, in the robot frame: segments coloured by
// their strain (the network's springs and anchors) or in the orifice's own colour
// (the fulcrum's ring), and marker points.
struct DrawSegment {
  Vec3 a, b;
  double strain = 0.0;
  bool strained = true;  // false: drawn in the orifice's colour
};
struct DrawPoint {
  Vec3 p;
  double radius;  // m
};
// The orifice's body (the foam jaw, the pelvis): which mesh of the scene's
// render.meshes it is, and where, its +y along the channel.
struct DrawBody {
  std::string mesh;  // "foam", "pelvis"; empty: none
  Iso3 pose = Iso3::Identity();
  // the built-in body's shape: the radius it holds the tissue at (the pelvis's ring is
  // scaled to it) and, for a body built of boxes (the foam jaw), each box in the
  // body's frame, tissue (foam) or not (the jaw's steel)
  double holding_radius = 0.0;  // m
  struct Box {
    Vec3 centre, size;  // m
    bool tissue;
  };
  std::vector<Box> boxes;
};
struct Drawing {
  std::vector<DrawSegment> segments;
  std::vector<DrawPoint> points;
  DrawBody body;
};
// The drawing's strained segments as lines between the tissue's points: each end an
// index into its nodes (< nodes) or, past them, into `fixed` (nodes + k).
struct Wireframe {
  std::size_t nodes = 0;
  std::vector<Vec3> fixed;  // m
  std::vector<std::pair<std::int32_t, std::int32_t>> lines;
};

struct OrificeModel;
struct OrificeState;

// What each orifice kind provides, one file each: jacobian.cpp (the paper's
// kinematic plant), fulcrum.cpp, network.cpp (foam, rectal): its keys, each type's
// defaults, its model, its step and its drawing. scene/orifices.def lists the types
// and the kind each is; a new kind is its file, a line there and one in CMake.
class Kind {
 public:
  virtual ~Kind() = default;
  // ---- its keys: the parser, the resolved scene and the reference walk them
  // the map under `orifice` that holds its keys ("": they sit in `orifice` itself)
  virtual const char* block() const = 0;
  virtual std::span<const ParamSpec> params() const = 0;
  // what it is, in a few words (the reference's rows for orifice.type and its map)
  virtual const char* summary() const = 0;
  // the documented defaults of `type` (one of this kind's lines in orifices.def): its
  // point and every key's value
  virtual void preset(OrificeType type, OrificeConfig& c) const = 0;
  // what the keys must satisfy together or with the rest of the scene (beyond each
  // key's range), on a scene read without errors
  virtual void check(const Scene&, std::vector<KeyProblem>&) const {}
  // whether `key` means anything with the other values of `c`: used; refused (the
  // parser refuses it written there, with `why` or, null, a general message; the
  // resolved scene leaves it out); or left out silently (a list not written, or one
  // whose value was refused already)
  struct KeyUse {
    enum class Is { used, refused, left_out } is = Is::used;
    const char* why = nullptr;
  };
  virtual KeyUse key_use(const OrificeConfig&, std::string_view) const { return {}; }
  bool uses(const OrificeConfig& c, std::string_view key) const { return key_use(c, key).is == KeyUse::Is::used; }
  // ---- the physics
  // fills the kind's part of the model (m.own)
  virtual void build(const OrificeConfig& cfg, OrificeModel& m) const = 0;
  // a trial's state at the model's rest (s.own)
  virtual void init(const OrificeModel& m, OrificeState& s) const = 0;
  virtual bool fits(const OrificeModel& m, const OrificeState& s) const = 0;
  // whether it has material points (nodes): what a tissue target follows
  virtual bool has_nodes() const { return false; }
  virtual std::span<const Vec3> rest_nodes(const OrificeModel&) const { return {}; }
  virtual std::span<const Vec3> nodes(const OrificeState&) const { return {}; }
  // whether its nodes are an element mesh's (locate finds a point's element)
  virtual bool has_elements() const { return false; }
  // an element mesh's point p among the nodes x (the model's, as they lie now): the
  // nodes of the element that holds it (or, outside, of the nearest) and its weights
  // there, so that the point moves as the continuum does; false: no elements (a
  // network's point goes by its nearest nodes)
  virtual bool locate(const OrificeModel&, std::span<const Vec3>, const Vec3&, std::array<int, 4>&,
                      std::array<double, 4>&) const {
    return false;
  }
  virtual Vec3 tip(const OrificeModel&, const OrificeState&, const Vec3&, const Vec3& shaft_tip) const {
    return shaft_tip;
  }
  virtual void start(const OrificeModel&, OrificeState&, const Vec3&, const Vec3&) const {}
  // the load on the shaft for the current state, then one step of the tissue
  virtual Load step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt) const = 0;
  // the tissue's relaxed rest for a shaft held where it is
  virtual void relax(const OrificeModel& m, OrificeState& s, const Shaft& shaft) const = 0;
  virtual double energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft) const = 0;
  virtual void drawing(const OrificeModel& m, const std::vector<Vec3>& nodes, Drawing& d) const = 0;
  // whether it draws a body (Drawing::body: the foam jaw, the pelvis)
  virtual bool has_body() const { return false; }
  // the body's built-in mesh for `type` ("foam": the jaw's block, "pelvis"; "": none):
  // the renderer's and the scene's mesh checks' name for it (Drawing::body.mesh)
  virtual const char* body_mesh(OrificeType) const { return ""; }
  virtual void wireframe(const OrificeModel&, Wireframe&) const {}
  // a kinematic plant holds the wrist (it exerts no force to turn it); a physical
  // orifice leaves the wrist free and pushes on the shaft
  virtual bool holds_wrist() const = 0;
};

const Kind& kind_of(OrificeType type);

// `type`'s documented defaults (the kind's preset), placed for the default robot.
OrificeConfig default_config(OrificeType type);
// The values the kind reads: the config's, or its defaults where they were written for
// another list (a type changed in code).
ParamValues values_of(const OrificeConfig& c);
// One key of the kind's list, by name (tests, tools): std::invalid_argument for a key
// the kind does not have.
double number(const OrificeConfig& c, std::string_view key);
void set(OrificeConfig& c, std::string_view key, double v);
void set(OrificeConfig& c, std::string_view key, const Mat3& m);
// a key of the kind's list of maps (the network's sections), in map i
double record_number(const OrificeConfig& c, std::size_t i, std::string_view key);
// a list key's items (empty: not written), and setting them
const std::vector<double>& list(const OrificeConfig& c, std::string_view key);
void set_list(OrificeConfig& c, std::string_view key, const std::vector<double>& items);
void set_record(OrificeConfig& c, std::size_t i, std::string_view key, double v);
// The jacobian orifice's J (the paper's when the type is another).
Mat3 plant_jacobian(const OrificeConfig& c);


// The immutable description, built once from the scene: where the orifice sits and
// its kind's own model (the struct its file declares: a fulcrum's constraint, a
// network's springs), reached through the kind.
struct OrificeModel {
  OrificeType type = OrificeType::jacobian;
  const Kind* kind = &kind_of(OrificeType::jacobian);
  Vec3 entry = Vec3::Zero();  // m, the fulcrum A or the channel's entry
  Vec3 axis = Vec3::UnitY();
  std::any own;               // the kind's model
  bool physical() const { return !kind->holds_wrist(); }
  // whether the tissue has material points (the network's nodes): what a tissue
  // target follows and a capture keeps
  bool has_nodes() const;
};

// Per-trial state: the kind's own (everything needed to restart the tissue exactly,
// and its scratch), copied whole with the state.
struct OrificeState {
  std::any own;
};


OrificeModel build_orifice(const OrificeConfig& cfg);
OrificeState initial_state(const OrificeModel& m);

// The tissue's material points at rest and now (the network's nodes; none for the
// other kinds): what a tissue target follows, a capture keeps and a view draws.
std::span<const Vec3> rest_nodes(const OrificeModel& m);
std::span<const Vec3> nodes(const OrificeModel& m, const OrificeState& s);
bool locate(const OrificeModel& m, std::span<const Vec3> x, const Vec3& p, std::array<int, 4>& nodes,
            std::array<double, 4>& weights);

// The tip the trial sees with the wrist at W: the shaft's own end (`shaft_tip`) for a
// physical orifice, the plant's T0 + J (W - W0) for the jacobian kind.
Vec3 tip(const OrificeModel& m, const OrificeState& s, const Vec3& W, const Vec3& shaft_tip);
// The trial starts (or restarts after settling) with the wrist at W and the tip at T:
// the jacobian plant takes them as its W0, T0.
void start(const OrificeModel& m, OrificeState& s, const Vec3& W, const Vec3& T);
// Whether `s` is a state of this model (a snapshot restored into a trial).
bool fits(const OrificeModel& m, const OrificeState& s);

// Forces of the orifice on the shaft for the current state, then one step of the
// network. Allocation-free.
Load step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt);

// The network's relaxed rest for a shaft held where it is: creep arms relaxed,
// friction springs unloaded, nodes at the long-term equilibrium (Newton).
void relax(const OrificeModel& m, OrificeState& s, const Shaft& shaft);

// Potential energy stored in the springs (their creep arms too), anchors, contacts
// and friction springs, J.
double energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft);

// `nodes`: the network's node positions (ignored by the other kinds)
Drawing drawing(const OrificeModel& m, const std::vector<Vec3>& nodes);
// The lines between its points that the drawing's first segments are, for a view that
// keeps the points and moves them (the page).
Wireframe wireframe(const OrificeModel& m);

// Whether the orifice holds the wrist (the kinematic plant) or leaves it free.
inline bool holds_wrist(const OrificeModel& m) { return m.kind->holds_wrist(); }

}  // namespace keyhole::orifice
