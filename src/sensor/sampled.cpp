// A sampled position sensor, the tip's tracker or the target's image: every 1 / rate_hz
// it takes the truth latency_s old, adds Gaussian noise, may lose the sample, and holds
// the last one in between (zero-order hold). The target's image may report in the
// probe's frame (target - T, about the tip) with a field of view: a sample whose truth
// is outside it is no sample (the last one is held, and `seen` turns false).
#include <cmath>
#include <numbers>

#include "core/own.hpp"
#include "core/text.hpp"
#include "sensor/kinds.hpp"

namespace keyhole::sensor::detail {

namespace {

constexpr const char* kShapes[] = {"none", "box", "cone"};
constexpr const char* kFrames[] = {"robot", "probe"};

constexpr ParamSpec kFovKeys[] = {
    {.key = "shape", .type = ParamType::choice, .unit = "–", .lo = 0, .hi = 2, .lo_open = false, .def = {0},
     .doc = "a box of half-widths, or a cone with its apex at the tip (`none`: unlimited)",
     .choices = kShapes, .choice_count = 3, .default_doc = "required in `fov`"},
    {.key = "half_size", .type = ParamType::vec3, .unit = "m", .lo = 0, .hi = 1, .lo_open = true, .def = {0, 0, 0},
     .doc = "half-widths along the probe frame's axes", .note = "`box` only", .default_doc = "required for `box`"},
    {.key = "axis", .type = ParamType::vec3, .unit = "–", .lo = -1e3, .hi = 1e3, .lo_open = false, .def = {0, 0, 0},
     .doc = "the cone's axis in the probe frame (normalised)", .note = "non-zero; `cone` only",
     .default_doc = "the instrument's axis"},
    {.key = "half_angle_rad", .type = ParamType::number, .unit = "rad", .lo = 0, .hi = std::numbers::pi / 2,
     .lo_open = true, .def = {0}, .doc = "the cone's half-angle", .note = "`cone` only",
     .default_doc = "required for `cone`"},
    {.key = "range", .type = ParamType::number, .unit = "m", .lo = 0, .hi = 1, .lo_open = true, .def = {0},
     .doc = "the farthest depth seen along the axis", .note = "`cone` only", .default_doc = "required for `cone`"},
};

constexpr ParamSpec kKeys[] = {
    {.key = "rate_hz", .type = ParamType::number, .unit = "Hz", .lo = 0, .hi = 1e6, .lo_open = true, .def = {0},
     .doc = "sample rate (ultrasound: 20–60 Hz)", .note = "<= 1 / `time.dt`, 1 / (rate_hz dt) a whole number",
     .default_doc = "every control step"},
    {.key = "latency_s", .type = ParamType::number, .unit = "s", .lo = 0, .hi = 5, .lo_open = false, .def = {0},
     .doc = "how old each sample is", .note = "a whole number of `time.dt`"},
    {"noise_sd", ParamType::number, "m", 0, 0.1, false, {0},
     "Gaussian noise per axis, drawn from the seed (in the probe's frame with `frame: probe`)"},
    {.key = "dropout", .type = ParamType::number, .unit = "–", .lo = 0, .hi = 1, .lo_open = false, .def = {0},
     .doc = "probability that a sample is lost (the last one is held)", .hi_open = true},
    {.key = "frame", .type = ParamType::choice, .unit = "–", .lo = 0, .hi = 1, .lo_open = false, .def = {0},
     .doc = "`probe`: the image reports target − T in the probe's frame (link 6's axes, origin at the tip), and "
            "the controller knows only that error, not T",
     .note = "`sensors.target` only", .choices = kFrames, .choice_count = 2},
    {.key = "fov", .type = ParamType::map, .unit = "–", .lo = 0, .hi = 0, .lo_open = false, .def = {},
     .doc = "the field of view about the tip; outside it there is no sample and the controller holds",
     .note = "`sensors.target` with `frame: probe` only", .fields = kFovKeys, .field_count = std::size(kFovKeys),
     .default_doc = "unlimited"},
};

// the reading's data and state: the history buffer is sized once
struct Sampled {
  std::int64_t period = 1, latency = 0;
  double dt = 1e-3;
  double sd = 0.0, dropout = 0.0;
  FieldOfView fov;
  NoiseKey key;
  std::vector<Vec3> history;  // ring of the last latency + 1 truths
  std::int64_t k0 = 0;
};

FovShape shape_of(const SensorConfig& c) { return static_cast<FovShape>(static_cast<int>(number(c, "fov.shape"))); }
bool probe(const SensorConfig& c) { return number(c, "frame") == 1.0; }

class SampledKind final : public Kind {
 public:
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override {
    return "a position sampled every 1 / `rate_hz`, `latency_s` old, with noise and dropout, held in between";
  }
  bool fills(Role r) const override { return r != Role::encoders; }
  const char* refuses(Role r, std::string_view key) const override {
    if (r != Role::tip) return nullptr;
    if (key == "frame") return "only the target's image (sensors.target) has a frame";
    if (key == "fov") return "only the target's image (sensors.target) has a field of view";
    return nullptr;
  }
  void finish(const Scene& s, SensorConfig& c) const override {
    // the cone's axis: the instrument's unless written (normalised; a zero one the
    // check refuses)
    const Vec3 a = vec3(c, "fov.axis");
    const bool written = param_written(values_of(c), kKeys, "fov.axis");
    if (!written) c.values = values_of(c), set_param(c.values, kKeys, "fov.axis", s.instrument.axis.normalized());
    else if (a.norm() > 1e-9) c.values = values_of(c), set_param(c.values, kKeys, "fov.axis", a.normalized());
  }
  void check(const Scene& s, Role, const SensorConfig& c, const std::string& at,
             std::vector<KeyProblem>& out) const override {
    const ParamValues v = values_of(c);
    const auto written = [&](const char* key) { return param_written(v, kKeys, key); };
    const double dt = s.dt;
    const auto whole = [&](double x) {
      const double steps = x / dt;
      return !(std::abs(steps - std::round(steps)) > 1e-9 * std::max(1.0, steps));
    };
    if (written("rate_hz")) {
      const double r = number(c, "rate_hz");
      if (r * dt > 1.0 + 1e-12)
        out.push_back({{at + ".rate_hz"}, "must be <= the control rate 1 / time.dt = " + shortest(1.0 / dt) +
                                              " Hz (got " + shortest(r) + ")", {}});
      else if (!whole(1.0 / r))
        out.push_back({{at + ".rate_hz"}, "the sample period 1 / rate_hz must be a whole number of time.dt = " +
                                              shortest(dt) + " (got " + shortest(r) + ", " +
                                              shortest(1.0 / r / dt) + " steps)", {}});
    }
    if (written("latency_s") && !whole(number(c, "latency_s")))
      out.push_back({{at + ".latency_s"}, "the latency must be a whole number of time.dt = " + shortest(dt) + " (got " +
                                              shortest(number(c, "latency_s")) + ", " +
                                              shortest(number(c, "latency_s") / dt) + " steps)", {}});
    if (!written("fov")) return;
    const std::string fov = at + ".fov";
    if (!probe(c)) {
      out.push_back({{fov}, "a field of view needs frame: probe (it is about the tip, in the probe's frame)", {}});
      return;
    }
    if (!written("fov.shape")) {
      out.push_back({{fov}, "missing required key 'shape'", fov + ".shape"});
      return;
    }
    const FovShape shape = shape_of(c);
    const char* name = kShapes[static_cast<int>(shape)];
    const auto only = [&](const char* key, FovShape owner) {
      if (shape != owner && written((std::string("fov.") + key).c_str()))
        out.push_back({{fov + "." + key}, std::string("only a ") + kShapes[static_cast<int>(owner)] +
                                              " field of view has '" + key + "'", {}});
    };
    const auto needs = [&](const char* key, FovShape owner) {
      if (shape == owner && !written((std::string("fov.") + key).c_str()))
        out.push_back({{fov}, std::string("missing required key '") + key + "' (a " + name + " field of view)",
                       fov + "." + key});
    };
    only("half_size", FovShape::box);
    only("axis", FovShape::cone);
    only("half_angle_rad", FovShape::cone);
    only("range", FovShape::cone);
    needs("half_size", FovShape::box);
    needs("half_angle_rad", FovShape::cone);
    needs("range", FovShape::cone);
    if (shape == FovShape::cone && written("fov.axis") && !(vec3(c, "fov.axis").norm() > 1e-9))
      out.push_back({{fov + ".axis"}, "must not be the zero vector", {}});
  }
  bool writes(const SensorConfig& c, std::string_view key) const override {
    if (key == "rate_hz") return number(c, "rate_hz") > 0.0;  // 0 (every step) is unwritable
    if (key == "frame") return probe(c);                       // robot, the default, stays implicit
    if (key.substr(0, 3) != "fov") return true;
    const FovShape shape = probe(c) ? shape_of(c) : FovShape::none;
    if (key == "fov" || key == "fov.shape") return shape != FovShape::none;
    if (key == "fov.half_size") return shape == FovShape::box;
    return shape == FovShape::cone;
  }
  bool probe_frame(const SensorConfig& c) const override { return probe(c); }
  FieldOfView field_of_view(const SensorConfig& c) const override {
    FieldOfView f;
    f.shape = shape_of(c);
    f.half_size = vec3(c, "fov.half_size");
    f.axis = vec3(c, "fov.axis");
    f.half_angle_rad = number(c, "fov.half_angle_rad");
    f.range = number(c, "fov.range");
    return f;
  }
  std::any build(const SensorConfig& c, double dt, const NoiseKey& key) const override {
    Sampled m;
    m.dt = dt;
    m.sd = number(c, "noise_sd");
    m.dropout = number(c, "dropout");
    if (probe(c)) m.fov = field_of_view(c);
    m.key = key;
    // the checks made both whole numbers of steps
    const double rate = number(c, "rate_hz");
    m.period = rate > 0.0 ? std::max<std::int64_t>(1, std::llround(1.0 / (rate * dt))) : 1;
    m.latency = std::llround(number(c, "latency_s") / dt);
    m.history.assign(static_cast<std::size_t>(m.latency + 1), Vec3::Zero());
    return m;
  }
  void start(std::any& st, PositionOut& out, std::int64_t k0, const Vec3& x0) const override {
    Sampled& m = own_as<Sampled>(st);
    m.k0 = k0;
    for (auto& h : m.history) h = x0;
    out.held = x0;
    out.dropped = 0;
    out.seen = true;
    out.period_s = static_cast<double>(m.period) * m.dt;
    read(st, out, k0, x0);
  }
  void read(std::any& st, PositionOut& out, std::int64_t k, const Vec3& x) const override {
    Sampled& m = own_as<Sampled>(st);
    const auto n = static_cast<std::int64_t>(m.history.size());
    m.history[static_cast<std::size_t>(((k % n) + n) % n)] = x;
    const std::int64_t i = k - m.k0;
    if (i % m.period != 0) return;
    const auto sample = static_cast<std::uint64_t>(i / m.period);
    if (m.dropout > 0.0 && noise_uniform(m.key, sample, 6) < m.dropout) {
      ++out.dropped;
      return;
    }
    // the truth latency steps ago (before the start: the start's)
    const std::int64_t old = k - m.latency;
    const Vec3& truth = m.history[static_cast<std::size_t>(((old % n) + n) % n)];
    out.seen = in_view(m.fov, truth);
    if (!out.seen) return;
    out.held = truth;
    if (m.sd > 0.0)
      for (int a = 0; a < 3; ++a) out.held[a] += m.sd * noise_normal(m.key, sample, static_cast<std::uint64_t>(a));
  }
};

}  // namespace

const Kind& sampled_kind() {
  static const SampledKind kind;
  return kind;
}

}  // namespace keyhole::sensor::detail
