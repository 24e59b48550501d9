// The network kind's own model and state (network.cpp), for the code that reaches
// inside a network: its tests, its benchmarks, and the views that draw its nodes.
// Everything else sees an orifice through orifice.hpp.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "orifice/contact.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::orifice {

// The network's model, built once from the scene (network.cpp's build; tests may
// assemble one by hand and finish it with finish_network).
struct NetworkModel {
  OrificeType type = OrificeType::foam;
  Vec3 entry = Vec3::Zero();       // channel entry, m
  Vec3 axis = Vec3::UnitY();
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
  // the quasi-static solver (network_static.cpp) and its relaxation function (from
  // long_term_ratio and creep_time: g_inf = the ratio, one arm of 1 - ratio)
  bool quasi_static = false;
  Relaxation relaxation;
  double plateau_strain = 0.0;     // compression beyond which springs soften (0 = never)
  double plateau_ratio = 1.0;
  double channel_length = 0.0;     // m
  double outer_radius = 0.0;       // m, where the tissue is held (drawing)
  std::vector<std::pair<double, double>> section_extent;  // m, each section's length and wall radius (drawing)
  int band = 0;                    // half-bandwidth of K in scalar unknowns
  // per spring, from the rest positions (finish_network): the rest vector x_j - x_i,
  // its direction u0 and the projector I - u0 u0^T across it, which the shear uses
  std::vector<Vec3> spring_d0, spring_u0;
  std::vector<Mat3> spring_across;
};

// The network's per-trial state: everything needed to restart it exactly (positions,
// the creep arms, the friction anchors), plus scratch sized once.
struct NetworkState {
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
  // the quasi-static solver's (network_static.cpp): the preloaded rest it is linear
  // about, the condensed wall (its arms and bonds); band and inv_diag then hold the
  // factor of the tangent at the preload
  std::vector<Vec3> xp;
  bool linear = false;
  double preload_energy = 0.0;  // J, the long-term springs' energy at xp
  Wall wall;
  std::int64_t preloads = 0;
  std::vector<std::uint8_t> fixed;
};

// A network orifice's model and state (std::abort for another kind's: a programming
// error, as KindBox's get).
const NetworkModel& network_of(const OrificeModel& m);
const NetworkState& network_of(const OrificeState& s);
NetworkState& network_of(OrificeState& s);

// Derived data of a network model (its bandwidth, the springs' rest frames);
// build_orifice calls it, tests that assemble a model by hand call it too.
void finish_network(NetworkModel& m);
// An orifice of a network assembled by hand (finish_network is called on it).
OrificeModel network_orifice(NetworkModel m);

}  // namespace keyhole::orifice
