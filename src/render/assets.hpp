// The built-in meshes of assets/ (assets/README.md): where they are, and which one
// each part of the scene uses when the scene names none.
#pragma once

#include <string>

namespace keyhole::render {

// keyhole's data folder `what` ("assets", "web"): an installed keyhole's
// share/keyhole/<what> when the running program lies in PREFIX/bin of a prefix with
// that folder (/usr/bin/keyhole finds /usr/share/keyhole), else `source_fallback`, the
// repository's folder this build was configured from. (An installed Python package
// points $KEYHOLE_ASSET_DIR at its own share/keyhole/assets.)
std::string data_dir(const std::string& what, const std::string& source_fallback);

// $KEYHOLE_ASSET_DIR when set and non-empty, else data_dir("assets", the repository's
// assets/ folder this build was configured from).
std::string asset_dir();

// assets/apollo/link<i>.obj, i = 1..6 (DH frame i).
std::string builtin_link_mesh(int i);
// assets/instrument/probe.obj (DH frame 6): the shaft along +z from W, its tip at
// kProbeMeshLength, its shaft kProbeMeshRadius across; drawn scaled to the instrument.
std::string builtin_instrument_mesh();
inline constexpr double kProbeMeshLength = 0.30;  // m
inline constexpr double kProbeMeshRadius = 0.010;  // m
// assets/orifice/pelvis.obj is drawn at its size for this outer_radius, scaled in
// proportion to the scene's.
inline constexpr double kPelvisMeshOuterRadius = 0.05;  // m
// The orifice's body mesh by the name its kind gives it (orifice::Kind::body_mesh):
// "foam" -> block.obj (a unit cube, drawn once per jaw block and foam band),
// "pelvis" -> pelvis.obj; empty for none (jacobian, fulcrum).
std::string builtin_orifice_mesh(const std::string& body);

// Whether `path` names the file `builtin` does (both made lexically normal).
bool same_mesh(const std::string& path, const std::string& builtin);

}  // namespace keyhole::render
