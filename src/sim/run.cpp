#include "sim/run.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>

namespace keyhole::sim {

std::vector<TrialResult> run_scene(const WorldModel& model, int threads, const Progress& progress) {
  const auto& trials = model.scene.trials;
  std::vector<TrialResult> results(trials.size());
  std::atomic<std::size_t> next{0};
  std::size_t finished = 0;
  std::mutex mu;
  std::exception_ptr failure;

  auto worker = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= trials.size()) return;
      try {
        results[i] = run_trial(model, trials[i]);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!failure) failure = std::current_exception();
        return;
      }
      std::lock_guard<std::mutex> lock(mu);
      ++finished;
      if (progress) progress(finished, trials.size());
    }
  };

  const int n = std::clamp<int>(threads, 1, static_cast<int>(std::max<std::size_t>(1, trials.size())));
  if (n == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < n; ++t) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  if (failure) std::rethrow_exception(failure);
  return results;
}

}  // namespace keyhole::sim
