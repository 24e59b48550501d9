// The orifice kinds behind orifice.hpp, one file each: fulcrum.cpp, network.cpp
// (the jacobian plant is jacobian.hpp: kinematic, no force).
#pragma once

#include "orifice/orifice.hpp"

namespace keyhole::orifice::detail {

Load fulcrum_step(const OrificeModel& m, const Shaft& shaft);
double fulcrum_energy(const OrificeModel& m, const Shaft& shaft);
void fulcrum_drawing(const OrificeModel& m, Drawing& d);

void build_network(const OrificeConfig& cfg, OrificeModel& m);
Load network_step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt);
void network_relax(const OrificeModel& m, OrificeState& s, const Shaft& shaft);
double network_energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft);
void network_drawing(const OrificeModel& m, const std::vector<Vec3>& nodes, Drawing& d);

}  // namespace keyhole::orifice::detail
