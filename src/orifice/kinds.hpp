// The orifice kinds behind the Kind interface of orifice.hpp, one file each:
// jacobian.cpp, fulcrum.cpp, network.cpp. kind_of (orifice.cpp) picks one by type.
#pragma once

#include "orifice/orifice.hpp"

namespace keyhole::orifice::detail {

const Kind& jacobian_kind();
const Kind& fulcrum_kind();
const Kind& network_kind();

}  // namespace keyhole::orifice::detail
