// The sensor kinds' table, their keys by name, the counter-based noise and the rules
// across roles.
#include "sensor/sensor.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "sensor/kinds.hpp"

namespace keyhole::sensor {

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

const char* to_string(Role r) {
  switch (r) {
    case Role::tip: return "tip";
    case Role::target: return "target";
    case Role::encoders: return "encoders";
  }
  return "?";
}

SensorConfig& of(SensorsConfig& s, Role r) {
  return r == Role::tip ? s.tip : r == Role::target ? s.target : s.encoders;
}
const SensorConfig& of(const SensorsConfig& s, Role r) {
  return r == Role::tip ? s.tip : r == Role::target ? s.target : s.encoders;
}

bool in_view(const FieldOfView& f, const Vec3& p) {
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

const Kind& kind_of(SensorType type) {
  switch (type) {
#define KEYHOLE_SENSOR(id, name, kind) \
  case SensorType::id: return detail::kind();
#include "scene/sensors.def"
#undef KEYHOLE_SENSOR
  }
  return detail::sampled_kind();
}

SensorType default_type(Role role) { return role == Role::encoders ? SensorType::quantized : SensorType::sampled; }

SensorConfig config(SensorType type) {
  SensorConfig c;
  c.enabled = true;
  c.type = type;
  c.values = param_defaults(kind_of(type).params());
  return c;
}

ParamValues values_of(const SensorConfig& c) { return values_for(c.values, kind_of(c.type).params()); }

double number(const SensorConfig& c, std::string_view key) {
  return param_number(values_of(c), kind_of(c.type).params(), key);
}
Vec3 vec3(const SensorConfig& c, std::string_view key) { return param_vec3(values_of(c), kind_of(c.type).params(), key); }
void set(SensorConfig& c, std::string_view key, double v) {
  c.values = values_of(c);
  set_param(c.values, kind_of(c.type).params(), key, v);
  mark_written(c.values, kind_of(c.type).params(), key);
}
void set(SensorConfig& c, std::string_view key, const Vec3& v) {
  c.values = values_of(c);
  set_param(c.values, kind_of(c.type).params(), key, v);
  mark_written(c.values, kind_of(c.type).params(), key);
}
void set(SensorConfig& c, std::string_view key, std::string_view choice) {
  int slot = 0;
  const ParamSpec* p = param_find(kind_of(c.type).params(), key, slot);
  if (!p || p->type != ParamType::choice) throw std::invalid_argument("no choice '" + std::string(key) + "'");
  for (std::size_t i = 0; i < p->choice_count; ++i)
    if (choice == p->choices[i]) return set(c, key, static_cast<double>(i));
  throw std::invalid_argument("'" + std::string(key) + "' has no choice '" + std::string(choice) + "'");
}

bool probe_image(const SensorsConfig& s) { return s.target.enabled && kind_of(s.target.type).probe_frame(s.target); }

FieldOfView field_of_view(const SensorsConfig& s) {
  return probe_image(s) ? kind_of(s.target.type).field_of_view(s.target) : FieldOfView{};
}

void check(const Scene& s, std::vector<KeyProblem>& out) {
  for (Role r : kRoles) {
    const SensorConfig& c = of(s.sensors, r);
    if (c.enabled) kind_of(c.type).check(s, r, c, std::string("sensors.") + to_string(r), out);
  }
  // in the probe's frame the controller knows only the image error, not T
  if (s.sensors.tip.enabled && probe_image(s.sensors))
    out.push_back({{"sensors.tip"},
                   "with sensors.target.frame: probe the controller sees only the image error (target - T), not T: "
                   "no tip sensor",
                   {}});
}

Reader::Reader(const SensorConfig& c, double dt, const NoiseKey& key)
    : kind_(&kind_of(c.type)), state_(kind_->build(c, dt, key)) {}

}  // namespace keyhole::sensor
