// `keyhole merge OUT SHARD_DIR...`: the shard folders of one run (`keyhole run
// --shard K/N`, K = 1..N) put together into the outputs that one `keyhole run` would
// have written, byte for byte (run.json aside). Refused, with every problem named,
// when a shard is missing or given twice, when the shards come from different
// resolved scenes, trial choices or keyhole builds, or when a shard's files do not
// match the SHA-256 its run.json lists.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/outputs.hpp"

namespace keyhole::io {

// Exit 2: the shards cannot be merged (nothing written).
struct MergeRefused : std::runtime_error {
  explicit MergeRefused(std::vector<std::string> problems);
  std::vector<std::string> problems;
};

// A shard's own files beside its streamed CSVs: <rel>/results/<trial>.bin per trial.
void stage_shard_results(Staging& staging, const std::vector<sim::TrialResult>& results,
                         const std::string& rel = "");

// A sweep's sweep.csv, sweep.json and plots/sweep_*; returns warnings (no gnuplot).
std::vector<std::string> stage_sweep_table(Staging& staging, const Scene& scene,
                                           const std::vector<std::vector<sim::TrialResult>>& results,
                                           const std::string& gnuplot = "gnuplot");

struct MergeReport {
  std::string scene_name;
  std::size_t shards = 0, trials = 0;
  std::vector<std::string> warnings;  // e.g. no plotting tool
  std::size_t snapshots = 0;
};

// Checks the shards, then writes the merged outputs to `target` atomically
// (OutputRefused / MergeRefused / SceneError / std::runtime_error, as a run).
MergeReport merge_shards(const std::filesystem::path& target, const std::vector<std::string>& shard_dirs,
                         const OutputOptions& options = {});

}  // namespace keyhole::io
