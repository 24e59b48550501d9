#include "console/session.hpp"

#include "control/estimator.hpp"

#include <openssl/evp.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "io/outputs.hpp"
#include "plot/scene_frame.hpp"
#include "render/renderer.hpp"
#include "render/snapshot.hpp"

namespace keyhole::console {

namespace {

// rows the session keeps: at 100 Hz logging, the last 50 to 100 s (the snapshots' trail)
constexpr std::size_t kRecentRows = 5000;
constexpr double kMaxMove = 0.2;    // m, |move|, |target|
constexpr double kMaxPush = 100.0;  // N, |push|

Json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

Json ok(const std::string& word) {
  Json j;
  j["ok"] = true;
  j["command"] = word;
  return j;
}

Json error(const std::string& word, const std::string& why) {
  Json j;
  j["ok"] = false;
  j["command"] = word;
  j["error"] = why;
  return j;
}

// the scene's start pose: locked at W0 with the scene's controller
TrialConfig start_pose(const Scene& s) {
  TrialConfig t;
  t.name = "session";
  t.mode = Mode::locked;
  t.controller = s.controller;
  return t;
}

std::string base64(const std::string& bytes) {
  std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                reinterpret_cast<const unsigned char*>(bytes.data()),
                                static_cast<int>(bytes.size()));
  out.resize(static_cast<std::size_t>(n));
  return out;
}

}  // namespace

Session::Session(std::shared_ptr<const sim::WorldModel> model, const std::string& trial, bool paused, Aim aim)
    : model_(std::move(model)), aim_(aim), paused_(paused) {
  const Scene& s = model_->scene;
  // a physical orifice's region: past its entry (where the tip works), within the
  // radius its body holds the tissue at
  const orifice::OrificeModel& om = model_->orifice;
  if (aim_.region && om.physical()) {
    region_ = true;
    region_entry_ = om.entry;
    region_axis_ = om.axis.normalized();
    const std::span<const Vec3> rest = orifice::rest_nodes(om);
    region_radius_ = orifice::drawing(om, std::vector<Vec3>(rest.begin(), rest.end())).body.holding_radius;
  }
  TrialConfig cfg = start_pose(s);
  if (!trial.empty() && trial != "session") {
    bool found = false;
    for (const auto& t : s.trials)
      if (t.name == trial) {
        cfg = t;
        found = true;
      }
    if (!found) {
      std::string names;
      for (const auto& n : trial_names()) names += (names.empty() ? "" : ", ") + n;
      throw std::invalid_argument("no trial named '" + clip(trial) + "' in scene '" + s.name + "' (trials: " + names + ")");
    }
  }
  // the console's `move` runs the trial's own law: an external one has none here
  if (cfg.controller.type == ControllerType::external)
    throw std::invalid_argument("trial '" + cfg.name + "' has an external controller, whose commands come from a "
                                "program (see docs/python.md); the console drives wrist, tip or adaptive");
  trial_name_ = cfg.name;
  rebuild(cfg);
  generation_ = 0;
}

Session::~Session() = default;

void Session::end_renderer() { renderer_.reset(); }

std::vector<std::string> Session::trial_names() const {
  std::vector<std::string> names{"session"};
  for (const auto& t : model_->scene.trials)
    if (t.controller.type != ControllerType::external) names.push_back(t.name);
  return names;
}

void Session::rebuild(TrialConfig cfg) {
  // an open-ended session: only the latest rows stay in memory
  sim::LogPolicy log;
  log.max_kept = kRecentRows;
  log.recent = true;
  auto t = std::make_unique<sim::Trial>(model_, cfg, log);
  t->unlimited();
  // every session starts held where the trial starts; `mode` or `target` moves on
  t->set_mode(Mode::locked);
  trial_ = std::move(t);
  cfg_ = std::move(cfg);
  T_start_ = trial_->tip();
  undo_.clear();  // a new trial: the old targets are another trial's
  owed_ = 0.0;
  ++generation_;
}

std::string Session::aim_refusal(const Vec3& T) const {
  const auto mm = [](double m) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f mm", 1e3 * m);
    return std::string(b);
  };
  const double d = (T - trial_->tip()).norm();
  if (!(d <= aim_.reach))
    return "the target must lie within " + mm(aim_.reach) + " of the tip (it is " + mm(d) + " away)";
  if (!region_) return "";
  const Vec3 r = T - region_entry_;
  const double along = r.dot(region_axis_);
  if (along < 0.0) return "the target must lie past the orifice's entry, where the tip works (it is " + mm(-along) + " before it)";
  const double across = (r - along * region_axis_).norm();
  if (region_radius_ > 0.0 && across > region_radius_)
    return "the target must lie within the orifice's region, " + mm(region_radius_) + " of its axis (it is " +
           mm(across) + " from it)";
  return "";
}

Json Session::aim_json() const {
  Json j;
  j["reach"] = aim_.reach;
  if (region_) {
    j["region"] = {{"entry", vec(region_entry_)}, {"axis", vec(region_axis_)}, {"radius", region_radius_}};
  } else {
    j["region"] = nullptr;
  }
  return j;
}

bool Session::converged() const {
  return trial_->mode() == Mode::adjust && !trial_->done() &&
         (trial_->tip_target() - trial_->tip()).norm() <= model_->scene.metrics.tolerance;
}

Json Session::state_json() const {
  const sim::Trial& t = *trial_;
  Json j;
  j["t"] = t.time();
  j["mode"] = to_string(t.mode());
  j["W"] = vec(t.wrist());
  j["T"] = vec(t.tip());
  // free mode has no target
  if (has_target()) {
    j["T_d"] = vec(t.tip_target());
    j["e_mm"] = (t.tip_target() - t.tip()).norm() * 1e3;
  } else {
    j["T_d"] = nullptr;
    j["e_mm"] = nullptr;
  }
  Json jh = Json::array();
  for (int i = 0; i < 3; ++i) jh.push_back({t.J_hat()(i, 0), t.J_hat()(i, 1), t.J_hat()(i, 2)});
  j["J_hat"] = jh;
  j["F"] = vec(t.orifice_force());
  Json q = Json::array();
  for (int i = 0; i < 6; ++i) q.push_back(t.joints()[i]);
  j["q"] = q;
  j["converged"] = converged();
  j["paused"] = paused_;
  j["speed"] = speed_;
  if (t.done()) j["stopped"] = t.result_so_far().stop_reason;
  return j;
}

Json Session::stats_json() const {
  Json j;
  j["t"] = trial_->time();
  j["steps"] = steps_total_;
  // simulated seconds per wall second while the clock ran (1 = real time at speed 1)
  j["real_time_factor"] = wall_running_ > 0 ? sim_running_ / wall_running_ : 0.0;
  // wall seconds of computing per simulated second: below 1, the machine keeps up
  j["compute_per_sim_s"] =
      steps_total_ > 0 ? compute_ / (static_cast<double>(steps_total_) * model_->scene.dt) : 0.0;
  return j;
}

std::string Session::stopped_error() const {
  char t[32];
  std::snprintf(t, sizeof t, "%.4g", trial_->time());
  return "the trial stopped at t = " + std::string(t) + " s: " + trial_->result_so_far().stop_reason +
         "; 'reset' restarts it";
}

bool Session::idle() const {
  return !busy() && queue_.empty() && (paused_ || trial_->done());
}

void Session::submit(int caller, Order order, Right right, const Json& id, std::string_view line,
                     std::vector<Event>& out) {
  submit(caller, order, right, id, parse_command(line), out);
}

void Session::submit(int caller, Order order, Right right, const Json& id, const ParsedLine& p,
                     std::vector<Event>& out) {
  const Command& c = p.cmd;
  if (p.error.empty() && c.kind == Command::Kind::none) return;  // blank lines and comments
  // a pipe's lines keep their order: they wait behind a job and behind each other,
  // except a `stop` that comes while nothing waits
  const bool waiting = busy() || !queue_.empty();
  if (order == Order::ordered && waiting) {
    if (p.error.empty() && c.kind == Command::Kind::stop && queue_.empty()) {
      execute(caller, right, id, c, out);
      return;
    }
    queue_.push_back({caller, right, id, p});
    return;
  }
  if (!p.error.empty()) {
    const bool unknown = p.error == "unknown command";
    out.push_back({caller, id, error(c.word, unknown ? p.error + " (" + help_text() + ")" : p.error)});
    return;
  }
  if (right == Right::watch && !read_only(c.kind)) {
    out.push_back({caller, id, error(c.word, "this page is watching: another one controls the trial ('control' "
                                             "takes it when it is free)")});
    return;
  }
  // a terminal's or a page's command that changes the trial ends the running job
  if (busy() && !read_only(c.kind) && c.kind != Command::Kind::stop) end_job(out, true);
  execute(caller, right, id, c, out);
}

void Session::forget(int caller) {
  for (auto it = queue_.begin(); it != queue_.end();)
    it = it->caller == caller ? queue_.erase(it) : std::next(it);
  if (busy() && job_.caller == caller) job_ = Job{};
}

void Session::execute(int caller, Right right, const Json& id, const Command& c, std::vector<Event>& out) {
  using K = Command::Kind;
  const std::string& w = c.word;
  const auto reply = [&](Json j) { out.push_back({caller, id, std::move(j)}); };
  const sim::Trial& t = *trial_;
  // commands that need a running trial
  const bool moves = c.kind == K::mode || c.kind == K::move || c.kind == K::target || c.kind == K::undo ||
                     c.kind == K::push ||
                     c.kind == K::step || c.kind == K::run || c.kind == K::resume;
  if (moves && t.done()) return reply(error(w, stopped_error()));
  Json r = ok(w);
  switch (c.kind) {
    case K::none: return;
    case K::quit: quit_ = true; break;
    case K::help: r["help"] = help_text(); break;
    case K::state: break;
    case K::stats: r["stats"] = stats_json(); break;
    case K::control: r["control"] = right == Right::control; break;
    case K::stop:
      if (busy()) end_job(out, true);
      paused_ = true;
      break;
    case K::pause: paused_ = true; break;
    case K::resume:
      paused_ = false;
      owed_ = 0.0;
      break;
    case K::speed: speed_ = c.speed; break;
    case K::mode:
      // adjust entered from another mode targets the tip where it is: the target kept
      // from before (where free mode began, say) may be far from a tip pushed since
      if (c.name == "adjust" && t.mode() != Mode::adjust) trial_->command(Vec3::Zero());
      else trial_->set_mode(c.name == "free" ? Mode::free : c.name == "locked" ? Mode::locked : Mode::adjust);
      break;
    case K::move:
    case K::target: {
      const Vec3 d(c.v[0], c.v[1], c.v[2]);
      if (!(d.norm() <= kMaxMove)) return reply(error(w, "|dT| must be <= 0.2 m"));
      // target: relative to the tip at t = 0; move: to the tip now
      const Vec3 T = c.kind == K::target ? Vec3(T_start_ + d) : Vec3(t.tip() + d);
      if (const std::string why = aim_refusal(T); !why.empty()) return reply(error(w, why));
      // the target this one replaces, for undo (in adjust mode: the others have none)
      if (t.mode() == Mode::adjust) {
        if (undo_.size() == kUndoDepth) undo_.erase(undo_.begin());
        undo_.push_back(t.tip_target());
      }
      trial_->command(T - t.tip());
      r["T_d"] = vec(T);
      break;
    }
    case K::undo: {
      if (undo_.empty()) return reply(error(w, "nothing to undo: no move or target since the trial began"));
      if (t.mode() != Mode::adjust) return reply(error(w, "undo returns to an earlier target: in adjust mode only"));
      const Vec3 T = undo_.back();
      undo_.pop_back();
      trial_->command(T - t.tip());
      r["T_d"] = vec(T);
      break;
    }
    case K::push: {
      const Vec3 F(c.v[0], c.v[1], c.v[2]);
      if (!(F.norm() <= kMaxPush)) return reply(error(w, "|F| must be <= 100 N"));
      trial_->push(F);
      r["push_N"] = vec(F);
      break;
    }
    case K::step:
    case K::run: {
      const bool run = c.kind == K::run;
      const double dt = model_->scene.dt;
      const double n = run ? std::round(c.seconds / dt) : static_cast<double>(c.steps);
      if (n > static_cast<double>(kMaxStepsPerCommand))
        return reply(error(w, "too long: at most " + std::to_string(kMaxStepsPerCommand) +
                                  " steps at a time (time.dt = " + std::to_string(dt) + " s)"));
      if (n <= 0) break;
      job_ = Job{run ? Job::run : Job::step, caller, id, w, static_cast<std::int64_t>(n), c.every, 0};
      owed_ = 0.0;
      return;  // the reply comes when it ends
    }
    case K::reset:
    case K::trial:
    case K::controller:
    case K::estimator: {
      TrialConfig cfg = cfg_;
      std::string name = trial_name_;
      if (c.kind == K::trial) {
        bool found = false;
        for (const auto& n : trial_names()) found = found || n == c.name;
        if (!found) {
          std::string names;
          for (const auto& n : trial_names()) names += (names.empty() ? "" : ", ") + n;
          return reply(error(w, "no trial '" + c.name + "' (trials: " + names + ")"));
        }
        name = c.name;
        cfg = start_pose(model_->scene);
        for (const auto& s : model_->scene.trials)
          if (s.name == c.name) cfg = s;
      } else if (c.kind == K::controller) {
        for (int i = 0; i < 3; ++i)
          if (c.name == kControllerNames[i]) cfg.controller.type = static_cast<ControllerType>(i);
      } else if (c.kind == K::estimator) {
        // a new estimator starts from its kind's defaults
        for (const control::EstimatorKind* k : control::estimator_kinds())
          if (c.name == k->name && k->type != cfg.controller.estimator.type)
            cfg.controller.estimator = control::estimator_config(k->type);
        if (cfg.controller.type != ControllerType::adaptive)
          r["note"] = "the estimator runs with controller adaptive only";
      }
      try {
        if (busy()) end_job(out, true);
        rebuild(cfg);
        trial_name_ = name;
      } catch (const std::exception& e) {
        return reply(error(w, e.what()));
      }
      r["trial"] = trial_name_;
      r["controller"] = to_string(cfg_.controller.type);
      r["estimator"] = to_string(cfg_.controller.estimator.type);
      break;
    }
    case K::snapshot: {
      try {
        r.update(snapshot(c));
      } catch (const std::exception& e) {
        return reply(error(w, e.what()));
      }
      break;
    }
  }
  if (c.kind != K::help && c.kind != K::stats && c.kind != K::control && c.kind != K::snapshot)
    r["state"] = state_json();
  reply(std::move(r));
}

Json Session::snapshot(const Command& c) {
  if (!renderer_) renderer_ = io::require_renderer();
  const sim::WorldModel& model = *model_;
  const sim::Capture cap = trial_->capture_now();
  const render::Frame frame = render::build_frame(model, trial_->result_so_far(), cap);
  const int w = model.scene.render.enabled ? model.scene.render.width : 640;
  const int h = model.scene.render.enabled ? model.scene.render.height : 480;
  const render::Camera camera = render::scene_camera(model.scene, frame, meshes_);
  Json r;
  if (!c.file.empty()) {
    render::render_png(*renderer_, frame, camera, w, h, c.file);
    r["file"] = c.file;
    return r;
  }
  // the PNG itself, in the reply: through a private file, removed at once
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path tmp = std::filesystem::temp_directory_path() /
                                    ("keyhole-snapshot-" + std::to_string(::getpid()) + "-" +
                                     std::to_string(counter++) + ".png");
  render::render_png(*renderer_, frame, camera, w, h, tmp.string());
  std::ifstream in(tmp, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  r["png"] = base64(bytes);
  r["width"] = w;
  r["height"] = h;
  return r;
}

void Session::steps(std::int64_t n, std::vector<Event>& out) {
  const auto start = std::chrono::steady_clock::now();
  std::int64_t done = 0;
  for (; done < n && !trial_->done(); ++done) {
    trial_->step();
    if (busy()) {
      --job_.left;
      ++job_.done;
      if (job_.every > 0 && job_.done % job_.every == 0) {
        Json j;
        j["event"] = "state";
        j["command"] = job_.word;
        j["state"] = state_json();
        out.push_back({job_.caller, job_.id, std::move(j), true});
      }
      if (job_.left <= 0) {
        ++done;
        break;
      }
    }
  }
  compute_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  steps_total_ += done;
  if (busy() && (job_.left <= 0 || trial_->done())) end_job(out, false);
}

void Session::end_job(std::vector<Event>& out, bool interrupted) {
  const Job j = job_;
  job_ = Job{};
  Json r = trial_->done() ? error(j.word, stopped_error()) : ok(j.word);
  if (interrupted) r["interrupted"] = true;
  r["steps"] = j.done;
  r["state"] = state_json();
  out.push_back({j.caller, j.id, std::move(r)});
}

void Session::advance(double wall, std::vector<Event>& out) {
  const double dt = model_->scene.dt;
  if (job_.kind == Job::step) {
    steps(std::min(job_.left, kStepChunk), out);
  } else if ((job_.kind == Job::run || !paused_) && !trial_->done()) {
    // the clock: real time at the speed factor; a machine too slow falls behind by at
    // most kMaxLag instead of catching up in a burst
    owed_ = std::min(owed_ + wall * speed_ / dt, kMaxLag / dt);
    auto n = static_cast<std::int64_t>(std::floor(owed_));
    if (job_.kind == Job::run) n = std::min(n, job_.left);
    owed_ -= static_cast<double>(n);
    wall_running_ += wall;
    sim_running_ += static_cast<double>(n) * dt;
    if (n > 0) steps(n, out);
  } else if (busy()) {
    end_job(out, false);  // a run on a trial that has stopped
  }
  drain(out);
}

void Session::drain(std::vector<Event>& out) {
  while (!busy() && !queue_.empty()) {
    Queued q = std::move(queue_.front());
    queue_.pop_front();
    const ParsedLine& p = q.parsed;
    if (!p.error.empty()) {
      const bool unknown = p.error == "unknown command";
      out.push_back({q.caller, q.id, error(p.cmd.word, unknown ? p.error + " (" + help_text() + ")" : p.error)});
    } else if (q.right == Right::watch && !read_only(p.cmd.kind)) {
      out.push_back({q.caller, q.id, error(p.cmd.word, "this page is watching")});
    } else {
      execute(q.caller, q.right, q.id, p.cmd, out);
    }
    if (quit_) return;
  }
}

}  // namespace keyhole::console
