// keyhole merge of 1000 trials in 4 shards: reading and checking the shards (their
// run.json, the SHA-256 of every file), the results files, copying the trial CSVs,
// and writing summary.json and the plots' data and scripts (gnuplot's rendering is
// left out: it is the plotter's cost, the same as a run's).
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <filesystem>

#include "io/merge.hpp"
#include "io/record.hpp"
#include "io/scene_file.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"

namespace keyhole {
namespace {

namespace fs = std::filesystem;

constexpr int kShards = 4;

// A 1000-trial campaign of short trials on the jacobian plant, written as the 4 shard
// folders `keyhole run --shard K/4` writes.
struct Shards {
  fs::path root;
  std::vector<std::string> dirs;
  Shards() {
    root = fs::temp_directory_path() / ("keyhole-bench-merge-" + std::to_string(getpid()));
    fs::remove_all(root);
    fs::create_directories(root);
    const std::string text =
        "name: merge1000\nseed: 5\ntime: {duration: 0.1, dt: 0.002}\n"
        "output: {log_dt: 0.002, probe_hold: 0.02}\n"
        "campaign: {trials_per_controller: 500, controllers: [tip, adaptive], distance: 0.01}\n";
    const Scene s = parse_scene(text, "merge1000.yaml");
    const sim::WorldModel m = sim::build_model(s);
    // one real trial per controller, its result given to each trial of its group (the
    // merge's cost does not depend on the numbers)
    const sim::TrialResult tip = sim::run_trial(m, s.trials.front());
    const sim::TrialResult adaptive = sim::run_trial(m, s.trials.back());
    std::vector<sim::TrialResult> results;
    for (const TrialConfig& t : s.trials) {
      results.push_back(t.controller.type == ControllerType::tip ? tip : adaptive);
      results.back().name = t.name;
      results.back().campaign = t.campaign;
    }
    for (int k = 1; k <= kShards; ++k) {
      const fs::path dir = root / ("s" + std::to_string(k));
      io::Staging staging(dir);
      fs::create_directories(staging.dir() / "trials");
      std::vector<sim::TrialResult> mine;
      for (std::size_t i = 0; i < results.size(); ++i) {
        if (!sim::in_shard(i, {k, kShards})) continue;
        staging.write_file("trials/" + results[i].name + ".csv", io::trial_csv(results[i]));
        mine.push_back(results[i]);
      }
      io::stage_shard_results(staging, mine);
      staging.write_file(io::kResolvedName, resolved_yaml_render(s));
      io::RunInfo info;
      info.shard = sim::ShardSpec{k, kShards};
      info.units = mine.size();
      info.total_units = results.size();
      io::stage_run_record(staging, info);
      staging.commit();
      dirs.push_back(dir.string());
    }
  }
  ~Shards() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
};

void BM_merge_1000(benchmark::State& state) {
  const Shards shards;
  io::OutputOptions opts;
  opts.gnuplot.clear();
  std::size_t trials = 0;
  for (auto _ : state) {
    // into a new folder each time (replacing one adds the removal of the old output)
    state.PauseTiming();
    std::error_code ec;
    fs::remove_all(shards.root / "merged", ec);
    state.ResumeTiming();
    const io::MergeReport rep = io::merge_shards(shards.root / "merged", shards.dirs, opts);
    trials = rep.trials;
  }
  if (trials != 1000) state.SkipWithError("the merge did not hold 1000 trials");
  state.counters["trials"] = static_cast<double>(trials);
}

}  // namespace
}  // namespace keyhole

BENCHMARK(keyhole::BM_merge_1000)->Unit(benchmark::kMillisecond)->UseRealTime();
