// What the controller is told, by role (the tip's tracker, the target's image, the
// joint encoders), one kind per file: sampled.cpp (a position sampled, delayed, noisy,
// lost and held in between), quantized.cpp (the encoders' quantum). scene/sensors.def
// lists them. Each kind declares its keys (the parser, the resolved scene and the
// reference walk them), the roles it can fill, its checks, its reading and what it
// draws (a field of view). Plain code: a reading allocates nothing. The noise of a
// sample is a pure function of (scene seed, trial, stream, sample index), so outputs do
// not depend on how trials are spread over threads.
#pragma once

#include <any>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::sensor {

// ---- counter-based noise ----------------------------------------------------------

// a hash of the key, no state; streams keep sensors apart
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

enum NoiseStream : std::uint64_t { kStreamTip = 1, kStreamTarget = 2 };

// ---- roles -------------------------------------------------------------------------

enum class Role { tip, target, encoders };
inline constexpr Role kRoles[] = {Role::tip, Role::target, Role::encoders};
const char* to_string(Role r);  // the key under sensors:
SensorConfig& of(SensorsConfig& s, Role r);
const SensorConfig& of(const SensorsConfig& s, Role r);

// The field of view about the tip, in the probe frame: a box of half-widths, or a cone
// with its apex at the tip (the target's image reports nothing outside it). What the
// page and the in-view test read.
enum class FovShape { none, box, cone };
struct FieldOfView {
  FovShape shape = FovShape::none;
  Vec3 half_size = Vec3::Zero();  // m, box half-widths along the probe frame's axes
  Vec3 axis = Vec3(0, 0, 1);      // unit, cone axis in the probe frame
  double half_angle_rad = 0.0;    // cone, (0, pi/2]
  double range = 0.0;             // m, cone: the farthest depth seen along the axis
};
// Whether p (m, in the probe frame, relative to the tip) is in view; true for none.
bool in_view(const FieldOfView& f, const Vec3& p);

// What a position sensor's reading holds, whatever its kind.
struct PositionOut {
  Vec3 held = Vec3::Zero();  // the last sample, held in between
  bool seen = true;          // the last sample taken found its truth in view
  std::int64_t dropped = 0;  // samples lost
  double period_s = 0.0;     // s between samples
};

class Kind {
 public:
  virtual ~Kind() = default;
  virtual std::span<const ParamSpec> params() const = 0;
  virtual const char* summary() const = 0;  // the reference's row for its type
  virtual bool fills(Role) const = 0;
  // why `key` (a map's field as `map.field`) may not be written for `role`, or null
  virtual const char* refuses(Role, std::string_view) const { return nullptr; }
  // defaults that come from the scene, once the keys are read (a cone's axis: the
  // instrument's)
  virtual void finish(const Scene&, SensorConfig&) const {}
  // what its keys must satisfy together and with the scene, at `at` (sensors.tip)
  virtual void check(const Scene&, Role, const SensorConfig&, const std::string&, std::vector<KeyProblem>&) const {}
  // whether the resolved scene writes `key` (`map.field`; a map: whether it is written)
  virtual bool writes(const SensorConfig&, std::string_view) const { return true; }
  // the target's image: whether it reports target - T in the probe's frame (the
  // controller then knows only that error), and its field of view there
  virtual bool probe_frame(const SensorConfig&) const { return false; }
  virtual FieldOfView field_of_view(const SensorConfig&) const { return {}; }
  // its reading's own data and state, built once a trial from the config
  virtual std::any build(const SensorConfig&, double, const NoiseKey&) const { return {}; }
  // a position (tip, target): the first reading at step k0 with the truth x0, then the
  // reading at step k with the truth x at k
  virtual void start(std::any&, PositionOut&, std::int64_t, const Vec3&) const {}
  virtual void read(std::any&, PositionOut&, std::int64_t, const Vec3&) const {}
  // the joints (encoders): the six angles q (rad) as read, in place
  virtual void joints(const std::any&, std::span<double>) const {}
};

const Kind& kind_of(SensorType type);
// The kind `role` takes when the scene names none.
SensorType default_type(Role role);

// `type` at its kind's defaults, enabled.
SensorConfig config(SensorType type);
// The values the kind reads: the config's, or its defaults where they were written for
// another kind.
ParamValues values_of(const SensorConfig& c);
// Keys by name (`map.field` for a map's; tests, tools): std::invalid_argument for a key
// the kind lacks.
double number(const SensorConfig& c, std::string_view key);
Vec3 vec3(const SensorConfig& c, std::string_view key);
void set(SensorConfig& c, std::string_view key, double v);
void set(SensorConfig& c, std::string_view key, const Vec3& v);
// A choice key by the name written (`fov.shape`, "box"): std::invalid_argument for
// another name.
void set(SensorConfig& c, std::string_view key, std::string_view choice);

// The target's image reports in the probe's frame (enabled, and its kind says so).
bool probe_image(const SensorsConfig& s);
// The image's field of view (none unless it is in the probe's frame).
FieldOfView field_of_view(const SensorsConfig& s);

// Each written role's kind's checks, and the rules across roles.
void check(const Scene& s, std::vector<KeyProblem>& out);

// One role's sensor as a trial holds it: its kind and its reading's state. Built with
// a disabled config it reads nothing (the truth passes through the stages).
class Reader {
 public:
  Reader() = default;
  Reader(const SensorConfig& c, double dt, const NoiseKey& key);
  // a position: the first reading at step k0 with the truth x0 (the history starts
  // full of x0), then the reading at step k with the truth x at k
  void start(std::int64_t k0, const Vec3& x0) { kind_->start(state_, out_, k0, x0); }
  const Vec3& read(std::int64_t k, const Vec3& x) {
    kind_->read(state_, out_, k, x);
    return out_.held;
  }
  const Vec3& held() const { return out_.held; }
  bool seen() const { return out_.seen; }
  std::int64_t dropped() const { return out_.dropped; }
  double period_s() const { return out_.period_s; }
  // the joints as read, in place
  void joints(std::span<double> q) const { kind_->joints(state_, q); }

 private:
  const Kind* kind_ = &kind_of(SensorType::sampled);
  std::any state_;
  PositionOut out_;
};

}  // namespace keyhole::sensor
