// A target on a sine per axis about T0 + delta_T: A sin(2 pi f t + phase).
#include <charconv>
#include <cmath>
#include <string>
#include <limits>
#include <numbers>

#include "core/own.hpp"
#include "target/kinds.hpp"
#include "core/text.hpp"

namespace keyhole::target::detail {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

constexpr ParamSpec kKeys[] = {
    {"amplitude", ParamType::vec3, "m", -0.05, 0.05, false, {0, 0, 0}, "A per axis"},
    {.key = "frequency_hz", .type = ParamType::number, .unit = "Hz", .lo = 0, .hi = kInf, .lo_open = true, .def = {0},
     .doc = "f", .note = "< 1 / (2 `time.dt`)", .required = true},
    {"phase_rad", ParamType::number, "rad", -100, 100, false, {0}, "the phase"},
};

struct Sine {
  Vec3 amplitude;  // m
  double frequency_hz, phase_rad;
};

class SineKind final : public Kind {
 public:
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "A sin(2π f t + phase) per axis"; }
  void check(const Scene& s, const TargetConfig& g, const std::string& at, std::vector<KeyProblem>& out) const override {
    const double f = number(g, "frequency_hz"), nyquist = 0.5 / s.dt;
    if (!(f > 0.0))
      out.push_back({{at}, "missing required key 'frequency_hz' (a sine target)", at + ".frequency_hz"});
    else if (!(f < nyquist))
      out.push_back({{at + ".frequency_hz", at}, "must be < " + shortest(nyquist) + " (got " + shortest(f) + ")",
                     at + ".frequency_hz"});
  }
  std::any build(const TargetConfig& g) const override {
    return Sine{vec3(g, "amplitude"), number(g, "frequency_hz"), number(g, "phase_rad")};
  }
  Vec3 offset(const std::any& m, double t) const override {
    const Sine& c = own_as<Sine>(m);
    return c.amplitude * std::sin(2.0 * std::numbers::pi * c.frequency_hz * t + c.phase_rad);
  }
  Vec3 velocity(const std::any& m, double t) const override {
    const Sine& c = own_as<Sine>(m);
    const double w = 2.0 * std::numbers::pi * c.frequency_hz;
    return c.amplitude * (w * std::cos(w * t + c.phase_rad));
  }
};

}  // namespace

const Kind& sine_kind() {
  static const SineKind kind;
  return kind;
}

}  // namespace keyhole::target::detail
