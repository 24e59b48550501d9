// A sweep's table (sweep.csv, sweep.json): one row per variant with its swept values
// and, per controller group, the censored median convergence time (sim/stats), the
// converged count and the median final error, and the tracking metrics when the
// trials have them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sim/stats.hpp"

namespace keyhole::io {

struct SweepCell {
  int trials = 0, converged = 0;
  sim::CensoredMedian convergence;  // s; a trial that did not converge is censored at its duration
  sim::CensoredMedian final_error;  // m, never censored
  std::optional<sim::TrackingStats> tracking;  // when the group's trials have a moving or measured target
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
SweepTable sweep_table(const Scene& scene, const std::vector<std::vector<sim::TrialResult>>& results);
std::string sweep_csv(const SweepTable& t);
std::string sweep_json(const SweepTable& t);
// The sweep's metric for one cell; empty when not known (a censored median).
std::optional<double> sweep_metric(const SweepTable& t, const SweepCell& c);

}  // namespace keyhole::io
