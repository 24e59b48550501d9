// The work of a run as one list of units, a unit being one trial of one variant (a
// scene without `sweep:` is one variant). Built from the resolved scenes alone, so
// `keyhole run`, `--shard K/N`, `keyhole merge` and the statistics all see the same
// list in the same order.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::sim {

struct WorkUnit {
  std::size_t variant = 0;  // index into the run's variants
  std::size_t trial = 0;    // index into that variant's Scene::trials
};

// Every trial of every variant, variant by variant, trials in scene order.
std::vector<WorkUnit> work_units(const std::vector<const Scene*>& variants);

// 1/N of the units: shard K (1..N) takes units K-1, K-1+N, K-1+2N, ... so that
// every shard gets a like share of each controller group and of each variant.
struct ShardSpec {
  int k = 1, n = 1;
  bool whole() const { return n == 1; }
};
bool in_shard(std::size_t unit_index, const ShardSpec& shard);
// "K/N" with 1 <= K <= N <= 100000; false (and `why`) otherwise.
bool parse_shard(const std::string& text, ShardSpec& out, std::string& why);

}  // namespace keyhole::sim

namespace keyhole::sim {

// Keeps only the trials named (in scene order, each once); false (and `why`, naming
// the scene's trials) when a name is not one of the scene's.
bool select_trials(Scene& scene, const std::vector<std::string>& names, std::string& why);

}  // namespace keyhole::sim

namespace keyhole::sim {

// What a run does: its variants (the scene, or each variant of its sweep) with the
// trial choice applied, the folder of each inside the output ("" without a sweep,
// else variants/<dir>), and the work units over them.
struct RunPlan {
  std::vector<Scene> variants;
  std::vector<std::string> dirs;
  std::vector<WorkUnit> units;
};
// false (and `why`) when a chosen trial is not in some variant.
bool plan_run(const Scene& scene, const std::vector<std::string>& trials, RunPlan& out, std::string& why);

}  // namespace keyhole::sim
