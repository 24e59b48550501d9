// The trial metrics of SPEC §7, accumulated over every control sample.
#pragma once

#include <optional>

#include "scene/scene.hpp"

namespace keyhole::sim {

struct MetricsResult {
  double final_error = 0.0;              // m
  std::optional<double> convergence_time;  // s
  double peak_error = 0.0;               // m
  double overshoot = 0.0;                // m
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
  double tol_ = 0.0;
  Vec3 T0_ = Vec3::Zero();
  Vec3 u_ = Vec3::Zero();   // unit direction of dT (zero when dT = 0)
  double dT_norm_ = 0.0;
  double peak_ = 0.0;
  double overshoot_ = 0.0;
  double last_error_ = 0.0;
  bool inside_ = false;       // e <= tol since `entered_`
  double entered_ = 0.0;
  bool any_ = false;
};

}  // namespace keyhole::sim
