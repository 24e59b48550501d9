// A target that moves (about T0 + delta_T), and the tracking metrics of a trial that
// follows it.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::sim {

class TargetMotion {
 public:
  TargetMotion() = default;
  explicit TargetMotion(const TargetConfig& c) : c_(c) {}
  bool moves() const { return c_.type != TargetType::static_target; }
  Vec3 offset(double t) const;    // m, from T0 + delta_T
  Vec3 velocity(double t) const;  // m/s

 private:
  TargetConfig c_;
};

// A material point of the spring network (a tissue target): tied to the `nodes`
// network nodes nearest to it, it moves by the inverse-distance weighted mean of their
// displacements since it was tied. Fixed-size: reading it allocates nothing.
class TissuePoint {
 public:
  static constexpr int kMaxNodes = 16;
  TissuePoint() = default;
  // ties the point p (m) to the k nodes nearest to it at the positions x (m)
  TissuePoint(std::span<const Vec3> x, const Vec3& p, int k);
  Vec3 displacement(std::span<const Vec3> x) const;  // m, since tied
  int count() const { return n_; }
  int node(int i) const { return index_[static_cast<std::size_t>(i)]; }
  double weight(int i) const { return weight_[static_cast<std::size_t>(i)]; }

 private:
  int n_ = 0;
  std::array<int, kMaxNodes> index_{};
  std::array<double, kMaxNodes> weight_{};
  std::array<Vec3, kMaxNodes> x0_{};
};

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
