// The paper's simulated plant as an orifice: the tip follows the wrist through a
// constant matrix (jacobian.hpp, applied by the trial's sense stage). Kinematic: no
// tissue, no force on the shaft, the wrist held, nothing drawn.
#include "orifice/kinds.hpp"

namespace keyhole::orifice::detail {

namespace {

// its one key sits in the orifice map itself: orifice.jacobian
constexpr ParamSpec kKeys[] = {
    {"jacobian", ParamType::matrix, "–", -kMaxJacobianEntry, kMaxJacobianEntry, false,
     {-0.5, 0, 0, 0, 1, 0, 0, 0, -0.5}, "J of the kinematic plant (the paper's eq. 8)"},
};

class JacobianKind final : public Kind {
 public:
  const char* block() const override { return ""; }
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "the paper's kinematic plant T = T0 + J (W − W0)"; }
  void preset(OrificeType, OrificeConfig& c) const override { c.point = Vec3::Zero(); }
  void build(const OrificeConfig&, OrificeModel&) const override {}
  Load step(const OrificeModel&, OrificeState&, const Shaft&, double) const override { return Load{}; }
  void relax(const OrificeModel&, OrificeState&, const Shaft&) const override {}
  double energy(const OrificeModel&, const OrificeState&, const Shaft&) const override { return 0.0; }
  void drawing(const OrificeModel&, const std::vector<Vec3>&, Drawing&) const override {}
  bool holds_wrist() const override { return true; }
};

}  // namespace

const Kind& jacobian_kind() {
  static const JacobianKind kind;
  return kind;
}

}  // namespace keyhole::orifice::detail
