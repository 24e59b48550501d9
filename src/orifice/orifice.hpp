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

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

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
  // ---- the physics
  // fills the kind's part of the model
  virtual void build(const OrificeConfig& cfg, OrificeModel& m) const = 0;
  // the load on the shaft for the current state, then one step of the tissue
  virtual Load step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt) const = 0;
  // the tissue's relaxed rest for a shaft held where it is
  virtual void relax(const OrificeModel& m, OrificeState& s, const Shaft& shaft) const = 0;
  virtual double energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft) const = 0;
  virtual void drawing(const OrificeModel& m, const std::vector<Vec3>& nodes, Drawing& d) const = 0;
  // whether it draws a body (Drawing::body: the foam jaw, the pelvis)
  virtual bool has_body() const { return false; }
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
void set_record(OrificeConfig& c, std::size_t i, std::string_view key, double v);
// The jacobian orifice's J (the paper's when the type is another).
Mat3 plant_jacobian(const OrificeConfig& c);


// The immutable description, built once from the scene.
struct OrificeModel {
  OrificeType type = OrificeType::jacobian;
  const Kind* kind = &kind_of(OrificeType::jacobian);
  // fulcrum
  Vec3 A = Vec3::Zero();
  double fulcrum_stiffness = 0.0, fulcrum_damping = 0.0, fulcrum_axial_damping = 0.0;
  // network
  std::vector<Vec3> rest;          // node rest positions
  std::vector<Spring> springs;     // node to node
  std::vector<Anchor> anchors;     // node to the fixed frame
  std::vector<std::int32_t> wall;  // nodes that can touch the shaft
  std::vector<double> wall_area;   // m^2, each wall node's patch of the channel wall
  double contact_stiffness = 0.0;
  double lateral_damping = 0.0;
  double friction = 0.0;           // mu_k
  double static_friction = 0.0;    // mu_s >= mu_k
  double friction_stiffness = 0.0; // N/m, tangential stick spring per contact node
  double axial_damping = 0.0;
  double relaxation_time = 0.0;
  double long_term_ratio = 1.0;    // E_inf / E0 of every spring and anchor (1 = no creep)
  double creep_time = 0.0;         // s, SLS relaxation time tau_s (its Maxwell arm)
  double plateau_strain = 0.0;     // compression beyond which springs soften (0 = never)
  double plateau_ratio = 1.0;
  Vec3 entry = Vec3::Zero();       // channel entry, m
  Vec3 axis = Vec3::UnitY();
  double channel_length = 0.0;     // m
  double outer_radius = 0.0;       // m, where the tissue is held (drawing)
  std::vector<std::pair<double, double>> section_extent;  // m, each section's length and wall radius (drawing)
  int band = 0;                    // half-bandwidth of K in scalar unknowns
  // per spring, from the rest positions (finish_network): the rest vector x_j - x_i,
  // its direction u0 and the projector I - u0 u0^T across it, which the shear uses
  std::vector<Vec3> spring_d0, spring_u0;
  std::vector<Mat3> spring_across;
  bool physical() const { return !kind->holds_wrist(); }
  bool network() const { return !rest.empty(); }
};

// Per-trial state: everything needed to restart the tissue exactly (positions, the
// creep arms, the friction anchors), plus scratch sized once.
struct OrificeState {
  std::vector<Vec3> x;               // node positions, m
  std::vector<double> q_spring;      // N, Maxwell-arm tension of each spring
  std::vector<Vec3> q_shear;         // N, Maxwell-arm shear force of each spring (on j)
  std::vector<Vec3> q_anchor;        // N, Maxwell-arm force of each anchor (on the node: -q)
  // friction per wall node: the stick point on the shaft, in the instrument's frame
  // about W (it moves with the shaft)
  std::vector<std::uint8_t> touching, stuck;
  std::vector<Vec3> stick;
  // this step's tangent stiffness, block by block, and the factor of an earlier one
  // (the solve's preconditioner, refreshed when a contact is made or lost or when
  // the solve stops converging quickly)
  std::vector<Mat3> t_spring, t_contact;
  std::vector<Vec3> t_normal;
  std::vector<Vec3> t_dir;     // each spring's unit direction at the step's start
  std::vector<double> t_len;   // and its length
  std::vector<double> t_inv;   // 1 / length (inf for a degenerate spring: not read)
  std::vector<double> t_tension;  // N, its tension
  std::vector<double> t_axial;    // N/m, the axial part of its tangent stiffness
  std::vector<std::uint8_t> t_plateau;
  double t_anchor = 1.0;
  // the contacts in the factor, with the normals they entered with
  std::vector<std::uint8_t> m_touch;
  std::vector<Vec3> m_normal;
  bool factored = false;
  std::int64_t updates = 0;  // contacts made or lost, folded into the factor
  std::int64_t factorizations = 0;
  // scratch
  std::vector<Vec3> force;
  std::vector<double> band, rhs;
  std::vector<double> inv_diag;  // 1 / the factor's diagonal
  std::vector<double> cg_r, cg_z, cg_p, cg_q;
  std::vector<double> rank_v;    // a contact's rank updates' three vectors, zero between updates
  std::vector<double> cg_y;     // the last step's solve, the next one's start
  std::int64_t iterations = 0;  // conjugate-gradient iterations, all steps
};

OrificeModel build_orifice(const OrificeConfig& cfg);
// Derived data of a network model (its bandwidth); build_orifice calls it, tests that
// assemble a model by hand call it too.
void finish_network(OrificeModel& m);
OrificeState initial_state(const OrificeModel& m);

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

// Whether the orifice holds the wrist (the kinematic plant) or leaves it free.
inline bool holds_wrist(const OrificeModel& m) { return m.kind->holds_wrist(); }

}  // namespace keyhole::orifice
