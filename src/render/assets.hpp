// The built-in meshes of assets/ (assets/README.md): where they are, and which one
// each part of the scene uses when the scene names none.
#pragma once

#include <string>

namespace keyhole::render {

// $KEYHOLE_ASSET_DIR when set and non-empty (an installed binary), else the
// repository's assets/ folder this build was configured from.
std::string asset_dir();

// assets/apollo/link<i>.obj, i = 1..6 (DH frame i).
std::string builtin_link_mesh(int i);
// assets/instrument/probe.obj (DH frame 6).
std::string builtin_instrument_mesh();
// The orifice's mesh by its type name: "foam" -> foam_jaw.obj, "rectal" ->
// pelvis.obj; empty for types without a body (jacobian, fulcrum).
std::string builtin_orifice_mesh(const std::string& orifice_type);

}  // namespace keyhole::render
