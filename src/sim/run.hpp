// Running every trial of a scene, in parallel when asked. Each trial builds its own
// state from the shared immutable model, and results land in trial order, so the
// outputs do not depend on the thread count.
#pragma once

#include <functional>
#include <vector>

#include "sim/trial.hpp"

namespace keyhole::sim {

// Called after each trial ends, from the worker thread that ran it (serialised).
using Progress = std::function<void(std::size_t done, std::size_t total)>;

std::vector<TrialResult> run_scene(const WorldModel& model, int threads = 1,
                                   const Progress& progress = {});

}  // namespace keyhole::sim
