// A target that is a material point of the tissue: tied at t = 0 to the nodes nearest
// to it (a network) or to its tetrahedron's (finite elements), it moves by their
// displacement (the trial reads it through the TissuePoint).
#include <array>
#include <string>

#include "orifice/orifice.hpp"
#include "target/kinds.hpp"

namespace keyhole::target::detail {

namespace {

constexpr ParamSpec kKeys[] = {
    {"point", ParamType::vec3, "m", -0.1, 0.1, false, {0, 0, 0},
     "the material point, relative to T0 + `delta_T`, robot frame"},
    {"nodes", ParamType::integer, "–", 1, 16, false, {4},
     "how many network nodes nearest the point carry it (inverse-distance weights of their displacements); in "
     "finite elements the point's tetrahedron carries it (its barycentric weights)"},
};

class TissueKind final : public Kind {
 public:
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "a material point of the tissue, moving with it"; }
  void check(const Scene& s, const TargetConfig& g, const std::string& at, std::vector<KeyProblem>& out) const override {
    const orifice::Kind& tissue = orifice::kind_of(s.orifice.type);
    // in elements the point's tetrahedron carries it: a count of nodes would do nothing
    if (tissue.has_elements() && param_written(g.values, kKeys, "nodes"))
      out.push_back({{at + ".nodes"},
                     std::string("applies to a spring network only: in orifice.type ") + to_string(s.orifice.type) +
                         "'s elements the point's tetrahedron carries it",
                     {}});
    if (tissue.has_nodes()) return;
    std::string with;
    for (std::size_t t = 0; t < std::size(kOrificeNames); ++t)
      if (orifice::kind_of(static_cast<OrificeType>(t)).has_nodes())
        with += std::string(with.empty() ? "" : " or ") + kOrificeNames[t];
    out.push_back({{at + ".type", at},
                   std::string("a tissue target is a point of the tissue (its network or its elements): orifice.type ") +
                       to_string(s.orifice.type) + " has none (" + with + " have one)",
                   at + ".type"});
  }
  bool follows_tissue() const override { return true; }
  TissuePoint tie(const TargetConfig& g, const orifice::OrificeModel& m, std::span<const Vec3> nodes,
                  const Vec3& center) const override {
    // in elements, the point moves as the continuum does there (its element's nodes,
    // barycentric weights); in a network, by its nearest nodes
    const Vec3 p = center + vec3(g, "point");
    std::array<int, 4> element{};
    std::array<double, 4> weights{};
    if (orifice::locate(m, nodes, p, element, weights)) return TissuePoint(nodes, element, weights);
    return TissuePoint(nodes, p, static_cast<int>(number(g, "nodes")));
  }
};

}  // namespace

const Kind& tissue_kind() {
  static const TissueKind kind;
  return kind;
}

}  // namespace keyhole::target::detail
