// What watches a trial without changing its physics, called after each step (and at
// t = 0): the metrics and the tracking figures, the log's rows, the captures for
// drawing, the J probe. Their bookkeeping is kept apart from the trial's data; only
// the log may end a trial (a row that is not finite is never written).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "sim/metrics.hpp"
#include "sim/model.hpp"
#include "sim/target.hpp"
#include "sim/trial_data.hpp"

namespace keyhole::sim {

struct Observers {
  MetricsAccumulator metrics;
  TrackingAccumulator tracking;           // a moving or measured target only
  // the log: a row every log_every samples; result.log keeps rows with
  // rows % keep_every == 0 (or the latest, with policy.recent)
  LogPolicy policy;
  std::int64_t log_every = 1;
  std::int64_t rows = 0;                  // rows logged so far
  std::int64_t keep_every = 1;
  std::optional<Sample> unkept;           // the latest row not kept (kept at the end: the last row)
  std::vector<std::int64_t> capture_steps;  // sample indexes to capture, ascending
  std::size_t next_capture = 0;
  std::int64_t probe_every = 0;           // samples between probes, 0 = off
  std::optional<Probe> probe;             // the last J probed
  double probe_t = 0.0;                   // s, when
  std::int64_t out_of_view_steps = 0;     // steps that ended with the true target out of the fov
};

// Sets the observers up for a trial whose clock starts now (TrialData at t = 0).
void start_observers(const WorldModel& m, TrialData& d, Observers& o);
// The first instant's figures, row, capture and probe.
void observe_start(const std::shared_ptr<const WorldModel>& m, TrialData& d, Observers& o);
// After a step (`valid`: sense() found the new state usable): the tissue's peaks and
// the time over the force limit, the metrics, the probe, the row, the capture.
void observe_step(const std::shared_ptr<const WorldModel>& m, TrialData& d, Observers& o, bool valid);

// The current state as a capture (for drawing).
Capture capture_now(const WorldModel& m, const TrialData& d);
// The physics at this instant, for a restart or a probe.
Snapshot snapshot(const TrialData& d);
// The finishing touches of a result: the last row, the metrics, J_hat, the status.
void complete(const WorldModel& m, const TrialData& d, const Observers& o, TrialResult& r,
              const std::optional<Sample>& unkept);

}  // namespace keyhole::sim
