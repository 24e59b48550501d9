#include "control/laws.hpp"

namespace keyhole::control {

namespace {
constexpr Law kLaws[] = {
#define KEYHOLE_LAW(id, name, law, estimates, caption, colour) {ControllerType::id, name, law, estimates, caption, colour},
#include "scene/laws.def"
#undef KEYHOLE_LAW
};
}  // namespace

std::span<const Law> laws() { return kLaws; }

const Law& law(ControllerType t) { return kLaws[static_cast<std::size_t>(t)]; }

}  // namespace keyhole::control
