// The sensor kinds' accessors, one per line of scene/sensors.def (kind_of,
// sensor.cpp, picks one by type).
#pragma once

#include "sensor/sensor.hpp"

namespace keyhole::sensor::detail {

#define KEYHOLE_SENSOR(id, name, kind) const Kind& kind();
#include "scene/sensors.def"
#undef KEYHOLE_SENSOR

}  // namespace keyhole::sensor::detail
