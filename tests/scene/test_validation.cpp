// Friendlier validation: YAML merge keys expanded by keyhole (yaml-cpp 0.7 reads `<<`
// as a plain key), "did you mean" for a close unknown key, a missing `trials` that
// names `campaign`, and an orifice the instrument cannot reach refused at the
// orifice's key.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/scene_file.hpp"
#include "scene/scene.hpp"

namespace keyhole {
namespace {

std::vector<Diagnostic> errors(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    (void)parse_scene(text, "s.yaml", sets, nullptr);
  } catch (const SceneError& e) {
    return e.diagnostics();
  }
  return {};
}

Scene parse(const std::string& text) { return parse_scene(text, "s.yaml", {}, nullptr); }

const std::string kHead = "time: {duration: 2.0}\n";

// ---- merge keys --------------------------------------------------------------------

TEST(MergeKeys, ATrialTakesTheAnchoredKeysAndItsOwnWin) {
  const Scene s = parse(kHead + R"(trials:
  - &move {name: a, delta_T: [0.01, 0, 0], mode: locked, start_offset: [0, 0.001, 0]}
  - <<: *move
    name: b
    mode: free
)");
  ASSERT_EQ(s.trials.size(), 2u);
  EXPECT_EQ(s.trials[1].name, "b");
  EXPECT_EQ(s.trials[1].delta_T, Vec3(0.01, 0, 0));      // merged
  EXPECT_EQ(s.trials[1].start_offset, Vec3(0, 0.001, 0));
  EXPECT_EQ(s.trials[1].mode, Mode::free);               // written beside `<<`: wins
  EXPECT_EQ(s.trials[0].mode, Mode::locked);             // the anchored trial itself unchanged
}

TEST(MergeKeys, AKeyWrittenBeforeTheMergeWinsToo) {
  const Scene s = parse(kHead + R"(controller: &c {kp: 10, ki: 2}
trials:
  - name: a
    delta_T: [0.01, 0, 0]
    controller: {kp: 99, <<: *c}
)");
  EXPECT_EQ(s.trials[0].controller.kp, 99.0);
  EXPECT_EQ(s.trials[0].controller.ki, 2.0);
}

TEST(MergeKeys, OfSeveralMapsTheFirstWins) {
  const Scene s = parse(kHead + R"(controller: &c {kp: 10, ki: 2}
target: &g {type: sine, amplitude: [0.001, 0, 0], frequency_hz: 0.5}
trials:
  - name: a
    delta_T: [0.01, 0, 0]
    controller:
      <<: [*c, {kp: 50, kd: 7}]
)");
  EXPECT_EQ(s.trials[0].controller.kp, 10.0);  // from *c, the first
  EXPECT_EQ(s.trials[0].controller.kd, 7.0);   // only in the second
}

TEST(MergeKeys, AnErrorInAMergedValuePointsAtTheTextItCameFrom) {
  const auto ds = errors(kHead + R"(controller: &c {kp: fast, ki: 2}
trials:
  - name: a
    delta_T: [0.01, 0, 0]
    controller: {<<: *c, kd: 3}
)");
  ASSERT_EQ(ds.size(), 2u);
  for (const Diagnostic& d : ds) {
    EXPECT_EQ(d.loc.line, 2);  // where `fast` is written
    EXPECT_EQ(d.loc.col, 21);
    EXPECT_NE(d.message.find("expected a number, got 'fast'"), std::string::npos);
  }
  EXPECT_EQ(ds[0].path, "controller.kp");
  EXPECT_EQ(ds[1].path, "trials.0.controller.kp");  // the merged copy, at its own path
}

TEST(MergeKeys, WhatCannotBeMergedIsAnError) {
  auto ds = errors(kHead + "trials:\n  - {name: a, delta_T: [0.01, 0, 0], <<: 3}\n");
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].loc.line, 3);
  EXPECT_NE(ds[0].message.find("a merge key '<<' takes a map or a list of maps"), std::string::npos);

  ds = errors(kHead + "trials:\n  - {name: a, <<: {delta_T: [0.01, 0, 0]}, <<: {mode: free}}\n");
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_NE(ds[0].message.find("a second merge key"), std::string::npos);

  // quoted, '<<' is an ordinary (unknown) key
  ds = errors(kHead + "trials:\n  - {name: a, delta_T: [0.01, 0, 0], '<<': {mode: free}}\n");
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].path, "trials.0.<<");
  EXPECT_NE(ds[0].message.find("unknown key '<<'"), std::string::npos);
}

TEST(MergeKeys, WorkInOverridesToo) {
  const Scene s = parse_scene(kHead + "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n", "s.yaml",
                              {"trials.0.controller={<<: {kp: 5, ki: 1}, ki: 4}"}, nullptr);
  EXPECT_EQ(s.trials[0].controller.kp, 5.0);
  EXPECT_EQ(s.trials[0].controller.ki, 4.0);
}

// ---- did you mean ------------------------------------------------------------------

// the unknown-key error (a misspelt required key is also reported missing)
std::string message(const std::string& text) {
  for (const Diagnostic& d : errors(text))
    if (d.message.rfind("unknown key", 0) == 0) return d.message;
  return "(no unknown-key error)";
}

TEST(DidYouMean, ACloseKeyIsSuggested) {
  EXPECT_EQ(message(kHead + "trials:\n  - {name: a, delta_t: [0.01, 0, 0]}\n").substr(0, 48),
            "unknown key 'delta_t': did you mean 'delta_T'? (");
  // a letter swapped, a letter missing, a letter too many
  EXPECT_NE(message(kHead + "trials:\n  - {name: a, dleta_T: [0.01, 0, 0]}\n").find("did you mean 'delta_T'?"),
            std::string::npos);
  EXPECT_NE(message("time: {duraton: 2}\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n")
                .find("did you mean 'duration'?"),
            std::string::npos);
  EXPECT_NE(message(kHead + "orifice: {type: foam, network: {static_frictionn: 0.2}}\n"
                            "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n")
                .find("did you mean 'static_friction'?"),
            std::string::npos);
}

TEST(DidYouMean, NothingWhenNoKeyIsCloseOrTwoAreAsClose) {
  // far from every key
  EXPECT_EQ(message(kHead + "colour: red\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n").find("did you mean"),
            std::string::npos);
  // 'k' is as close to kp, ki and kd: no guess
  EXPECT_EQ(message(kHead + "controller: {k: 1}\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n").find("did you mean"),
            std::string::npos);
  // the valid keys are still listed
  EXPECT_NE(message(kHead + "controller: {k: 1}\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n")
                .find("(valid keys: type, kp, ki, kd, J_hat0, broyden, estimator"),
            std::string::npos);
}

TEST(DidYouMean, AMisspeltChoiceToo) {
  const auto ds = errors(kHead + "controller: {type: adaptiv}\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n");
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].message.substr(ds[0].message.find(", got")), ", got 'adaptiv': did you mean 'adaptive'?");
  // far from every value: the list alone
  EXPECT_EQ(errors(kHead + "orifice: {type: sponge}\ntrials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n")[0].message,
            "expected one of jacobian, fulcrum, foam, rectal, fem, got 'sponge'");
}

// ---- a missing trials list ---------------------------------------------------------

TEST(MissingTrials, TheMessageNamesCampaign) {
  const auto ds = errors(kHead);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].path, "trials");
  EXPECT_EQ(ds[0].message, "missing required key 'trials' (a list of trials), or a 'campaign' that generates them");
  EXPECT_TRUE(errors(kHead + "campaign: {trials_per_controller: 1}\n").empty());
}

// ---- the orifice within reach ------------------------------------------------------

// The default robot: W0 = (0.25, 0, -0.30), the 0.30 m shaft along +y to T0 =
// (0.25, 0.30, -0.30).
TEST(OrificeReach, AFulcrumBeyondTheTipIsRefusedAtItsPoint) {
  const std::string trials = "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n";
  // A 0.20 m from W: reachable
  EXPECT_TRUE(errors(kHead + "orifice:\n  type: fulcrum\n  point: [0.25, 0.20, -0.30]\n" + trials).empty());
  // A 0.35 m from W, beyond the 0.30 m instrument
  const auto ds = errors(kHead + "orifice:\n  type: fulcrum\n  point: [0.25, 0.35, -0.30]\n" + trials);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].path, "orifice.point");
  EXPECT_EQ(ds[0].loc.line, 4);
  EXPECT_NE(ds[0].message.find("cannot reach the fulcrum"), std::string::npos);
  EXPECT_NE(ds[0].message.find("is 0.35 m from W at trial 'a''s start"), std::string::npos) << ds[0].message;
  // exactly at the tip (|A - W| = L) is refused too: the shaft would end at A
  EXPECT_EQ(errors(kHead + "orifice: {type: fulcrum, point: [0.25, 0.30, -0.30]}\n" + trials).size(), 1u);
}

TEST(OrificeReach, AShorterInstrumentOrAStartOffsetCanLoseTheFulcrum) {
  // the default A is 0.20 m from W: a 0.15 m instrument misses it; the error sits at
  // orifice.type, the point being the type's default
  auto ds = errors(kHead + "instrument: {length: 0.15, com_distance: 0.07}\norifice:\n  type: fulcrum\n"
                           "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n");
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].loc.line, 4);
  EXPECT_EQ(ds[0].path, "orifice.point");
  // A 0.28 m from W0: reachable from W0, not from W0 - 0.03 y
  const std::string orifice = "orifice: {type: fulcrum, point: [0.25, 0.28, -0.30]}\n";
  EXPECT_TRUE(errors(kHead + orifice + "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n").empty());
  ds = errors(kHead + orifice +
              "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n  - {name: back, delta_T: [0.01, 0, 0], "
              "start_offset: [0, -0.03, 0]}\n");
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_NE(ds[0].message.find("trial 'back'"), std::string::npos) << ds[0].message;
}

TEST(OrificeReach, TheTipMustBePastTheChannelEntry) {
  const std::string trials = "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n";
  EXPECT_TRUE(errors(kHead + "orifice: {type: foam}\n" + trials).empty());
  EXPECT_TRUE(errors(kHead + "orifice: {type: rectal}\n" + trials).empty());
  // the band's face 5 cm beyond the tip
  auto ds = errors(kHead + "orifice:\n  type: foam\n  point: [0.25, 0.35, -0.30]\n" + trials);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].path, "orifice.point");
  EXPECT_EQ(ds[0].loc.line, 4);
  EXPECT_NE(ds[0].message.find("not past the channel entry"), std::string::npos);
  EXPECT_NE(ds[0].message.find("is 0.05"), std::string::npos) << ds[0].message;
  // the channel turned round: the tip is behind its entry
  ds = errors(kHead + "orifice: {type: rectal, axis: [0, -1, 0]}\n" + trials);
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(ds[0].path, "orifice.point");
}

TEST(OrificeReach, EveryShippedScenePasses) {
  for (const char* f : {"scenes/orifices/fulcrum.yaml", "scenes/orifices/foam.yaml", "scenes/orifices/rectal.yaml",
                        "scenes/paper/experiment.yaml", "scenes/tracking/breathing.yaml"})
    EXPECT_NO_THROW((void)parse_scene(read_scene_file(std::string(KEYHOLE_SOURCE_DIR) + "/" + f),
                                      std::string(KEYHOLE_SOURCE_DIR) + "/" + f, {}, nullptr))
        << f;
}

}  // namespace
// ---- keys a kind does not use with the others --------------------------------------

TEST(UnusedKeys, TheDampedSolversKeysAreRefusedWithTheQuasiStaticOne) {
  const std::string trials = "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n";
  const auto e = errors(kHead + "orifice:\n  type: foam\n  network:\n    solver: quasi_static\n"
                                "    contact_stiffness: 4000\n    friction: 0.2\n" + trials);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].path, "orifice.network.contact_stiffness");
  EXPECT_EQ(e[0].loc.line, 6);
  EXPECT_NE(e[0].message.find("solver = quasi_static"), std::string::npos) << e[0].message;
  // the same key with the damped solver, and with an override that picks the solver
  EXPECT_TRUE(errors(kHead + "orifice:\n  type: foam\n  network: {contact_stiffness: 4000}\n" + trials).empty());
  const auto o = errors(kHead + "orifice:\n  type: foam\n  network: {contact_stiffness: 4000}\n" + trials,
                        {"orifice.network.solver=quasi_static"});
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].path, "orifice.network.contact_stiffness");
}

TEST(UnusedKeys, APronySeriesIsTheQuasiStaticSolversAndReplacesTheOneArm) {
  const std::string head = kHead + "orifice:\n  type: foam\n  network:\n";
  const std::string trials = "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n";
  const auto path_of = [](const std::vector<Diagnostic>& e) { return e.empty() ? std::string("(none)") : e[0].path; };
  // the damped solver's springs are standard linear solids
  auto e = errors(head + "    relaxation_weights: [0.2]\n    relaxation_times: [2]\n" + trials);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(path_of(e), "orifice.network.relaxation_weights");
  EXPECT_NE(e[0].message.find("quasi_static only"), std::string::npos) << e[0].message;
  // with the quasi-static one: taken, and the one arm's keys refused beside it
  const std::string qs = head + "    solver: quasi_static\n";
  EXPECT_TRUE(errors(qs + "    relaxation_weights: [0.2, 0.3]\n    relaxation_times: [2, 20]\n" + trials).empty());
  e = errors(qs + "    relaxation_weights: [0.2]\n    relaxation_times: [2]\n    creep_time: 3\n" + trials);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].path, "orifice.network.creep_time");
  EXPECT_EQ(e[0].loc.line, 8);
  // a time per weight, weights summing below 1, times increasing
  e = errors(qs + "    relaxation_weights: [0.2, 0.3]\n    relaxation_times: [2]\n" + trials);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NE(e[0].message.find("one time per weight"), std::string::npos) << e[0].message;
  e = errors(qs + "    relaxation_weights: [0.6, 0.5]\n    relaxation_times: [2, 20]\n" + trials);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NE(e[0].message.find("sum to less than 1"), std::string::npos) << e[0].message;
  e = errors(qs + "    relaxation_weights: [0.2, 0.3]\n    relaxation_times: [20, 2]\n" + trials);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].path, "orifice.network.relaxation_times.1");
}

}  // namespace keyhole
