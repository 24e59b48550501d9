#include "sim/run.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

namespace keyhole::sim {

std::vector<TrialResult> run_units(const std::vector<const WorldModel*>& models,
                                   const std::vector<WorkUnit>& units, const RunOptions& opt) {
  std::vector<TrialResult> results(units.size());
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};  // a trial failed or was cancelled: start no more
  std::size_t finished = 0;
  std::mutex mu;
  std::exception_ptr failure;

  auto worker = [&] {
    for (;;) {
      if (stop.load() || (opt.cancel && opt.cancel->load())) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= units.size()) return;
      const WorldModel& model = *models[units[i].variant];
      try {
        std::unique_ptr<SampleSink> sink;
        if (opt.sink) {
          std::lock_guard<std::mutex> lock(mu);
          sink = opt.sink(i);
        }
        LogPolicy log;
        log.sink = sink.get();
        log.max_kept = opt.max_kept;
        results[i] = run_trial(model, model.scene.trials[units[i].trial], log, opt.cancel);
        if (sink && opt.close_sink) opt.close_sink(i, *sink);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!failure) failure = std::current_exception();
        stop = true;
        return;
      }
      std::lock_guard<std::mutex> lock(mu);
      ++finished;
      if (opt.progress) opt.progress(finished, units.size());
    }
  };

  const int n = std::clamp<int>(opt.threads, 1, static_cast<int>(std::max<std::size_t>(1, units.size())));
  if (n == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < n; ++t) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  if (opt.cancel && opt.cancel->load()) throw Cancelled{};
  if (failure) std::rethrow_exception(failure);
  return results;
}

std::vector<TrialResult> run_scene(const WorldModel& model, const RunOptions& opt) {
  return run_units({&model}, work_units({&model.scene}), opt);
}

std::vector<TrialResult> run_scene(const WorldModel& model, int threads, const Progress& progress) {
  RunOptions opt;
  opt.threads = threads;
  opt.progress = progress;
  return run_scene(model, opt);
}

WorkEstimate estimate_work(const Scene& s) {
  // as the trial counts them (Trial::settle, start_clock, measure_jacobian), in double
  // so that absurd scenes do not overflow
  const double n = static_cast<double>(s.trials.size());
  const double settle = s.settle > 0.0 ? std::max(1.0, std::round(s.settle / s.dt)) : 0.0;
  const double run = std::round(s.duration / s.dt);
  // the J measurement at t = 0, and one every output.probe_dt when probing
  const double probes = 1.0 + (s.probe_dt > 0.0 ? std::floor(s.duration / s.probe_dt) + 1.0 : 0.0);
  const double probe = probes * kProbeHolds * std::round(s.probe_hold / s.dt);
  const double log_every = std::max(1.0, std::round(s.log_dt / s.dt));
  WorkEstimate w;
  w.steps = n * (settle + probe + run);
  w.rows = n * (std::floor(run / log_every) + 2.0);
  return w;
}

}  // namespace keyhole::sim
