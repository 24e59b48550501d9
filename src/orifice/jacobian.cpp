// The paper's simulated plant as an orifice: the tip follows the wrist through a
// constant matrix (jacobian.hpp, applied by the trial's sense stage). Kinematic: no
// tissue, no force on the shaft, the wrist held, nothing drawn.
#include "orifice/kinds.hpp"

namespace keyhole::orifice::detail {

namespace {

class JacobianKind final : public Kind {
 public:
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
