#include "io/results_file.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <type_traits>

namespace keyhole::io {
namespace {

constexpr char kMagic[8] = {'K', 'H', 'R', 'E', 'S', 'U', 'L', 'T'};

// A new field in these types must be added to the file format below (and
// kResultsFormat raised): the sizes catch a field added without it.
// (x86-64: 55 doubles and the alignment padding of Joints; 19 doubles, a vector, padding)
static_assert(sizeof(sim::Sample) == 448, "sim::Sample changed: update results_file.cpp");
static_assert(sizeof(sim::Capture) == 192, "sim::Capture changed: update results_file.cpp");

class Writer {
 public:
  template <class T>
  void raw(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void f(double v) { raw(v); }
  void i(std::int64_t v) { raw(v); }
  void b(bool v) { raw(static_cast<std::uint8_t>(v)); }
  void s(const std::string& v) {
    i(static_cast<std::int64_t>(v.size()));
    out_ += v;
  }
  void opt(const std::optional<double>& v) {
    b(v.has_value());
    f(v.value_or(0.0));
  }
  void v3(const Vec3& v) { out_.append(reinterpret_cast<const char*>(v.data()), 3 * sizeof(double)); }
  void m3(const Mat3& m) { out_.append(reinterpret_cast<const char*>(m.data()), 9 * sizeof(double)); }
  std::string& out() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& in, const std::string& what) : in_(in), what_(what) {}
  void need(std::size_t n) {
    if (in_.size() - pos_ < n) fail("truncated");
  }
  [[noreturn]] void fail(const std::string& why) const { throw std::runtime_error(what_ + ": " + why); }
  template <class T>
  T raw() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, in_.data() + pos_, sizeof v);
    pos_ += sizeof v;
    return v;
  }
  // nothing non-finite is ever written (a trial ends at its first such sample): a file
  // that holds one was damaged or made by hand
  double f() {
    const double v = raw<double>();
    if (!std::isfinite(v)) fail("damaged (a non-finite number)");
    return v;
  }
  std::int64_t i() { return raw<std::int64_t>(); }
  bool b() {
    const auto v = raw<std::uint8_t>();
    if (v > 1) fail("damaged (bad flag)");
    return v == 1;
  }
  std::size_t count(std::size_t each) {
    const std::int64_t n = i();
    if (n < 0 || static_cast<std::uint64_t>(n) > (in_.size() - pos_) / std::max<std::size_t>(1, each))
      fail("damaged (bad length)");
    return static_cast<std::size_t>(n);
  }
  std::string s() {
    const std::size_t n = count(1);
    std::string v = in_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  std::optional<double> opt() {
    const bool has = b();
    const double v = f();
    return has ? std::optional<double>(v) : std::nullopt;
  }
  Vec3 v3() {
    need(3 * sizeof(double));
    Vec3 v;
    std::memcpy(v.data(), in_.data() + pos_, 3 * sizeof(double));
    pos_ += 3 * sizeof(double);
    if (!v.allFinite()) fail("damaged (a non-finite number)");
    return v;
  }
  Mat3 m3() {
    need(9 * sizeof(double));
    Mat3 m;
    std::memcpy(m.data(), in_.data() + pos_, 9 * sizeof(double));
    pos_ += 9 * sizeof(double);
    if (!m.allFinite()) fail("damaged (a non-finite number)");
    return m;
  }
  bool at_end() const { return pos_ == in_.size(); }

 private:
  const std::string& in_;
  std::string what_;
  std::size_t pos_ = 0;
};

void put_probe(Writer& w, const std::optional<sim::Probe>& p) {
  w.b(p.has_value());
  if (!p) return;
  w.m3(p->J);
  w.v3(p->W);
  w.v3(p->T);
  w.v3(p->pivot);
}

std::optional<sim::Probe> get_probe(Reader& r) {
  if (!r.b()) return std::nullopt;
  sim::Probe p;
  p.J = r.m3();
  p.W = r.v3();
  p.T = r.v3();
  p.pivot = r.v3();
  return p;
}

template <class E>
E get_enum(Reader& r, int count) {
  const std::int64_t v = r.i();
  if (v < 0 || v >= count) r.fail("damaged (bad enum)");
  return static_cast<E>(v);
}

}  // namespace

std::string encode_result(const sim::TrialResult& t) {
  Writer w;
  w.out().append(kMagic, sizeof kMagic);
  w.i(kResultsFormat);
  w.s(t.name);
  w.b(t.campaign.has_value());
  w.i(t.campaign ? t.campaign->group : 0);
  w.i(t.campaign ? t.campaign->index : 0);
  w.i(static_cast<std::int64_t>(t.controller));
  w.i(static_cast<std::int64_t>(t.mode));
  w.i(static_cast<std::int64_t>(t.orifice));
  w.i(static_cast<std::int64_t>(t.status));
  w.s(t.stop_reason);
  w.f(t.end_time);
  w.f(t.metrics.final_error);
  w.opt(t.metrics.convergence_time);
  w.f(t.metrics.peak_error);
  w.f(t.metrics.overshoot);
  for (const auto& c : t.metrics.convergence_at) w.opt(c);
  w.f(t.max_orifice_force);
  w.f(t.peak_contact_pressure);
  w.f(t.peak_strain);
  w.f(t.time_over_force_limit);
  w.i(t.limited ? 1 : 0);
  w.f(t.time_saturated);
  w.f(t.settle_time);
  w.m3(t.final_J_hat);
  w.i(t.J_hat_updates);
  w.i(t.damped_solves);
  put_probe(w, t.probe_start);
  w.b(t.probed);
  put_probe(w, t.probe_final);
  w.f(t.probe_final_t);
  w.b(t.measured);
  w.b(t.tracking.has_value());
  if (t.tracking) {
    w.opt(t.tracking->from);
    w.f(t.tracking->rms_error);
    w.f(t.tracking->max_error);
    w.f(t.tracking->within_tolerance);
    w.opt(t.tracking->mean_lag);
  }
  w.opt(t.time_out_of_view);
  w.i(static_cast<std::int64_t>(t.log.size()));
  for (const sim::Sample& s : t.log) {
    w.f(s.t);
    w.v3(s.W);
    w.v3(s.W_d);
    w.v3(s.T);
    w.v3(s.T_d);
    w.f(s.e);
    w.m3(s.J_hat);
    w.v3(s.tau);
    w.v3(s.F);
    for (int k = 0; k < 6; ++k) w.f(s.q[k]);
    w.f(s.e_axial);
    w.f(s.e_lateral);
    w.m3(s.J_p);
    w.v3(s.W_m);
    w.v3(s.T_m);
    w.v3(s.X);
  }
  w.i(static_cast<std::int64_t>(t.captures.size()));
  for (const sim::Capture& c : t.captures) {
    w.f(c.t);
    for (int k = 0; k < 6; ++k) w.f(c.q[k]);
    w.i(static_cast<std::int64_t>(c.nodes.size()));
    for (const Vec3& n : c.nodes) w.v3(n);
    w.v3(c.W);
    w.v3(c.T);
    w.v3(c.T_d);
    w.v3(c.F);
  }
  return std::move(w.out());
}

sim::TrialResult decode_result(const std::string& bytes, const std::string& what) {
  Reader r(bytes, what);
  r.need(sizeof kMagic);
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) r.fail("not a keyhole results file");
  (void)r.raw<std::array<char, sizeof kMagic>>();
  if (const std::int64_t v = r.i(); v != kResultsFormat)
    r.fail("results format " + std::to_string(v) + ", this keyhole reads format " + std::to_string(kResultsFormat));
  sim::TrialResult t;
  t.name = r.s();
  const bool camp = r.b();
  const auto group = r.i(), index = r.i();
  if (group < 0 || group > INT32_MAX || index < 0 || index > INT32_MAX) r.fail("damaged (bad campaign slot)");
  if (camp) t.campaign = CampaignSlot{static_cast<int>(group), static_cast<int>(index)};
  t.controller = get_enum<ControllerType>(r, 3);
  t.mode = get_enum<Mode>(r, 3);
  t.orifice = get_enum<OrificeType>(r, 4);
  t.status = get_enum<sim::Status>(r, 3);
  t.stop_reason = r.s();
  t.end_time = r.f();
  t.metrics.final_error = r.f();
  t.metrics.convergence_time = r.opt();
  t.metrics.peak_error = r.f();
  t.metrics.overshoot = r.f();
  for (auto& c : t.metrics.convergence_at) c = r.opt();
  t.max_orifice_force = r.f();
  t.peak_contact_pressure = r.f();
  t.peak_strain = r.f();
  t.time_over_force_limit = r.f();
  t.limited = r.i() != 0;
  t.time_saturated = r.f();
  t.settle_time = r.f();
  t.final_J_hat = r.m3();
  t.J_hat_updates = r.i();
  t.damped_solves = r.i();
  t.probe_start = get_probe(r);
  t.probed = r.b();
  t.probe_final = get_probe(r);
  t.probe_final_t = r.f();
  t.measured = r.b();
  if (r.b()) {
    sim::TrackingResult k;
    k.from = r.opt();
    k.rms_error = r.f();
    k.max_error = r.f();
    k.within_tolerance = r.f();
    k.mean_lag = r.opt();
    t.tracking = k;
  }
  t.time_out_of_view = r.opt();
  t.log.resize(r.count(55 * sizeof(double)));  // the doubles written per row
  for (sim::Sample& s : t.log) {
    s.t = r.f();
    s.W = r.v3();
    s.W_d = r.v3();
    s.T = r.v3();
    s.T_d = r.v3();
    s.e = r.f();
    s.J_hat = r.m3();
    s.tau = r.v3();
    s.F = r.v3();
    for (int k = 0; k < 6; ++k) s.q[k] = r.f();
    s.e_axial = r.f();
    s.e_lateral = r.f();
    s.J_p = r.m3();
    s.W_m = r.v3();
    s.T_m = r.v3();
    s.X = r.v3();
  }
  t.captures.resize(r.count(16 * sizeof(double)));
  for (sim::Capture& c : t.captures) {
    c.t = r.f();
    for (int k = 0; k < 6; ++k) c.q[k] = r.f();
    c.nodes.resize(r.count(3 * sizeof(double)));
    for (Vec3& n : c.nodes) n = r.v3();
    c.W = r.v3();
    c.T = r.v3();
    c.T_d = r.v3();
    c.F = r.v3();
  }
  if (!r.at_end()) r.fail("damaged (trailing bytes)");
  return t;
}

}  // namespace keyhole::io
