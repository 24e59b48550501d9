// The finite-element kind's own model and state (fem.cpp), for the code that reaches
// inside it: its tests and benchmarks. Everything else sees an orifice through
// orifice.hpp.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "fem/linear.hpp"
#include "orifice/contact.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::orifice {

struct FemModel {
  fem::TetMesh mesh;                 // m, in the robot frame
  fem::Material material;            // instantaneous (E0, nu): the body's
  std::vector<fem::Material> materials;  // per region (the body's where the scene gives none)
  std::vector<int> region_tags;      // per region: the mesh file's volume group (0: the channel's one)
  bool user_mesh = false;            // the scene's mesh (orifice.fem.mesh), not the channel
  fem::Law law = fem::Law::neo_hookean;
  std::vector<fem::Mat12> ke;        // Hooke's element stiffness at rest (the corotational law's)
  std::vector<std::uint8_t> held;    // per node: on the held boundary (the jaw)
  std::vector<std::int32_t> wall;    // nodes on the channel's wall (what the shaft can touch)
  std::vector<double> wall_area;     // m^2, each wall node's share of the wall
  // the wall's surface edges, as wall indices (the peak strain of a step) and their rest
  std::vector<std::pair<std::int32_t, std::int32_t>> wall_edges;
  std::vector<double> wall_edge_rest;
  // the drawn edges (the surface's, but the held boundary's) as node indices
  std::vector<std::pair<std::int32_t, std::int32_t>> edges;
  std::vector<double> edge_rest;
  Relaxation relaxation;
  double mu_k = 0.0, mu_s = 0.0;
  double h = 0.0, length = 0.0, wall_radius = 0.0, outer_radius = 0.0;  // m, the channel's (0 with a user mesh)
  Vec3 entry = Vec3::Zero(), axis = Vec3::UnitY();
};

struct FemState {
  // the nodes: their positions (recovered from the wall when read: `stale`) and the
  // preload the tissue is linear about
  mutable std::vector<Vec3> x;
  std::vector<Vec3> xp;
  Wall wall;
  bool linear = false;
  double preload_energy = 0.0;  // J, the long-term energy at xp
  std::int64_t preloads = 0;
  // the instantaneous tangent's factor at xp (immutable once made: a copy of the state
  // shares it; the next preload makes a new one)
  std::shared_ptr<const fem::Tangent> tangent;
  // the field's recovery from the wall (a solve with the factor) waits until someone
  // reads the nodes: a step costs the wall's size only
  mutable bool stale = false;
  mutable std::vector<double> f, u;
  mutable Eigen::VectorXd work;
  Eigen::VectorXd x_before;  // m, the wall at the step's start (its fastest node)
  std::vector<std::int32_t> wall_nodes;  // the model's wall (what the recovery reads)
};

const FemModel& fem_of(const OrificeModel& m);
const FemState& fem_of(const OrificeState& s);
FemState& fem_of(OrificeState& s);

}  // namespace keyhole::orifice
