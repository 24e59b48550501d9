// keyhole's Python binding (pybind11): the immutable model as a Scene, the per-trial
// state as a Trial stepped from Python, whole runs with or without output folders.
// It wraps the library's own seam (Trial::set_command, Trial::step): a controller or
// estimator written in Python drives the same step the command line runs. The GIL is
// released while C++ steps, so Python threads run trials side by side.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "control/laws.hpp"
#include "io/execute.hpp"
#include "io/outputs.hpp"
#include "io/scene_file.hpp"
#include "plot/scene_frame.hpp"
#include "render/assets.hpp"
#include "render/png.hpp"
#include "render/renderer.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"
#include "sim/trial.hpp"
#include "sim/units.hpp"

namespace py = pybind11;
using namespace keyhole;

namespace {

// ---- numpy <-> Eigen, by value (the arrays own their data) ----

template <int R>
py::array_t<double> vec(const Eigen::Matrix<double, R, 1>& v) {
  py::array_t<double> a(R);
  auto m = a.mutable_unchecked<1>();
  for (int i = 0; i < R; ++i) m(i) = v[i];
  return a;
}

py::array_t<double> mat(const Mat3& M) {
  py::array_t<double> a({3, 3});
  auto m = a.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = M(i, j);
  return a;
}

// A command argument as a 3-vector or 3x3 matrix: any array-like of that shape, finite.
// ValueError names the argument; nothing has changed yet when it is raised.
std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// n finite numbers from an array-like of shape (n,), into out
void to_numbers(const py::handle& h, const char* name, int n, double* out) {
  const std::string expected = "expected " + std::to_string(n) + " numbers";
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a) {
    PyErr_Clear();
    throw py::value_error(std::string(name) + ": " + expected);
  }
  if (a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(std::string(name) + ": " + expected + ", got shape " + shape_of(a));
  for (int i = 0; i < n; ++i) {
    out[i] = a.at(i);
    if (!std::isfinite(out[i])) throw py::value_error(std::string(name) + ": not finite");
  }
}

Vec3 to_vec3(const py::handle& h, const char* name) {
  Vec3 v;
  to_numbers(h, name, 3, v.data());
  return v;
}

Mat3 to_mat3(const py::handle& h, const char* name) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a) {
    PyErr_Clear();
    throw py::value_error(std::string(name) + ": expected a 3x3 matrix");
  }
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw py::value_error(std::string(name) + ": expected a 3x3 matrix, got shape " + shape_of(a));
  Mat3 M;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M(i, j) = a.at(i, j);
  if (!M.allFinite()) throw py::value_error(std::string(name) + ": not finite");
  return M;
}

robot::Joints to_joints(const py::handle& h, const char* name) {
  robot::Joints q;
  to_numbers(h, name, 6, q.data());
  return q;
}

// ---- Ctrl-C ----

// Python runs its signal handlers only when the main thread calls into it, so a long
// call polls at this interval: the GIL taken for PyErr_CheckSignals alone, no lock held.
constexpr auto kSignalPoll = std::chrono::milliseconds(50);

// Runs `work` on a thread of its own while this one waits with the GIL released,
// checking for signals between waits. On a handler's exception (KeyboardInterrupt)
// `cancel` is set, the work stops at a step boundary (sim::Cancelled, the output folder
// as it was) and the exception is raised here.
template <class F>
auto interruptible(std::atomic<bool>& cancel, F work) -> decltype(work()) {
  auto done = std::async(std::launch::async, std::move(work));
  for (;;) {
    {
      py::gil_scoped_release nogil;
      if (done.wait_for(kSignalPoll) == std::future_status::ready) break;
    }
    if (PyErr_CheckSignals() != 0) {
      py::error_already_set interrupt;  // taken now, raised once the work has stopped
      cancel = true;
      {
        py::gil_scoped_release nogil;
        done.wait();
      }
      try {
        done.get();
      } catch (...) {  // sim::Cancelled, or whatever ended it first: the signal wins
      }
      throw interrupt;
    }
  }
  return done.get();
}

// ---- scenes ----

// A Python str as a YAML double-quoted scalar, so that it stays the string given: the
// scene reads a quoted scalar as text only ("yes", "1e3", "null", "a: b" are not a
// bool, a number, null or a map).
std::string yaml_string(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {  // control characters, as escapes (a newline too)
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += ch;  // UTF-8 passes through
    }
  }
  return out + "\"";
}

// A Python value as the YAML text of a --set override.
std::string yaml_value(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v).cast<std::string>();
  if (py::isinstance<py::float_>(v)) return py::repr(v).cast<std::string>();  // round-trips
  if (py::isinstance<py::str>(v)) return yaml_string(v.cast<std::string>());
  if (py::isinstance<py::dict>(v)) {
    std::string s = "{";
    bool first = true;
    for (auto kv : v.cast<py::dict>()) {
      const std::string key = py::isinstance<py::str>(kv.first) ? yaml_string(kv.first.cast<std::string>())
                                                                 : py::str(kv.first).cast<std::string>();
      s += (first ? "" : ", ") + key + ": " + yaml_value(kv.second);
      first = false;
    }
    return s + "}";
  }
  if (py::hasattr(v, "tolist") && !py::isinstance<py::str>(v)) return yaml_value(v.attr("tolist")());
  if (py::isinstance<py::sequence>(v)) {
    std::string s = "[";
    bool first = true;
    for (auto x : v.cast<py::sequence>()) {
      s += (first ? "" : ", ") + yaml_value(x);
      first = false;
    }
    return s + "]";
  }
  throw py::type_error("overrides: cannot write " + py::repr(v).cast<std::string>() + " as a scene value");
}

struct PyScene {
  std::string path;
  std::vector<std::string> overrides;  // as --set gives them
  std::shared_ptr<const sim::WorldModel> model;  // shared by every Trial of the scene
  const Scene& scene() const { return model->scene; }
};

PyScene load(const std::string& path, const py::object& overrides) {
  PyScene s;
  s.path = path;
  if (!overrides.is_none()) {
    if (py::isinstance<py::dict>(overrides)) {
      for (auto kv : overrides.cast<py::dict>())
        s.overrides.push_back(py::str(kv.first).cast<std::string>() + "=" + yaml_value(kv.second));
    } else {
      for (auto x : overrides.cast<py::sequence>()) s.overrides.push_back(py::str(x).cast<std::string>());
    }
  }
  py::gil_scoped_release nogil;
  s.model = sim::make_model(load_scene(path, s.overrides));
  return s;
}

const TrialConfig& trial_config(const Scene& s, const std::string& name) {
  for (const TrialConfig& t : s.trials)
    if (t.name == name) return t;
  std::string names;
  for (const TrialConfig& t : s.trials) names += (names.empty() ? "" : ", ") + t.name;
  throw py::key_error("no trial named '" + name + "' in scene '" + s.name + "' (trials: " + names + ")");
}

// ---- results ----

py::object json_loads(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

// Every logged row as numpy arrays, SI units (see docs/python.md).
py::dict samples(const std::vector<sim::Sample>& log, bool probed, bool measured) {
  const auto n = static_cast<py::ssize_t>(log.size());
  auto col = [n](py::ssize_t k) { return k == 1 ? py::array_t<double>(n) : py::array_t<double>({n, k}); };
  py::array_t<double> t = col(1), e = col(1), ea = col(1), el = col(1);
  py::array_t<double> W = col(3), Wd = col(3), T = col(3), Td = col(3), tau = col(3), F = col(3);
  py::array_t<double> Wm = col(3), Tm = col(3), X = col(3), q = col(6);
  py::array_t<double> J({n, py::ssize_t(3), py::ssize_t(3)}), Jp({n, py::ssize_t(3), py::ssize_t(3)});
  auto t_ = t.mutable_unchecked<1>(), e_ = e.mutable_unchecked<1>(), ea_ = ea.mutable_unchecked<1>(),
       el_ = el.mutable_unchecked<1>();
  auto W_ = W.mutable_unchecked<2>(), Wd_ = Wd.mutable_unchecked<2>(), T_ = T.mutable_unchecked<2>(),
       Td_ = Td.mutable_unchecked<2>(), tau_ = tau.mutable_unchecked<2>(), F_ = F.mutable_unchecked<2>(),
       Wm_ = Wm.mutable_unchecked<2>(), Tm_ = Tm.mutable_unchecked<2>(), X_ = X.mutable_unchecked<2>(),
       q_ = q.mutable_unchecked<2>();
  auto J_ = J.mutable_unchecked<3>(), Jp_ = Jp.mutable_unchecked<3>();
  for (py::ssize_t r = 0; r < n; ++r) {
    const sim::Sample& s = log[static_cast<std::size_t>(r)];
    t_(r) = s.t;
    e_(r) = s.e;
    ea_(r) = s.e_axial;
    el_(r) = s.e_lateral;
    for (int i = 0; i < 3; ++i) {
      W_(r, i) = s.W[i];
      Wd_(r, i) = s.W_d[i];
      T_(r, i) = s.T[i];
      Td_(r, i) = s.T_d[i];
      tau_(r, i) = s.tau[i];
      F_(r, i) = s.F[i];
      Wm_(r, i) = s.W_m[i];
      Tm_(r, i) = s.T_m[i];
      X_(r, i) = s.X[i];
      for (int j = 0; j < 3; ++j) {
        J_(r, i, j) = s.J_hat(i, j);
        Jp_(r, i, j) = s.J_p(i, j);
      }
    }
    for (int i = 0; i < 6; ++i) q_(r, i) = s.q[i];
  }
  py::dict d;
  d["t"] = t;
  d["W"] = W;
  d["W_d"] = Wd;
  d["T"] = T;
  d["T_d"] = Td;
  d["e"] = e;
  d["J_hat"] = J;
  d["tau"] = tau;
  d["F"] = F;
  d["q"] = q;
  d["e_axial"] = ea;
  d["e_lateral"] = el;
  if (probed) d["J_p"] = Jp;
  if (measured) {
    d["W_m"] = Wm;
    d["T_m"] = Tm;
    d["X"] = X;
  }
  return d;
}

struct PyTrialResult {
  std::string name;
  std::string status;
  py::dict summary;  // the trial's entry of summary.json
  py::dict samples;
};

PyTrialResult to_py(const Scene& scene, const sim::TrialResult& r, const std::vector<sim::Sample>* rows) {
  PyTrialResult p;
  p.name = r.name;
  p.status = sim::to_string(r.status);
  p.summary = json_loads(io::summary_json(scene, {r}))["trials"][py::int_(0)];
  p.samples = samples(rows ? *rows : r.log, r.probed, r.measured);
  return p;
}

struct PyRunResult {
  std::vector<PyTrialResult> trials;
  py::object summary = py::none();  // summary.json (one scene), as a dict
  std::optional<std::string> out;
};

// ---- trials ----

// The trial's state between steps: what a controller reads (copied, so it stays as
// it was when taken).
struct PyState {
  double t = 0.0;
  robot::Joints q, qdot;
  Vec3 W, Wdot, T, T_d, F, W_m, T_m, integral;
  Mat3 J_hat;
  std::string mode;
  bool done = false;
};

// A trial's physics at an instant (sim::Snapshot: joints, the whole tissue, the PI's
// integral force), for Trial.restore(); opaque but for its time and joints.
struct PySnapshot {
  sim::Snapshot snap;
  double t = 0.0;
  std::shared_ptr<const sim::WorldModel> model;  // whose tissue it holds
};

class PyTrial {
 public:
  PyTrial(const PyScene& scene, const std::string& name, const std::optional<std::string>& controller,
          std::optional<std::uint64_t> seed)
      : model_(scene.model), cfg_(trial_config(scene.scene(), name)) {
    if (controller) {
      bool found = false;
      for (const control::Law& l : control::laws())
        if (*controller == l.name) {
          cfg_.controller.type = l.type;
          found = true;
        }
      if (!found) {
        std::string names;
        for (const control::Law& l : control::laws()) names += (names.empty() ? "" : ", ") + std::string(l.name);
        throw py::value_error("controller: expected one of " + names + ", got '" + *controller + "'");
      }
    }
    reset(seed);
  }

  void reset(std::optional<std::uint64_t> seed) {
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(mu_);
    trial_.reset();  // the old Bullet world first
    trial_ = std::make_unique<sim::Trial>(model_, cfg_, sim::LogPolicy{}, seed);
  }

  // Runs n steps with the command given (held for all n); false once the trial ended.
  bool step(int n, const py::object& f_W, const py::object& W_d, const py::object& J_hat) {
    if (n < 0) throw py::value_error("n: must be >= 0");
    sim::ExternalCommand c;
    if (!f_W.is_none()) c.f_W = to_vec3(f_W, "f_W");
    if (!W_d.is_none()) c.W_d = to_vec3(W_d, "W_d");
    if (!J_hat.is_none()) c.J_hat = to_mat3(J_hat, "J_hat");
    if (c.f_W && c.W_d) throw py::value_error("f_W, W_d: give one of them, not both");
    const bool any = c.f_W || c.W_d || c.J_hat;
    // in slices of kSignalPoll: between them, with the GIL but not the trial's lock,
    // Ctrl-C raises KeyboardInterrupt at a step boundary (a later step() goes on)
    int left = n;
    bool first = true;
    for (;;) {
      {
        py::gil_scoped_release nogil;
        std::lock_guard<std::mutex> lock(mu_);
        if (first && n > 0 && trial_->needs_command() && !c.f_W && !c.W_d)
          throw std::logic_error(
              "trial '" + cfg_.name + "' has an external controller: step() needs f_W (a force at W, N) or W_d "
              "(a wrist target, m)");
        first = false;
        const auto until = std::chrono::steady_clock::now() + kSignalPoll;
        while (left > 0) {
          --left;
          if (any) trial_->set_command(c);
          if (!trial_->step()) {
            left = 0;
            break;
          }
          if (std::chrono::steady_clock::now() >= until) break;
        }
        if (left == 0) return !trial_->done();
      }
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
  }

  PyState state() {
    std::lock_guard<std::mutex> lock(mu_);
    const sim::Trial& t = *trial_;
    PyState s;
    s.t = t.time();
    s.q = t.joints();
    s.qdot = t.joint_velocities();
    s.W = t.wrist();
    s.Wdot = t.wrist_velocity();
    s.T = t.tip();
    s.T_d = t.tip_target();
    s.F = t.orifice_force();
    s.W_m = t.wrist_measured();
    s.T_m = t.tip_measured();
    s.J_hat = t.J_hat();
    s.integral = t.integral();
    s.mode = to_string(t.mode());
    s.done = t.done();
    return s;
  }

  py::dict probe() {
    sim::Probe p;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mu_);
      p = sim::measure_jacobian(model_, cfg_, trial_->snapshot());
    }
    py::dict d;
    d["J"] = mat(p.J);
    d["pivot"] = vec<3>(p.pivot);
    d["W"] = vec<3>(p.W);
    d["T"] = vec<3>(p.T);
    return d;
  }

  py::array_t<std::uint8_t> render(int width, int height, const py::object& camera) {
    if (width < 16 || height < 16 || width > 8192 || height > 8192)
      throw py::value_error("width, height: each must be in [16, 8192]");
    std::optional<render::Camera> cam;
    if (!camera.is_none()) {
      const py::dict c = camera.cast<py::dict>();
      render::Camera k;
      for (auto kv : c) {
        const std::string key = py::str(kv.first);
        if (key == "position") k.position = to_vec3(kv.second, "camera.position");
        else if (key == "look_at") k.look_at = to_vec3(kv.second, "camera.look_at");
        else if (key == "up") k.up = to_vec3(kv.second, "camera.up");
        else if (key == "fov_deg") k.fov_deg = kv.second.cast<double>();
        else throw py::value_error("camera: unknown key '" + key + "' (keys: position, look_at, up, fov_deg)");
      }
      if (!(k.fov_deg > 1.0 && k.fov_deg < 179.0)) throw py::value_error("camera.fov_deg: must be in (1, 179)");
      cam = k;
    }
    std::vector<std::uint8_t> rgb;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mu_);
      if (!renderer_) {
        std::string why;
        renderer_ = render::make_renderer(&why);
        if (!renderer_) throw std::runtime_error("rendering unavailable: " + (why.empty() ? "no renderer" : why));
      }
      const sim::Capture now = trial_->capture_now();
      const render::Frame frame = render::build_frame(*model_, trial_->result_so_far(), now);
      renderer_->render(frame, cam ? *cam : render::scene_camera(model_->scene, frame), width, height, rgb);
    }
    py::array_t<std::uint8_t> out({py::ssize_t(height), py::ssize_t(width), py::ssize_t(3)});
    std::copy(rgb.begin(), rgb.end(), out.mutable_data());
    return out;
  }

  PyTrialResult result() {
    sim::TrialResult r;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mu_);
      r = trial_->result();
    }
    return to_py(model_->scene, r, nullptr);
  }

  py::dict gains() {
    std::lock_guard<std::mutex> lock(mu_);
    const control::ControllerParams& g = trial_->gains();
    py::dict d;
    d["kp"] = g.kp;
    d["ki"] = g.ki;
    d["kd"] = g.kd;
    d["dt"] = g.dt;
    return d;
  }

  // MuJoCo's qpos / qvel: None keeps the current value
  void set_state(const py::object& q, const py::object& qdot) {
    std::optional<robot::Joints> nq, nqd;
    if (!q.is_none()) nq = to_joints(q, "q");
    if (!qdot.is_none()) nqd = to_joints(qdot, "qdot");
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(mu_);
    trial_->set_state(nq ? *nq : trial_->joints(), nqd ? *nqd : trial_->joint_velocities());
  }

  PySnapshot snapshot() {
    std::lock_guard<std::mutex> lock(mu_);
    return PySnapshot{trial_->snapshot(), trial_->time(), model_};
  }

  void restore(const PySnapshot& s) {
    if (s.model != model_)
      throw py::value_error("snapshot: taken from a trial of another scene (restore() takes a snapshot of a trial "
                            "of the same Scene object)");
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(mu_);
    trial_->restore(s.snap);
  }

  // a notebook's picture of the trial now: PNG bytes, or None without a renderer
  // (IPython then shows the text repr)
  py::object repr_png() {
    std::vector<std::uint8_t> rgb;
    constexpr int kW = 480, kH = 360;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mu_);
      if (!renderer_) {
        std::string why;
        renderer_ = render::make_renderer(&why);
      }
      if (!renderer_) return py::none();
      const sim::Capture now = trial_->capture_now();
      const render::Frame frame = render::build_frame(*model_, trial_->result_so_far(), now);
      renderer_->render(frame, render::scene_camera(model_->scene, frame), kW, kH, rgb);
    }
    const std::vector<std::uint8_t> png = render::encode_png(kW, kH, rgb);
    return py::bytes(reinterpret_cast<const char*>(png.data()), png.size());
  }

  std::string repr() {
    std::lock_guard<std::mutex> lock(mu_);
    char t[32];
    std::snprintf(t, sizeof t, "%.3f", trial_->time());
    return "<keyhole.Trial '" + cfg_.name + "' (" + to_string(cfg_.controller.type) + ") of scene '" +
           model_->scene.name + "': t = " + t + " s, " + (trial_->done() ? "ended" : "running") + ">";
  }

  const std::string& name() const { return cfg_.name; }
  std::string controller() const { return to_string(cfg_.controller.type); }
  bool done() {
    std::lock_guard<std::mutex> lock(mu_);
    return trial_->done();
  }
  double time() {
    std::lock_guard<std::mutex> lock(mu_);
    return trial_->time();
  }

 private:
  std::shared_ptr<const sim::WorldModel> model_;
  TrialConfig cfg_;
  std::mutex mu_;  // one step at a time on this trial, whichever thread asks
  std::unique_ptr<sim::Trial> trial_;
  std::unique_ptr<render::Renderer> renderer_;
};

// ---- whole runs ----

PyRunResult run(const PyScene& scene, const py::object& out, const py::object& threads_obj) {
  const int threads = threads_obj.is_none() ? 1 : threads_obj.cast<int>();
  if (threads < 1 || threads > 1024) throw py::value_error("threads: must be in [1, 1024]");
  PyRunResult res;
  std::vector<std::vector<sim::TrialResult>> results;
  std::vector<std::vector<sim::Sample>> rows;
  std::vector<const Scene*> variant_of;  // per flat trial
  if (!out.is_none()) {
    io::RunRequest req;
    req.scene_path = scene.path;
    req.overrides = scene.overrides;
    req.out = py::str(out).cast<std::string>();
    // execute_run reads "" as out/<scene name>; a caller who gave out="" meant a folder
    if (req.out.empty())
      throw py::value_error("out: empty path (give a folder, or out=None to write no files)");
    req.threads = threads;
    req.writer = "keyhole.run (Python)";
    req.every_row = &rows;
    std::atomic<bool> cancel{false};
    req.cancel = &cancel;
    io::RunReport rep = interruptible(cancel, [&] { return io::execute_run(scene.scene(), req); });
    res.out = rep.shown;
    std::size_t k = 0;
    for (std::size_t v = 0; v < rep.results.size(); ++v)
      for (const sim::TrialResult& r : rep.results[v]) {
        res.trials.push_back(to_py(rep.plan.variants[v], r, &rows[k++]));
      }
    if (!scene.scene().sweep.enabled)
      res.summary = json_loads(io::summary_json(rep.plan.variants.front(), rep.results.front()));
    return res;
  }
  sim::RunPlan plan;
  std::string why;
  if (!sim::plan_run(scene.scene(), {}, plan, why)) throw py::value_error(why);
  io::check_runnable(plan);
  std::vector<std::shared_ptr<const sim::WorldModel>> models;
  std::vector<const sim::WorldModel*> ptrs;
  std::atomic<bool> cancel{false};
  const std::vector<sim::TrialResult> flat = interruptible(cancel, [&] {
    for (const Scene& v : plan.variants) {
      models.push_back(scene.scene().sweep.enabled ? sim::make_model(v) : scene.model);
      ptrs.push_back(models.back().get());
    }
    sim::RunOptions opt;
    opt.threads = threads;
    opt.cancel = &cancel;
    return sim::run_units(ptrs, plan.units, opt);
  });
  for (std::size_t i = 0; i < flat.size(); ++i)
    res.trials.push_back(to_py(plan.variants[plan.units[i].variant], flat[i], nullptr));
  if (!scene.scene().sweep.enabled) res.summary = json_loads(io::summary_json(scene.scene(), flat));
  return res;
}

}  // namespace

PYBIND11_MODULE(_keyhole, m) {
  m.doc() = "keyhole's C++ core (see the keyhole package for the documented API)";

  static py::exception<SceneError> scene_error(m, "SceneError", PyExc_ValueError);
  scene_error.attr("__module__") = "keyhole";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const SceneError& e) {
      py::list lines;
      for (const Diagnostic& d : e.diagnostics()) lines.append(d.str());
      py::object type = py::reinterpret_borrow<py::object>(scene_error.ptr());
      py::object err = type(py::str(format_diagnostics(e.diagnostics())));
      err.attr("errors") = lines;
      PyErr_SetObject(scene_error.ptr(), err.ptr());
    } catch (const io::RunArgumentError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const io::OutputRefused& e) {
      PyErr_SetString(PyExc_FileExistsError, e.what());
    }
  });

  py::class_<PyScene>(m, "Scene", "An immutable scene and its world model, shared by its trials (see load_scene): "
                                  "name, path, overrides, trials (names), dt, duration, tolerance, resolved_yaml.")
      .def_property_readonly("name", [](const PyScene& s) { return s.scene().name; })
      .def_property_readonly("path", [](const PyScene& s) { return s.path; })
      .def_property_readonly("overrides", [](const PyScene& s) { return s.overrides; })
      .def_property_readonly("trials",
                             [](const PyScene& s) {
                               std::vector<std::string> n;
                               for (const TrialConfig& t : s.scene().trials) n.push_back(t.name);
                               return n;
                             })
      .def_property_readonly("dt", [](const PyScene& s) { return s.scene().dt; })
      .def_property_readonly("duration", [](const PyScene& s) { return s.scene().duration; })
      .def_property_readonly("tolerance", [](const PyScene& s) { return s.scene().metrics.tolerance; })
      .def_property_readonly("resolved_yaml", [](const PyScene& s) { return resolved_yaml_render(s.scene()); })
      .def("__repr__", [](const PyScene& s) {
        return "<keyhole.Scene '" + s.scene().name + "' from " + s.path + ", " +
               std::to_string(s.scene().trials.size()) + " trials>";
      });

  m.def("load_scene", &load, py::arg("path"), py::arg("overrides") = py::none());

  py::class_<PyState>(m, "State", R"(A trial's state between steps, copied when taken (SI units).

t (s); q, qdot (6,) joints 1-6 (rad, rad/s); W, Wdot (3,) the wrist centre (m, m/s);
T (3,) the tip (m); T_d (3,) the tip target (m); F (3,) the orifice's force on the
instrument (N); W_m, T_m (3,) what the controller measures (the truth without
sensors); J_hat (3, 3) the estimate; integral (3,) the PI's integral of eps_W (m s,
its force is gains['ki'] times it); mode ('free', 'locked', 'adjust'); done.)")
      .def_readonly("t", &PyState::t)
      .def_property_readonly("q", [](const PyState& s) { return vec<6>(s.q); })
      .def_property_readonly("qdot", [](const PyState& s) { return vec<6>(s.qdot); })
      .def_property_readonly("W", [](const PyState& s) { return vec<3>(s.W); })
      .def_property_readonly("Wdot", [](const PyState& s) { return vec<3>(s.Wdot); })
      .def_property_readonly("T", [](const PyState& s) { return vec<3>(s.T); })
      .def_property_readonly("T_d", [](const PyState& s) { return vec<3>(s.T_d); })
      .def_property_readonly("F", [](const PyState& s) { return vec<3>(s.F); })
      .def_property_readonly("W_m", [](const PyState& s) { return vec<3>(s.W_m); })
      .def_property_readonly("T_m", [](const PyState& s) { return vec<3>(s.T_m); })
      .def_property_readonly("J_hat", [](const PyState& s) { return mat(s.J_hat); })
      .def_property_readonly("integral", [](const PyState& s) { return vec<3>(s.integral); })
      .def_readonly("mode", &PyState::mode)
      .def_readonly("done", &PyState::done)
      .def("__repr__", [](const PyState& s) {
        char b[200];
        std::snprintf(b, sizeof b, "<keyhole.State t = %.3f s (%s%s): |T_d - T| %.3f mm, |F| %.3f N>", s.t,
                      s.mode.c_str(), s.done ? ", ended" : "", (s.T_d - s.T).norm() * 1e3, s.F.norm());
        return std::string(b);
      });

  py::class_<PyTrialResult>(m, "TrialResult",
                             "One trial's result: name, status, summary (its summary.json entry, a dict) and "
                             "samples (every logged row, a dict of numpy arrays; see docs/python.md).")
      .def_readonly("name", &PyTrialResult::name)
      .def_readonly("status", &PyTrialResult::status)
      .def_readonly("summary", &PyTrialResult::summary)
      .def_readonly("samples", &PyTrialResult::samples)
      .def("__repr__", [](const PyTrialResult& r) { return "<keyhole.TrialResult '" + r.name + "': " + r.status + ">"; });

  py::class_<PyRunResult>(m, "RunResult",
                           "A run's results: trials (TrialResult, in the scene's order), summary (summary.json "
                           "as a dict; None for a sweep) and out (the folder written, or None).")
      .def_readonly("trials", &PyRunResult::trials)
      .def_readonly("summary", &PyRunResult::summary)
      .def_readonly("out", &PyRunResult::out)
      .def("__repr__", [](const PyRunResult& r) {
        // the statuses counted, in the order they first appear
        std::vector<std::pair<std::string, int>> counts;
        for (const PyTrialResult& t : r.trials) {
          auto it = std::find_if(counts.begin(), counts.end(), [&](const auto& c) { return c.first == t.status; });
          if (it == counts.end()) counts.emplace_back(t.status, 1);
          else ++it->second;
        }
        std::string s = "<keyhole.RunResult: " + std::to_string(r.trials.size()) + " trial" +
                        (r.trials.size() == 1 ? "" : "s");
        for (std::size_t i = 0; i < counts.size(); ++i)
          s += (i == 0 ? " (" : ", ") + std::to_string(counts[i].second) + " " + counts[i].first;
        if (!counts.empty()) s += ")";
        s += r.out ? ", written to '" + *r.out + "'>" : ">";
        return s;
      });

  py::class_<PySnapshot>(m, "Snapshot", "A trial's physics at an instant (Trial.snapshot(), Trial.restore()).")
      .def_property_readonly("t", [](const PySnapshot& s) { return s.t; }, "s, when it was taken")
      .def_property_readonly("q", [](const PySnapshot& s) { return vec<6>(s.snap.q); })
      .def_property_readonly("qdot", [](const PySnapshot& s) { return vec<6>(s.snap.qd); })
      .def("__repr__", [](const PySnapshot& s) {
        const std::size_t nodes = keyhole::orifice::nodes(s.model->orifice, s.snap.tissue).size();
        return "<keyhole.Snapshot at t = " + std::to_string(s.t) + " s, " + std::to_string(nodes) + " tissue nodes>";
      });

  py::class_<PyTrial>(m, "Trial", R"(One trial of a scene: its own state, stepped from Python.

Trial(scene, name, controller=None, seed=None) builds the trial and settles it (t = 0).
`controller` replaces the trial's controller.type (e.g. 'external'); `seed` the
scene's seed for this trial's sensor noise. The trial keeps its scene's model alive.)")
      .def(py::init<const PyScene&, const std::string&, const std::optional<std::string>&, std::optional<std::uint64_t>>(),
           py::arg("scene"), py::arg("name"), py::arg("controller") = py::none(), py::arg("seed") = py::none())
      .def("reset", &PyTrial::reset, py::arg("seed") = py::none(),
           "Start the trial again from its settled start; `seed` as in the constructor.")
      .def("step", &PyTrial::step, py::arg("n") = 1, py::kw_only(), py::arg("f_W") = py::none(),
           py::arg("W_d") = py::none(), py::arg("J_hat") = py::none(),
           R"(Advance n control steps; False once the trial has ended.

With controller.type external, give f_W (3,), a force at W in N added to gravity
compensation, or W_d (3,), a target in m for the scene's PI at W. J_hat (3, 3)
replaces the estimate the scene's tip law uses. The command holds for the n steps.
ValueError (naming the argument, the trial unchanged) for a wrong shape or a
non-finite value; RuntimeError when an external trial gets no command. Ctrl-C
raises KeyboardInterrupt within about 50 ms, the trial stopped at a step boundary
(a later step() goes on from there).)")
      .def_property_readonly("state", &PyTrial::state, "The current State (a copy).")
      .def("set_state", &PyTrial::set_state, py::kw_only(), py::arg("q") = py::none(), py::arg("qdot") = py::none(),
           R"(Set the joints' positions q (6,), rad, and velocities qdot (6,), rad/s, now.

As MuJoCo's qpos / qvel then mj_forward: W, T, the shaft and the encoders' readings
follow at once (state shows them); the clock, the controller, the metrics and the
tissue do not (the tissue answers the shaft where it now is at the next step:
restore() a snapshot to set it too). None keeps the current value. ValueError,
the trial unchanged, for a wrong shape, a non-finite value, a joint at or past its
limit, or held joints (the jacobian plant's 4-6) changed; RuntimeError once the
trial has ended.)")
      .def("snapshot", &PyTrial::snapshot,
           "The physics now (joints, the whole tissue, the PI's integral force) as a Snapshot, for restore().")
      .def("restore", &PyTrial::restore, py::arg("snapshot"),
           "Put the physics back to a Snapshot of a trial of the same Scene object (the clock and the metrics go on). "
           "ValueError for another scene's snapshot, or the checks of set_state().")
      .def("probe", &PyTrial::probe,
           "J measured by small settled W moves on a copy of the trial (not disturbed): "
           "{'J': (3, 3), 'pivot': (3,), 'W': (3,), 'T': (3,)}, m.")
      .def("render", &PyTrial::render, py::arg("width") = 640, py::arg("height") = 480, py::arg("camera") = py::none(),
           "The current instant drawn off-screen: an (height, width, 3) uint8 array. camera: a dict with "
           "position, look_at, up (3,) and fov_deg, else the scene's. RuntimeError without a renderer.")
      .def("result", &PyTrial::result, "The TrialResult of the steps so far (the trial goes on).")
      .def_property_readonly("gains", &PyTrial::gains, "The PI's gains: {'kp', 'ki', 'kd', 'dt'} (N/m, N/(m s), N s/m, s).")
      .def_property_readonly("name", &PyTrial::name)
      .def_property_readonly("controller", &PyTrial::controller)
      .def_property_readonly("done", &PyTrial::done)
      .def_property_readonly("t", &PyTrial::time)
      .def("__repr__", &PyTrial::repr)
      .def("_repr_png_", &PyTrial::repr_png,
           "The trial now as PNG bytes (480 x 360, the scene's camera): what a notebook shows; None without a "
           "renderer.");

  m.def("run", &run, py::arg("scene"), py::arg("out") = py::none(), py::arg("threads") = py::none());
  // where the built-in meshes are read from: an installed package's share/keyhole
  m.def("asset_dir", &render::asset_dir);
  m.def("controllers", [] {
    std::vector<std::string> n;
    for (const control::Law& l : control::laws()) n.push_back(l.name);
    return n;
  });
}
