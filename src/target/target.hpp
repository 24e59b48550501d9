// The target's motion about T0 + delta_T (m, robot frame), one kind per file: static.cpp,
// path.cpp, sine.cpp, tissue.cpp, each with its keys (the parser, the resolved scene
// and the reference walk them), its checks, and its offset and velocity in time.
// scene/targets.def lists them. Pure math: the tissue kind's point reads the tissue's
// nodes as the trial hands them over.
#pragma once

#include <any>
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::orifice {
struct OrificeModel;
}

namespace keyhole::target {

// A material point of the spring network (a tissue target): tied to the `nodes`
// network nodes nearest to it, it moves by the inverse-distance weighted mean of their
// displacements since it was tied. Fixed-size: reading it allocates nothing.
class TissuePoint {
 public:
  static constexpr int kMaxNodes = 16;
  TissuePoint() = default;
  // ties the point p (m) to the k nodes nearest to it at the positions x (m)
  TissuePoint(std::span<const Vec3> x, const Vec3& p, int k);
  // ties it to the given nodes with the given weights (an element's, summing to 1)
  TissuePoint(std::span<const Vec3> x, std::span<const int> nodes, std::span<const double> weights);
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

class Kind {
 public:
  virtual ~Kind() = default;
  virtual std::span<const ParamSpec> params() const = 0;
  virtual const char* summary() const = 0;  // the reference's row for target.type
  // what its keys must satisfy together and with the scene, the target sitting at
  // `path` (target, trials.2.target), on a scene read without errors
  virtual void check(const Scene&, const TargetConfig&, const std::string&, std::vector<KeyProblem>&) const {}
  virtual bool moves() const { return true; }
  // its motion's own data, from the config
  virtual std::any build(const TargetConfig&) const { return {}; }
  virtual Vec3 offset(const std::any&, double) const { return Vec3::Zero(); }   // m, from T0 + delta_T
  virtual Vec3 velocity(const std::any&, double) const { return Vec3::Zero(); } // m/s
  // a material point of the tissue: tied at t = 0 to the tissue's nodes, `center`
  // the target's place then (the trial moves it by the point's displacement)
  virtual bool follows_tissue() const { return false; }
  virtual TissuePoint tie(const TargetConfig&, const orifice::OrificeModel&, std::span<const Vec3>,
                          const Vec3&) const {
    return {};
  }
};

const Kind& kind_of(TargetType type);

// `type` at its kind's defaults.
TargetConfig config(TargetType type);
// The values and lists the kind reads: the config's, or its defaults where they were
// written for another list.
ParamValues values_of(const TargetConfig& g);
// Keys by name (tests, tools): std::invalid_argument for a key the kind lacks.
double number(const TargetConfig& g, std::string_view key);
Vec3 vec3(const TargetConfig& g, std::string_view key);
void set(TargetConfig& g, std::string_view key, double v);
void set(TargetConfig& g, std::string_view key, const Vec3& v);
const std::vector<double>& list(const TargetConfig& g, std::string_view key);
std::vector<Vec3> points(const TargetConfig& g, std::string_view key);
void set_list(TargetConfig& g, std::string_view key, const std::vector<double>& items);
void set_points(TargetConfig& g, std::string_view key, const std::vector<Vec3>& items);

// A target's motion in time, from its config (built once a trial; reading it
// allocates nothing).
class TargetMotion {
 public:
  TargetMotion() = default;
  explicit TargetMotion(const TargetConfig& c) : kind_(&kind_of(c.type)), model_(kind_->build(c)) {}
  bool moves() const { return kind_->moves(); }
  Vec3 offset(double t) const { return kind_->offset(model_, t); }    // m, from T0 + delta_T
  Vec3 velocity(double t) const { return kind_->velocity(model_, t); }  // m/s

 private:
  const Kind* kind_ = &kind_of(TargetType::static_target);
  std::any model_;
};

}  // namespace keyhole::target
