// The orifice kinds behind the Kind interface of orifice.hpp, one file each; their
// accessors, one per kind named in scene/orifices.def (kind_of, orifice.cpp, picks
// one by type).
#pragma once

#include "orifice/orifice.hpp"

namespace keyhole::orifice::detail {

#define KEYHOLE_ORIFICE(id, name, kind) const Kind& kind();
#include "scene/orifices.def"
#undef KEYHOLE_ORIFICE

// The foam jaw the foam's kinds draw (network.cpp): per section (its length and wall
// radius, from the entry inwards) a foam band on each side out to outer_radius, and a
// steel block beyond, in the body's frame (origin mid-channel, +y along it).
void foam_jaw(const std::vector<std::pair<double, double>>& sections, double outer_radius,
              std::vector<DrawBody::Box>& out);

}  // namespace keyhole::orifice::detail
