// The physical orifices (SPEC §2): what the tissue does to the instrument shaft.
// Pure Eigen, no Bullet: the simulator passes the shaft's pose and velocity in and
// applies the returned load to the multibody.
//
//  - fulcrum: a stiff soft constraint pulls the shaft's closest point to A.
//  - foam, rectal: a spring network around a channel, integrated beside the Bullet
//    step. Nodes are overdamped (c x' = F): tissue inertia (milligrams a node) is
//    negligible at the seconds-long time scale of the task and would force a
//    0.1 ms step; with c = relaxation_time x (node stiffness) explicit Euler is
//    stable for dt < relaxation_time and never adds energy.
#pragma once

#include <cstdint>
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
  Vec3 velocity(const Vec3& p) const { return v_W + omega.cross(p - W); }
};

// What the orifice does to the shaft this step: total force and its moment about W.
struct Load {
  Vec3 F = Vec3::Zero();    // N
  Vec3 M_W = Vec3::Zero();  // N m about W
  int contacts = 0;         // wall nodes touching the shaft
};

struct Spring {
  std::int32_t i, j;  // nodes
  double k;           // N/m
  double rest;        // m
};

// A node's tie to the fixed frame: F = -k (x - rest), the bulk of tissue between the
// node and the jaw (pelvis) at `point`, where it is drawn to.
struct Anchor {
  std::int32_t i;     // node
  Vec3 point;         // m, on the jaw / pelvis (drawing only)
  double k;           // N/m
};

// The immutable description, built once from the scene.
struct OrificeModel {
  OrificeType type = OrificeType::jacobian;
  // fulcrum
  Vec3 A = Vec3::Zero();
  FulcrumConfig fulcrum;
  // network
  std::vector<Vec3> rest;          // node rest positions
  std::vector<double> mobility;    // m/(N s), 1 / node damping (relaxation_time x node stiffness)
  std::vector<Spring> springs;     // node to node
  std::vector<Anchor> anchors;     // node to the fixed frame
  std::vector<std::int32_t> wall;  // nodes that can touch the shaft
  double contact_stiffness = 0.0;
  double lateral_damping = 0.0;
  double friction = 0.0;
  double axial_damping = 0.0;
  double relaxation_time = 0.0;
  double plateau_strain = 0.0;     // compression beyond which springs soften (0 = never)
  double plateau_ratio = 1.0;
  Vec3 entry = Vec3::Zero();       // channel entry, m
  Vec3 axis = Vec3::UnitY();
  double channel_length = 0.0;     // m
  bool physical() const { return type != OrificeType::jacobian; }
};

// Per-trial state: node positions and the forces of the last step (for drawing and
// energy). Built from the model.
struct OrificeState {
  std::vector<Vec3> x;
  std::vector<Vec3> force;  // scratch, sized once
};

OrificeModel build_orifice(const OrificeConfig& cfg);
OrificeState initial_state(const OrificeModel& m);

// Forces of the orifice on the shaft for the current node positions, then one
// explicit step of the nodes. Allocation-free.
Load step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt);

// Potential energy stored in the springs, anchors and contacts, J.
double energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft);

// Strain (|d| - rest) / rest of each spring, for drawing.
double strain(const OrificeState& s, const Spring& sp);

// The largest dt at which the network is stable (explicit Euler on c x' = -K x).
double stable_dt(const OrificeModel& m);

}  // namespace keyhole::orifice
