#include "sim/sensor.hpp"

#include <cmath>
#include <numbers>

namespace keyhole::sim {

namespace {
// SplitMix64's finaliser (Steele, Lea & Flood, OOPSLA 2014): a bijective 64-bit mix
// whose output passes BigCrush as a counter-based generator
std::uint64_t mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
std::uint64_t hash(const NoiseKey& k, std::uint64_t sample, std::uint64_t draw) {
  constexpr std::uint64_t golden = 0x9e3779b97f4a7c15ULL;
  std::uint64_t h = mix(k.seed + golden);
  h = mix(h ^ (k.trial + golden));
  h = mix(h ^ (k.stream + golden));
  h = mix(h ^ (sample + golden));
  return mix(h ^ (draw + golden));
}
}  // namespace

double noise_uniform(const NoiseKey& k, std::uint64_t sample, std::uint64_t draw) {
  // the top 53 bits, offset by half a step: never 0 or 1
  return (static_cast<double>(hash(k, sample, draw) >> 11) + 0.5) * 0x1.0p-53;
}

double noise_normal(const NoiseKey& k, std::uint64_t sample, std::uint64_t axis) {
  const double u1 = noise_uniform(k, sample, 2 * axis);
  const double u2 = noise_uniform(k, sample, 2 * axis + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

std::uint64_t noise_trial_id(const TrialConfig& t) {
  if (t.campaign) return static_cast<std::uint64_t>(t.campaign->index);
  // FNV-1a of the name, with the top bit set so it never meets a campaign index
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : t.name) h = (h ^ c) * 0x100000001b3ULL;
  return h | (1ULL << 63);
}

bool in_view(const FovConfig& f, const Eigen::Vector3d& p) {
  switch (f.shape) {
    case FovShape::none: return true;
    case FovShape::box: return (p.cwiseAbs() - f.half_size).maxCoeff() <= 0.0;
    case FovShape::cone: {
      // apex at the tip: depth along the axis within (0, range], angle off it within
      const double depth = p.dot(f.axis);
      if (!(depth > 0.0) || depth > f.range) return false;
      return (p - depth * f.axis).norm() <= depth * std::tan(f.half_angle_rad);
    }
  }
  return true;
}

PositionSensor::PositionSensor(const SensorConfig& c, double dt, const NoiseKey& key)
    : dt_(dt), sd_(c.noise_sd), dropout_(c.dropout), fov_(c.fov), key_(key) {
  // validation made both whole numbers of steps
  period_ = c.rate_hz > 0.0 ? std::max<std::int64_t>(1, std::llround(1.0 / (c.rate_hz * dt))) : 1;
  latency_ = std::llround(c.latency_s / dt);
  history_.assign(static_cast<std::size_t>(latency_ + 1), Eigen::Vector3d::Zero());
}

void PositionSensor::start(std::int64_t k0, const Eigen::Vector3d& x0) {
  k0_ = k0;
  for (auto& h : history_) h = x0;
  held_ = x0;
  dropped_ = 0;
  seen_ = true;
  read(k0, x0);
}

const Eigen::Vector3d& PositionSensor::read(std::int64_t k, const Eigen::Vector3d& x) {
  const auto n = static_cast<std::int64_t>(history_.size());
  history_[static_cast<std::size_t>(((k % n) + n) % n)] = x;
  const std::int64_t i = k - k0_;
  if (i % period_ != 0) return held_;
  const auto sample = static_cast<std::uint64_t>(i / period_);
  if (dropout_ > 0.0 && noise_uniform(key_, sample, 6) < dropout_) {
    ++dropped_;
    return held_;
  }
  // the truth latency steps ago (before the start: the start's)
  const std::int64_t old = k - latency_;
  const Eigen::Vector3d& truth = history_[static_cast<std::size_t>(((old % n) + n) % n)];
  seen_ = in_view(fov_, truth);
  if (!seen_) return held_;
  held_ = truth;
  if (sd_ > 0.0)
    for (int a = 0; a < 3; ++a) held_[a] += sd_ * noise_normal(key_, sample, static_cast<std::uint64_t>(a));
  return held_;
}

}  // namespace keyhole::sim
