// Joint encoders with a quantum: each angle read as the nearest multiple of the
// resolution (the controller's W, T and the probe's orientation then come from those
// angles through the kinematics).
#include <cmath>

#include "core/own.hpp"
#include "sensor/kinds.hpp"

namespace keyhole::sensor::detail {

namespace {

constexpr ParamSpec kKeys[] = {
    {.key = "resolution_rad", .type = ParamType::number, .unit = "rad", .lo = 0, .hi = 0.1, .lo_open = true,
     .def = {0}, .doc = "the quantum of every joint encoder", .required = true},
};

class QuantizedKind final : public Kind {
 public:
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "each joint angle read to the nearest multiple of `resolution_rad`"; }
  bool fills(Role r) const override { return r == Role::encoders; }
  void check(const Scene&, Role, const SensorConfig& c, const std::string& at,
             std::vector<KeyProblem>& out) const override {
    if (!param_written(values_of(c), kKeys, "resolution_rad"))
      out.push_back({{at}, "missing required key 'resolution_rad' (quantized encoders)", at + ".resolution_rad"});
  }
  std::any build(const SensorConfig& c, double, const NoiseKey&) const override {
    return number(c, "resolution_rad");
  }
  void joints(const std::any& m, std::span<double> q) const override {
    const double r = own_as<double>(m);
    for (double& x : q) x = r * std::round(x / r);
  }
};

}  // namespace

const Kind& quantized_kind() {
  static const QuantizedKind kind;
  return kind;
}

}  // namespace keyhole::sensor::detail
