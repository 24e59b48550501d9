// The orifice kinds' tables (scene/orifices.def, each kind's keys and presets) and
// the target motions' (scene/targets.def): what the parser, the resolved scene and
// the reference walk must hold together, and the values must reach the physics.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "orifice/network.hpp"
#include "orifice/orifice.hpp"
#include "io/scene_file.hpp"
#include "target/target.hpp"

namespace keyhole {
namespace {

// a number within its key's range
bool in_range(const ParamSpec& p, double v) {
  return std::isfinite(v) ? (p.lo_open ? v > p.lo : v >= p.lo) && v <= p.hi : false;
}

// every value of `v` (and of its records and lists) within its key's range
void expect_in_range(std::span<const ParamSpec> params, const ParamValues& v, const std::vector<ParamValues>& records,
                     const std::vector<std::vector<double>>& lists, const std::string& where) {
  EXPECT_LE(param_slot(params, params.size()), static_cast<int>(kMaxParamSlots)) << where;
  for (std::size_t i = 0; i < params.size(); ++i) {
    const ParamSpec& p = params[i];
    const std::string at = where + "." + p.key;
    EXPECT_EQ(param_index(params, p.key), static_cast<int>(i)) << at << " twice";
    const auto s = static_cast<std::size_t>(param_slot(params, i));
    switch (p.type) {
      case ParamType::number: EXPECT_TRUE(p.required || in_range(p, v.v[s])) << at << " = " << v.v[s]; break;
      case ParamType::integer:
        EXPECT_TRUE(in_range(p, v.v[s])) << at;
        EXPECT_EQ(v.v[s], std::floor(v.v[s])) << at;
        break;
      case ParamType::choice:
        EXPECT_LT(v.v[s], static_cast<double>(p.choice_count)) << at;
        EXPECT_EQ(v.v[s], std::floor(v.v[s])) << at;
        break;
      case ParamType::vec3:
        for (std::size_t k = 0; k < 3; ++k) EXPECT_TRUE(in_range(p, v.v[s + k])) << at;
        break;
      case ParamType::matrix:
        for (std::size_t k = 0; k < 9; ++k) EXPECT_TRUE(in_range(p, v.v[s + k])) << at;
        break;
      case ParamType::records:
        // a list of maps a type leaves unwritten is optional (the continuum's regions);
        // the maps a preset gives lie in their ranges
        for (std::size_t r = 0; r < records.size(); ++r)
          expect_in_range(p.field_list(), values_for(records[r], p.field_list()), {}, {},
                          at + "." + std::to_string(r));
        break;
      case ParamType::number_list:
      case ParamType::vec3_list: {
        const int li = list_index(params, p.key);
        ASSERT_GE(li, 0) << at;
        if (static_cast<std::size_t>(li) < lists.size()) {
          for (double x : lists[static_cast<std::size_t>(li)]) EXPECT_TRUE(in_range(p, x)) << at;
        }
        break;
      }
      default: break;
    }
    if (p.at_least) {
      const int j = param_index(params, p.at_least);
      ASSERT_GE(j, 0) << at << ": at_least names no key of the list";
      EXPECT_GE(v.v[s], v.v[static_cast<std::size_t>(param_slot(params, static_cast<std::size_t>(j)))]) << at;
    }
  }
}

TEST(OrificeTable, EachTypeIsAKindWhoseDefaultsLieInTheirRanges) {
  ASSERT_EQ(std::size(kOrificeNames), 5u);
  for (std::size_t t = 0; t < std::size(kOrificeNames); ++t) {
    const auto type = static_cast<OrificeType>(t);
    EXPECT_STREQ(to_string(type), kOrificeNames[t]);
    const OrificeConfig c = orifice::default_config(type);
    EXPECT_EQ(c.type, type);
    EXPECT_TRUE(c.point.allFinite() && c.point.norm() <= 5.0) << kOrificeNames[t];
    const orifice::Kind& k = orifice::kind_of(type);
    expect_in_range(k.params(), orifice::values_of(c), c.records, {}, std::string("orifice ") + kOrificeNames[t]);
    // the model builds, and its first state fits it
    const orifice::OrificeModel m = orifice::build_orifice(c);
    EXPECT_TRUE(orifice::fits(m, orifice::initial_state(m))) << kOrificeNames[t];
    EXPECT_EQ(m.has_nodes(), !orifice::rest_nodes(m).empty()) << kOrificeNames[t];
  }
  // the paper's plant is the jacobian kind's default, and J_hat0's
  EXPECT_EQ(orifice::plant_jacobian(orifice::default_config(OrificeType::jacobian)), paper_jacobian());
  EXPECT_EQ(default_scene().controller.J_hat0, paper_jacobian());
}

TEST(OrificeTable, AScenesValuesReachTheModel) {
  // the fulcrum's stiffness: the load across the shaft scales with it
  OrificeConfig f = orifice::default_config(OrificeType::fulcrum);
  orifice::Shaft sh;
  sh.W = f.point - 0.1 * Vec3::UnitY() + Vec3(1e-3, 0, 0);
  sh.u = Vec3::UnitY();
  const auto load_x = [&](const OrificeConfig& c) {
    const orifice::OrificeModel m = orifice::build_orifice(c);
    orifice::OrificeState s = orifice::initial_state(m);
    return orifice::step(m, s, sh, 1e-3).F.x();
  };
  const double soft = load_x(f);
  orifice::set(f, "stiffness", 2.0 * orifice::number(f, "stiffness"));
  EXPECT_NEAR(load_x(f), 2.0 * soft, 1e-12);
  EXPECT_NEAR(soft, -5000.0 * 1e-3, 1e-12);  // the documented default, 5000 N/m
  // the network's spokes and sections: the nodes it builds
  OrificeConfig n = orifice::default_config(OrificeType::foam);
  orifice::set(n, "spokes", 6.0);
  orifice::set_record(n, 0, "length", 0.03);
  const orifice::OrificeModel nm = orifice::build_orifice(n);
  const double spacing = orifice::number(n, "spacing");
  const auto rings = static_cast<std::size_t>(std::lround(0.03 / spacing)) + 1;
  EXPECT_EQ(orifice::rest_nodes(nm).size(), rings * 2 * 6);  // a wall and a middle ring of 6
  EXPECT_EQ(orifice::network_of(nm).channel_length, 0.03);
  // values written for another kind's list are not read: its defaults are
  OrificeConfig moved = n;
  moved.type = OrificeType::fulcrum;
  EXPECT_EQ(orifice::number(moved, "stiffness"), 5000.0);
  EXPECT_THROW(orifice::number(moved, "spokes"), std::invalid_argument);
}

// a scene with this orifice map, its first error (empty: none)
std::string first_error(const std::string& orifice) {
  try {
    parse_scene("time: {duration: 1}\norifice: " + orifice + "\ntrials:\n  - {name: a, delta_T: [0, 0, 0]}\n", "s.yaml");
  } catch (const SceneError& e) {
    return e.diagnostics().front().path + ": " + e.diagnostics().front().message;
  }
  return "";
}

TEST(OrificeTable, TheParserReadsEachKindByItsTable) {
  EXPECT_EQ(first_error("{type: fulcrum, network: {spokes: 6}}"),
            "orifice.network: only allowed with orifice types 'foam' and 'rectal'");
  EXPECT_EQ(first_error("{type: foam, jacobian: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}"),
            "orifice.jacobian: only allowed with orifice type 'jacobian'");
  EXPECT_EQ(first_error("{type: foam, network: {spokes: 6.5}}"), "orifice.network.spokes: must be an integer (got 6.5)");
  EXPECT_EQ(first_error("{type: foam, network: {outer_radius: 0.009}}"),
            "orifice.network.sections.0.wall_radius: must be < orifice.network.outer_radius = 0.009");
  EXPECT_EQ(first_error("{type: rectal, network: {sections: [{}, {wall_radius: 0.02}, {length: 0.01}]}}"), "");
  // a section past the type's takes the last one's keys, then the ones written
  const Scene s = parse_scene(
      "time: {duration: 1}\norifice: {type: rectal, network: {sections: [{}, {}, {length: 0.01}]}}\n"
      "trials:\n  - {name: a, delta_T: [0, 0, 0]}\n",
      "s.yaml");
  ASSERT_EQ(s.orifice.records.size(), 3u);
  EXPECT_EQ(orifice::record_number(s.orifice, 2, "length"), 0.01);
  EXPECT_EQ(orifice::record_number(s.orifice, 2, "wall_modulus"), orifice::record_number(s.orifice, 1, "wall_modulus"));
  // static friction follows a kinetic friction written alone
  const Scene mu = parse_scene(
      "time: {duration: 1}\norifice: {type: foam, network: {friction: 0.4}}\ntrials:\n  - {name: a, delta_T: [0, 0, 0]}\n",
      "s.yaml");
  EXPECT_EQ(orifice::number(mu.orifice, "static_friction"), 0.4);
}

TEST(TargetTable, EachMotionsDefaultsLieInTheirRanges) {
  ASSERT_EQ(std::size(kTargetNames), 4u);
  for (std::size_t t = 0; t < std::size(kTargetNames); ++t) {
    const auto type = static_cast<TargetType>(t);
    EXPECT_STREQ(to_string(type), kTargetNames[t]);
    const TargetConfig g = target::config(type);
    const target::Kind& k = target::kind_of(type);
    expect_in_range(k.params(), target::values_of(g), {}, g.lists, std::string("target ") + kTargetNames[t]);
    EXPECT_EQ(g.lists.size(), empty_lists(k.params()).size());
  }
  EXPECT_FALSE(target::kind_of(TargetType::static_target).moves());
  EXPECT_TRUE(target::kind_of(TargetType::tissue).follows_tissue());
}

TEST(TargetTable, AScenesValuesReachTheMotion) {
  // a sine's keys: the offset is A sin(2 pi f t + phase), its velocity the derivative
  TargetConfig g = target::config(TargetType::sine);
  target::set(g, "amplitude", Vec3(1e-3, -2e-3, 0.5e-3));
  target::set(g, "frequency_hz", 0.3);
  target::set(g, "phase_rad", 0.7);
  const target::TargetMotion m(g);
  for (double t : {0.0, 0.4, 2.5}) {
    const double s = std::sin(2 * std::numbers::pi * 0.3 * t + 0.7);
    EXPECT_LT((m.offset(t) - s * Vec3(1e-3, -2e-3, 0.5e-3)).norm(), 1e-18) << t;
    const Vec3 fd = (m.offset(t + 1e-6) - m.offset(t - 1e-6)) / 2e-6;
    EXPECT_LT((fd - m.velocity(t)).norm(), 1e-9) << t;
  }
  // a trial's target of another type starts from that type's defaults; one without a
  // type changes the scene's key by key
  const Scene s = parse_scene(R"(time: {duration: 1}
target: {type: sine, amplitude: [0.001, 0, 0], frequency_hz: 0.5}
trials:
  - {name: a, delta_T: [0, 0, 0], target: {phase_rad: 1}}
  - {name: b, delta_T: [0, 0, 0], target: {type: path, times: [0, 1], points: [[0, 0, 0], [0.001, 0, 0]]}}
)",
                              "s.yaml");
  const TargetConfig& a = s.trials[0].target;
  EXPECT_EQ(a.type, TargetType::sine);
  EXPECT_EQ(target::number(a, "frequency_hz"), 0.5);
  EXPECT_EQ(target::number(a, "phase_rad"), 1.0);
  const TargetConfig& b = s.trials[1].target;
  EXPECT_EQ(b.type, TargetType::path);
  EXPECT_EQ(target::list(b, "times"), (std::vector<double>{0.0, 1.0}));
  EXPECT_EQ(target::points(b, "points").back(), Vec3(0.001, 0, 0));
  EXPECT_EQ(target::number(b, "interpolation"), 0.0);  // linear, the default
  EXPECT_THROW(target::number(b, "frequency_hz"), std::invalid_argument);
}

}  // namespace
}  // namespace keyhole
