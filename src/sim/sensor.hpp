// Sensors between the truth and the controller: a counter-based noise generator, and
// a sampled, delayed, noisy position sensor with zero-order hold. The noise of a
// sample is a pure function of (scene seed, trial, stream, sample index), so outputs
// do not depend on how trials are spread over threads.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "scene/scene.hpp"

namespace keyhole::sim {

// Counter-based: a hash of the key, no state. Streams keep sensors apart.
struct NoiseKey {
  std::uint64_t seed = 0;
  std::uint64_t trial = 0;
  std::uint64_t stream = 0;
};
// uniform in (0, 1), from the 64-bit hash of (key, sample, draw)
double noise_uniform(const NoiseKey& k, std::uint64_t sample, std::uint64_t draw);
// standard normal (Box-Muller on two uniforms of the same sample)
double noise_normal(const NoiseKey& k, std::uint64_t sample, std::uint64_t axis);

// The trial's part of the key: its campaign index (the same noise for every
// controller on the same start, common random numbers) or a hash of its name.
std::uint64_t noise_trial_id(const TrialConfig& t);

// Whether a point p (m, in the probe frame, relative to the tip) is in the field of
// view; true for FovShape::none.
bool in_view(const FovConfig& f, const Eigen::Vector3d& p);

enum NoiseStream : std::uint64_t { kStreamTip = 1, kStreamTarget = 2 };

// A position sensor read every control step k (dt): it takes a sample every `period`
// steps of the truth `latency` steps old, adds noise, may drop it, and holds the last
// sample in between (zero-order hold). A sample whose truth is outside the field of
// view is no sample (the last one is held, seen() turns false). The history buffer
// is sized once.
class PositionSensor {
 public:
  PositionSensor() = default;
  PositionSensor(const SensorConfig& c, double dt, const NoiseKey& key);
  // The first reading at step k0 with the truth x0; the history starts full of x0.
  void start(std::int64_t k0, const Eigen::Vector3d& x0);
  // The reading at step k with the truth x at k.
  const Eigen::Vector3d& read(std::int64_t k, const Eigen::Vector3d& x);
  const Eigen::Vector3d& held() const { return held_; }
  // false while the last sample taken found its truth outside the field of view (the
  // held value is then the last one seen)
  bool seen() const { return seen_; }
  std::int64_t dropped() const { return dropped_; }
  double period_s() const { return static_cast<double>(period_) * dt_; }

 private:
  std::int64_t period_ = 1, latency_ = 0;
  double dt_ = 1e-3;
  double sd_ = 0.0, dropout_ = 0.0;
  FovConfig fov_;
  bool seen_ = true;
  NoiseKey key_;
  std::vector<Eigen::Vector3d> history_;  // ring of the last latency + 1 truths
  std::int64_t k0_ = 0;
  Eigen::Vector3d held_ = Eigen::Vector3d::Zero();
  std::int64_t dropped_ = 0;
};

}  // namespace keyhole::sim
