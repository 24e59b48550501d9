// The network's reference forms, for tests only (tests/orifice/test_tangent.cpp):
// network_step writes its tangent blocks out entry by entry, for speed; these are the
// matrix expressions they must agree with. Not part of the orifice API.
#pragma once

#include <cstddef>

#include "orifice/network.hpp"

namespace keyhole::orifice::detail {

// The Maxwell-arm factor a of a step of dt (0: no creep).
double arm_factor_of(const NetworkModel& m, double dt);

// spring_tangent at st's positions: spring k's 3x3 tangent block with arm factor a,
// and whether it is on the compression plateau. False: a degenerate spring (|d| = 0).
bool reference_spring_block(const NetworkModel& m, const NetworkState& st, std::size_t k, double a, Mat3& B,
                            bool& plateau);

// Wall node wi's contact block (with the stick spring when friction is on) at st's
// positions and its normal. False: not touching (st.touching says it was not, or it
// no longer touches).
bool reference_contact_block(const NetworkModel& m, const NetworkState& st, const Shaft& sh, std::size_t wi,
                             Mat3& B, Vec3& normal);

}  // namespace keyhole::orifice::detail
