// The orifice kinds behind the Kind interface of orifice.hpp, one file each; their
// accessors, one per kind named in scene/orifices.def (kind_of, orifice.cpp, picks
// one by type).
#pragma once

#include "orifice/orifice.hpp"

namespace keyhole::orifice::detail {

#define KEYHOLE_ORIFICE(id, name, kind) const Kind& kind();
#include "scene/orifices.def"
#undef KEYHOLE_ORIFICE

}  // namespace keyhole::orifice::detail
