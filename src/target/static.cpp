// A target that stands still at T0 + delta_T: no keys.
#include "target/kinds.hpp"

namespace keyhole::target::detail {

namespace {

class StaticKind final : public Kind {
 public:
  std::span<const ParamSpec> params() const override { return {}; }
  const char* summary() const override { return "T0 + `delta_T`, standing still"; }
  bool moves() const override { return false; }
};

}  // namespace

const Kind& static_kind() {
  static const StaticKind kind;
  return kind;
}

}  // namespace keyhole::target::detail
