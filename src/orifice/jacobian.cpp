// The paper's simulated plant (§III-B) as an orifice: the tip follows the wrist
// through a constant matrix, T = T0 + J (W - W0), from where the trial starts.
// Kinematic: no tissue, no force on the shaft, the wrist held, nothing drawn.
#include "orifice/kinds.hpp"

namespace keyhole::orifice::detail {

namespace {

// its one key sits in the orifice map itself: orifice.jacobian
constexpr ParamSpec kKeys[] = {
    {"jacobian", ParamType::matrix, "–", -kMaxJacobianEntry, kMaxJacobianEntry, false,
     {-0.5, 0, 0, 0, 1, 0, 0, 0, -0.5}, "J of the kinematic plant (the paper's eq. 8)"},
};

struct Model {
  Mat3 J;
};
// where the trial started: the plant's reference
struct State {
  Vec3 W0 = Vec3::Zero();  // m
  Vec3 T0 = Vec3::Zero();  // m
};

class JacobianKind final : public Kind {
 public:
  const char* block() const override { return ""; }
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "the paper's kinematic plant T = T0 + J (W − W0)"; }
  void preset(OrificeType, OrificeConfig& c) const override { c.point = Vec3::Zero(); }
  void build(const OrificeConfig& cfg, OrificeModel& m) const override {
    m.own = Model{param_matrix(values_of(cfg), kKeys, "jacobian")};
  }
  void init(const OrificeModel&, OrificeState& s) const override { s.own = State{}; }
  bool fits(const OrificeModel&, const OrificeState& s) const override { return std::any_cast<State>(&s.own); }
  Vec3 tip(const OrificeModel& m, const OrificeState& s, const Vec3& W, const Vec3&) const override {
    const State& st = own_as<State>(s.own);
    return st.T0 + own_as<Model>(m.own).J * (W - st.W0);
  }
  void start(const OrificeModel&, OrificeState& s, const Vec3& W, const Vec3& T) const override {
    own_as<State>(s.own) = State{W, T};  // in place: no allocation
  }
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
