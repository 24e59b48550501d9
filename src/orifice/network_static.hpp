// The network's quasi-static solver (orifice.network.solver: quasi_static): the
// tissue linear viscoelastic about its preloaded rest, condensed onto its wall, the
// shaft's contact and friction as constraints (contact.hpp). network.cpp's kind calls
// these for a model built with it.
#pragma once

#include "orifice/network.hpp"

namespace keyhole::orifice::detail {

Load static_step(const NetworkModel& m, NetworkState& st, const Shaft& sh, double dt);
void static_relax(const NetworkModel& m, NetworkState& st, const Shaft& sh);
double static_energy(const NetworkModel& m, const NetworkState& st);

}  // namespace keyhole::orifice::detail
