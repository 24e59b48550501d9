// The target kinds' accessors, one per line of scene/targets.def (kind_of,
// target.cpp, picks one by type).
#pragma once

#include "target/target.hpp"

namespace keyhole::target::detail {

#define KEYHOLE_TARGET(id, name, kind) const Kind& kind();
#include "scene/targets.def"
#undef KEYHOLE_TARGET

}  // namespace keyhole::target::detail
