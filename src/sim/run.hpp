// Running every trial of a scene, in parallel when asked. Each trial builds its own
// state from the shared immutable model, and results land in trial order, so the
// outputs do not depend on the thread count.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "sim/trial.hpp"
#include "sim/units.hpp"

namespace keyhole::sim {

// Called after each trial ends, from the worker thread that ran it (serialised).
using Progress = std::function<void(std::size_t done, std::size_t total)>;

struct RunOptions {
  int threads = 1;
  Progress progress;
  // polled every step; once set, run_scene throws Cancelled (after its threads stop)
  const std::atomic<bool>* cancel = nullptr;
  // the sink of unit (or trial) i's rows, made on the worker thread just before the trial runs
  // (none: rows stay in memory only); called serialised
  std::function<std::unique_ptr<SampleSink>(std::size_t i)> sink;
  // finishes trial i's sink after its trial ended (e.g. closes its file)
  std::function<void(std::size_t i, SampleSink&)> close_sink;
  // each TrialResult::log keeps at most about this many rows (0: every row)
  std::size_t max_kept = 0;
};

std::vector<TrialResult> run_scene(const WorldModel& model, const RunOptions& options);
// The units given (of models[unit.variant]); result i is units[i]'s.
std::vector<TrialResult> run_units(const std::vector<const WorldModel*>& models,
                                   const std::vector<WorkUnit>& units, const RunOptions& options);
std::vector<TrialResult> run_scene(const WorldModel& model, int threads = 1,
                                   const Progress& progress = {});

// The work a run of the scene asks for, before it runs (the total caps of `keyhole run`).
struct WorkEstimate {
  double steps = 0.0;  // physics steps: settling, the J-measurement holds and the trials
  double rows = 0.0;   // CSV rows over all trials
};
WorkEstimate estimate_work(const Scene& scene);

}  // namespace keyhole::sim
