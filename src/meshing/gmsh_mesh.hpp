// Tetrahedral meshes from Gmsh's C++ API (libgmsh-dev): the channel's tissue, a
// thick-walled tube, meshed at an element size h; a user's .msh file (its volumes'
// physical groups as regions) and a tissue's mesh with its boundaries' groups. Gmsh keeps one model per process, so every call here
// runs under one lock, from initialise to finalise. Outside keyhole_physics: the
// physics stays Eigen and Bullet only.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "fem/tet.hpp"
#include "scene/scene.hpp"

namespace keyhole::meshing {

// A mesh that cannot be used: what and where (a tetrahedron's index, its quality).
struct MeshError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct TubeMesh {
  fem::TetMesh mesh;
  std::vector<std::int32_t> bore, outer;  // the nodes on the inner and the outer wall
};

// The tube r_in < r < r_out about z, 0 <= z <= length, from angle 0 to `angle` (2π:
// closed), linear tetrahedra of size h (Gmsh's Delaunay, one thread: the same mesh
// every call), region 0.
TubeMesh tube(double r_in, double r_out, double length, double angle, double h);

// The box [0, size.x] x [0, size.y] x [0, size.z], linear tetrahedra graded from h_fine
// within r_fine of the corner (0, 0, size.z) to h_coarse beyond r_coarse (a size field
// by the distance to that point; linear between): a block for a contact at that
// corner, its two faces through it planes of symmetry. Region 0, deterministic.
fem::TetMesh graded_block(const Vec3& size, double h_fine, double h_coarse, double r_fine, double r_coarse);

// The linear tetrahedra of a Gmsh .msh file; region r is the r-th 3-D physical group
// (in tag order; tetrahedra in none: MeshError). An inverted or degenerate
// tetrahedron is an error naming its index and quality.
fem::TetMesh read_msh(const std::string& path);

// Writes a mesh as .msh v4 (its regions as physical groups 1, 2, ...).
void write_msh(const fem::TetMesh& mesh, const std::string& path);

// A tissue's mesh as a scene names it (orifice.fem.mesh): the tetrahedra with their
// volume's physical group, the triangles of every surface physical group, the groups'
// names; in the file's unit. A volume in no group (when the file has groups), no
// tetrahedron, an inverted or degenerate one (its index and quality), a surface
// group's triangle on no tetrahedron's face: MeshError.
TissueMesh read_tissue(const std::string& path);
// A pelvis about a transrectal probe's channel (keyhole's prostate scene): a block of
// perirectal fat held on every face but the perineum's (y = 0 of the channel's frame),
// through it the channel along +y, the anal canal (a muscular sleeve, canal_wall thick)
// then the rectum (its wall rectum_wall thick), both cut out; anterior (+z) of the
// rectum the prostate, an ellipsoid, with a spherical lesion inside. Lengths in metres
// in the channel's frame (origin at the verge, +y inwards, +z anterior); the mesh,
// graded from h_fine at the channel and the prostate (h_lesion at the lesion) to
// h_coarse 30 mm away, is
// returned in millimetres, translated by `entry` (m, given in the robot frame).
// Volume groups 1 "perirectal fat", 2 "anal canal", 3 "rectal wall", 4 "prostate",
// 5 "lesion"; surface groups 1 "pelvis" (the held faces), 2 "channel" (the channel's
// surface). Deterministic (Gmsh on one thread).
struct Anatomy {
  Vec3 entry = Vec3::Zero();
  double canal_length = 0.03, canal_radius = 0.0095, canal_wall = 0.005;
  double rectum_length = 0.06, rectum_radius = 0.012, rectum_wall = 0.003;
  Vec3 prostate_centre = Vec3(0, 0.05, 0.032), prostate_semi_axes = Vec3(0.02, 0.0175, 0.015);
  Vec3 lesion_centre = Vec3(0.005, 0.05, 0.022);
  double lesion_radius = 0.004;
  Vec3 block_min = Vec3(-0.04, 0.0, -0.035), block_max = Vec3(0.04, 0.1, 0.06);
  double h_fine = 0.005, h_lesion = 0.002, h_coarse = 0.015;
};
TissueMesh prostate_anatomy(const Anatomy& a);

// Writes one as .msh v4.1 (the groups with their tags and names): what read_tissue reads.
void write_tissue(const TissueMesh& mesh, const std::string& path);

// The smallest of a tetrahedron's quality, 6√2 V / l_max³ (1 for the regular one, 0
// when flat; negative when inverted), and where it is.
struct Quality {
  double worst = 1.0;
  std::int64_t at = -1;
};
Quality worst_quality(const fem::TetMesh& mesh);

}  // namespace keyhole::meshing
