// A sweep's table: one row per variant with its swept values and, per controller
// group, the censored median convergence time (stats.hpp), the converged count and
// the median final error, and the tracking metrics when the trials have them.
// io/sweep.hpp writes it (sweep.csv, sweep.json), plot/sweep_plot.hpp draws it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sim/result.hpp"
#include "sim/stats.hpp"

namespace keyhole::sim {

struct SweepCell {
  int trials = 0, converged = 0;
  CensoredMedian convergence;  // s; a trial that did not converge is censored at its duration
  CensoredMedian final_error;  // m, never censored
  std::optional<TrackingStats> tracking;  // when the group's trials have a moving or measured target
};

struct SweepRow {
  std::string dir;
  std::vector<std::optional<std::string>> values;  // per swept path (unset by this variant: empty)
  std::vector<SweepCell> groups;                   // per SweepTable::groups
};

struct SweepTable {
  std::vector<std::string> paths;
  std::vector<ControllerType> groups;  // every controller some variant runs, in enum order
  std::vector<bool> tracked;           // per group: some variant's cell has tracking metrics
  std::string metric;
  std::vector<SweepRow> rows;
};

// results[v]: variant v's trial results.
SweepTable sweep_table(const Scene& scene, const std::vector<std::vector<TrialResult>>& results);
// The sweep's metric for one cell; empty when not known (a censored median).
std::optional<double> sweep_metric(const SweepTable& t, const SweepCell& c);

}  // namespace keyhole::sim
