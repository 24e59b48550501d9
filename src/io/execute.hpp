// One run of a scene with its outputs, as `keyhole run` does it: the work caps, the
// trials (all, chosen, or a shard's share), the output folder staged and committed
// whole. The command line and the Python package both call it, so the same scene
// gives the same files from either.
#pragma once

#include <atomic>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "scene/scene.hpp"
#include "sim/run.hpp"
#include "sim/units.hpp"

namespace keyhole::io {

// A bad choice of trials or shard (exit code 2 on the command line).
struct RunArgumentError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The caps on a run's total work (see docs/outputs.md): refused before anything runs.
struct WorkCaps {
  double max_steps = 1e9;
  double max_log_bytes = 2.0 * 1024 * 1024 * 1024;  // 2 GiB
};

// Throws SceneError (at time.duration, from the scene file or its --set) when the
// variants together pass a cap.
void check_work(const std::vector<Scene>& variants, const WorkCaps& caps, const std::string& scene_path,
                const std::vector<std::string>& sets);

// Throws SceneError at each planned trial whose controller is external: its commands
// come from a program (the Python package), not from the scene.
void check_runnable(const sim::RunPlan& plan);

struct RunRequest {
  std::string scene_path;               // as given (run.json, messages)
  std::vector<std::string> overrides;   // --set, as given
  std::vector<std::string> trials;      // --trial; empty: every trial
  std::string shard;                    // "K/N"; empty: the whole run
  std::string out;                      // as given; empty: out/<scene name>
  int threads = 1;
  WorkCaps caps;
  std::string writer = "keyhole run";   // run.json's writer
  const std::atomic<bool>* cancel = nullptr;
  sim::Progress progress;
  // when set, every row of unit i lands in (*every_row)[i] too (the files are the same)
  std::vector<std::vector<sim::Sample>>* every_row = nullptr;
};

struct RunReport {
  sim::RunPlan plan;
  std::optional<sim::ShardSpec> shard;
  std::vector<sim::WorkUnit> units;                  // those run
  std::vector<std::vector<sim::TrialResult>> results;  // per variant, in unit order
  std::size_t snapshots = 0;
  std::vector<std::string> warnings;
  std::string shown;  // the output folder as given (or out/<scene name>)
};

// Rows of each trial kept in memory for plots and snapshot trails (the CSVs get all).
inline constexpr std::size_t kKeptRows = 2000;

// Throws SceneError, RunArgumentError, OutputRefused (before anything runs or is
// written), and sim::Cancelled once `cancel` is set (the folder left as it was).
RunReport execute_run(const Scene& full, const RunRequest& req);

}  // namespace keyhole::io
