// The trial metrics, accumulated over every control sample.
#pragma once

#include <array>
#include <optional>

#include "scene/scene.hpp"

namespace keyhole::sim {

// The thresholds the campaign statistics report convergence at (m), besides the
// trial's own `metrics.tolerance`.
inline constexpr std::array<double, 3> kConvergenceThresholds{0.5e-3, 1e-3, 2e-3};

struct MetricsResult {
  double final_error = 0.0;              // m
  std::optional<double> convergence_time;  // s
  double peak_error = 0.0;               // m
  double overshoot = 0.0;                // m
  // the first t after which e stays <= kConvergenceThresholds[i] to the end
  std::array<std::optional<double>, kConvergenceThresholds.size()> convergence_at;
};

class MetricsAccumulator {
 public:
  MetricsAccumulator() = default;
  MetricsAccumulator(double tolerance, const Vec3& T0, const Vec3& delta_T);
  // one control sample at time t (s) with tip T and target T_d (m)
  void add(double t, const Vec3& T, const Vec3& T_d);
  MetricsResult result() const;
  double last_error() const { return last_error_; }

 private:
  Vec3 T0_ = Vec3::Zero();
  Vec3 u_ = Vec3::Zero();   // unit direction of dT (zero when dT = 0)
  double dT_norm_ = 0.0;
  double peak_ = 0.0;
  double overshoot_ = 0.0;
  double last_error_ = 0.0;
  // one per threshold: the trial's tolerance, then kConvergenceThresholds
  std::array<double, 1 + kConvergenceThresholds.size()> thresholds_{};
  std::array<bool, 1 + kConvergenceThresholds.size()> inside_{};  // e <= threshold since entered_
  std::array<double, 1 + kConvergenceThresholds.size()> entered_{};
  bool any_ = false;
};

}  // namespace keyhole::sim
