// The tracking metrics of a trial that follows a moving target (target/target.hpp
// moves it).
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::sim {

struct TrackingResult {
  // s: the window starts at the first time the error is within metrics.tolerance
  // (null: never; the window is then the trial's second half)
  std::optional<double> from;
  double rms_error = 0.0;         // m, |target - T| over the window (truth)
  double max_error = 0.0;         // m
  double within_tolerance = 0.0;  // fraction of the window's samples
  // s, the lag that best explains the error as the target's own motion:
  // argmin_tau sum |e - tau v|^2 = sum e.v / sum v.v (null: the target stood still)
  std::optional<double> mean_lag;
};

class TrackingAccumulator {
 public:
  TrackingAccumulator() = default;
  TrackingAccumulator(double tolerance, double duration) : tol_(tolerance), half_(0.5 * duration) {}
  // one control sample: error e = target - T (m), the target's velocity v (m/s)
  void add(double t, const Vec3& e, const Vec3& v);
  TrackingResult result() const;

 private:
  struct Sums {
    double n = 0, within = 0, sq = 0, max = 0, ev = 0, vv = 0;
    void add(const Vec3& e, const Vec3& v, double tol);
  };
  double tol_ = 0.0, half_ = 0.0;
  std::optional<double> from_;
  Sums converged_, second_half_;
};

}  // namespace keyhole::sim
