// The pieces behind run.json, scene.resolved.yaml, shards and merge: SHA-256 against
// its published test vectors, the split of the work units, the results file of a
// shard, and the resolved scene read back to the same scene.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "io/outputs.hpp"
#include "io/results_file.hpp"
#include "io/scene_file.hpp"
#include "io/sha256.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"
#include "sim/units.hpp"

namespace keyhole::testing {
namespace {

std::string scene_path(const std::string& rel) { return std::string(KEYHOLE_SOURCE_DIR) + "/" + rel; }

TEST(Sha256, PublishedTestVectors) {
  // FIPS 180-2, appendix B
  EXPECT_EQ(io::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(io::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(io::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  const std::string million(1000000, 'a');
  EXPECT_EQ(io::sha256_hex(million), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Units, EveryUnitInExactlyOneShardAndSharesDifferByAtMostOne) {
  Scene a = default_scene(), b = default_scene();
  a.trials.resize(17);
  b.trials.resize(6);
  const auto units = sim::work_units({&a, &b});
  ASSERT_EQ(units.size(), 23u);
  EXPECT_EQ(units[16].variant, 0u);
  EXPECT_EQ(units[16].trial, 16u);
  EXPECT_EQ(units[17].variant, 1u);
  EXPECT_EQ(units[17].trial, 0u);
  for (int n = 1; n <= 30; ++n) {
    std::vector<int> owners(units.size(), 0);
    std::size_t lo = units.size(), hi = 0;
    for (int k = 1; k <= n; ++k) {
      std::size_t count = 0;
      for (std::size_t i = 0; i < units.size(); ++i)
        if (sim::in_shard(i, {k, n})) {
          ++owners[i];
          ++count;
        }
      lo = std::min(lo, count);
      hi = std::max(hi, count);
    }
    for (int o : owners) EXPECT_EQ(o, 1) << "N = " << n;
    EXPECT_LE(hi - lo, 1u) << "N = " << n;
  }
}

TEST(Units, ParseShard) {
  sim::ShardSpec s;
  std::string why;
  ASSERT_TRUE(sim::parse_shard("3/8", s, why));
  EXPECT_EQ(s.k, 3);
  EXPECT_EQ(s.n, 8);
  for (const char* bad : {"0/4", "5/4", "1/0", "a/b", "1/2/3", "3", "", "-1/4", "1/100001", " 1/2"})
    EXPECT_FALSE(sim::parse_shard(bad, s, why)) << bad;
  EXPECT_FALSE(sim::parse_shard("5/4", s, why));
  EXPECT_NE(why.find("K must be within [1, N] = [1, 4]"), std::string::npos) << why;
}

TEST(Units, SelectTrialsKeepsSceneOrderAndNamesTheUnknown) {
  Scene s = load_scene(scene_path("scenes/paper/fig07.yaml"));
  std::string why;
  Scene t = s;
  ASSERT_TRUE(sim::select_trials(t, {"tip", "wrist", "tip"}, why));
  ASSERT_EQ(t.trials.size(), 2u);
  EXPECT_EQ(t.trials[0].name, "wrist");
  EXPECT_FALSE(sim::select_trials(s, {"nope"}, why));
  EXPECT_EQ(why, "no trial named 'nope' in scene 'fig07' (trials: wrist, tip)");
}

// A real trial with every optional part: probes at the start and during the trial,
// and a capture for a snapshot.
sim::TrialResult probed_trial() {
  Scene s = load_scene(scene_path("scenes/orifices/fulcrum.yaml"),
                       {"time.duration=0.2", "time.settle=0.05", "output.probe_dt=0.1", "output.probe_hold=0.02"});
  s.render.enabled = true;
  s.render.times = {0.1};
  const sim::WorldModel m = sim::build_model(s);
  return sim::run_trial(m, m.scene.trials.front());
}

TEST(ResultsFile, RoundTripIsExactAndGivesTheSameSummary) {
  const sim::TrialResult r = probed_trial();
  ASSERT_TRUE(r.probe_start && r.probe_final);
  ASSERT_FALSE(r.captures.empty());
  ASSERT_FALSE(r.log.empty());
  const std::string bytes = io::encode_result(r);
  const sim::TrialResult back = io::decode_result(bytes, "t");
  EXPECT_EQ(io::encode_result(back), bytes);
  EXPECT_EQ(back.name, r.name);
  EXPECT_EQ(back.log.size(), r.log.size());
  EXPECT_EQ(back.log.back().J_p, r.log.back().J_p);
  EXPECT_EQ(back.log.back().q, r.log.back().q);
  EXPECT_EQ(back.captures.front().nodes.size(), r.captures.front().nodes.size());
  EXPECT_EQ(back.metrics.convergence_at, r.metrics.convergence_at);
  const Scene s = load_scene(scene_path("scenes/orifices/fulcrum.yaml"), {"time.duration=0.2"});
  EXPECT_EQ(io::summary_json(s, {back}), io::summary_json(s, {r}));
  EXPECT_EQ(io::trial_csv(back), io::trial_csv(r));
}

TEST(ResultsFile, RoundTripKeepsTheMeasurementsAndTheTrackingMetrics) {
  // a trial with sensors and a moving target: its samples carry W_m, T_m and the true
  // target X, its result the tracking block, and a shard's results file all of them
  const Scene s = load_scene(scene_path("scenes/tracking/breathing.yaml"), {"time.duration=2"});
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, m.scene.trials.front());
  ASSERT_TRUE(r.measured);
  ASSERT_TRUE(r.tracking.has_value());
  ASSERT_FALSE(r.log.empty());
  double moved = 0.0;  // the target moves
  for (const sim::Sample& k : r.log) moved = std::max(moved, (k.X - r.log.front().X).norm());
  ASSERT_GT(moved, 0.0);
  const std::string bytes = io::encode_result(r);
  const sim::TrialResult back = io::decode_result(bytes, "t");
  EXPECT_EQ(io::encode_result(back), bytes);
  EXPECT_EQ(back.log.back().W_m, r.log.back().W_m);
  EXPECT_EQ(back.log.back().T_m, r.log.back().T_m);
  EXPECT_EQ(back.log.back().X, r.log.back().X);
  ASSERT_TRUE(back.tracking.has_value());
  EXPECT_EQ(back.tracking->rms_error, r.tracking->rms_error);
  EXPECT_EQ(back.tracking->mean_lag, r.tracking->mean_lag);
  EXPECT_EQ(io::summary_json(m.scene, {back}), io::summary_json(m.scene, {r}));
  EXPECT_EQ(io::trial_csv(back), io::trial_csv(r));
  // the time out of the image's view, absent without a field of view, kept when there
  EXPECT_FALSE(back.time_out_of_view);
  sim::TrialResult viewed = r;
  viewed.time_out_of_view = 1.25;
  EXPECT_EQ(io::decode_result(io::encode_result(viewed), "t").time_out_of_view, viewed.time_out_of_view);
}

TEST(ResultsFile, RefusesShortForeignAndLaterFiles) {
  const std::string bytes = io::encode_result(probed_trial());
  const auto why = [](const std::string& b) {
    try {
      (void)io::decode_result(b, "f.bin");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(why(bytes.substr(0, bytes.size() - 1)), "f.bin: truncated");
  EXPECT_EQ(why(bytes + "x"), "f.bin: damaged (trailing bytes)");
  EXPECT_EQ(why("not a results file at all"), "f.bin: not a keyhole results file");
  std::string later = bytes;
  later[8] = static_cast<char>(io::kResultsFormat + 1);
  EXPECT_EQ(why(later), "f.bin: results format " + std::to_string(io::kResultsFormat + 1) +
                            ", this keyhole reads format " + std::to_string(io::kResultsFormat));
}

// Every shipped scene: its resolved YAML reads back to a scene whose resolved YAML
// is the same text, with the same trials, bit for bit.
TEST(ResolvedScene, ReadsBackToTheSameScene) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  for (const auto& dir : {"scenes/paper", "scenes/orifices"})
    for (const auto& e : fs::directory_iterator(scene_path(dir))) files.push_back(e.path().string());
  ASSERT_GE(files.size(), 8u);
  for (const std::string& f : files) {
    SCOPED_TRACE(f);
    const Scene s = load_scene(f, {"seed=7", "controller.broyden.alpha=0.3"});
    const std::string y = resolved_yaml_render(s);
    const Scene back = parse_scene(y, "resolved.yaml");
    EXPECT_EQ(resolved_yaml_render(back), y);
    EXPECT_EQ(back.name, s.name);
    EXPECT_EQ(back.seed, 7u);
    EXPECT_EQ(back.controller.broyden.alpha, 0.3);
    EXPECT_EQ(back.settle, s.settle);
    EXPECT_EQ(back.log_dt, s.log_dt);
    EXPECT_EQ(back.orifice.axis, s.orifice.axis);
    EXPECT_EQ(back.instrument.axis, s.instrument.axis);
    EXPECT_EQ(back.orifice.records.size(), s.orifice.records.size());
    ASSERT_EQ(back.trials.size(), s.trials.size());
    for (std::size_t i = 0; i < s.trials.size(); ++i) {
      EXPECT_EQ(back.trials[i].name, s.trials[i].name);
      EXPECT_EQ(back.trials[i].delta_T, s.trials[i].delta_T);
      EXPECT_EQ(back.trials[i].start_offset, s.trials[i].start_offset);
      EXPECT_EQ(back.trials[i].controller.J_hat0, s.trials[i].controller.J_hat0);
      EXPECT_EQ(back.trials[i].controller.type, s.trials[i].controller.type);
    }
  }
}

TEST(ResolvedScene, AnAxisNotOfUnitLengthStaysTheSameAxis) {
  // normalised once by the parser; read back, it must not move by an ulp
  const Scene s = load_scene(scene_path("scenes/paper/fig07.yaml"),
                             {"orifice.axis=[0.3, 1.7, -0.2]", "instrument.axis=[0.1, 0.2, 3]"});
  const Scene back = parse_scene(resolved_yaml_render(s), "r.yaml");
  EXPECT_EQ(back.orifice.axis, s.orifice.axis);
  EXPECT_EQ(back.instrument.axis, s.instrument.axis);
}

}  // namespace
}  // namespace keyhole::testing
