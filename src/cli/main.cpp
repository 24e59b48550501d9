// keyhole's command line: run, validate, probe, render.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/interactive.hpp"
#include "serve/server.hpp"
#include "io/build_info.hpp"
#include "io/execute.hpp"
#include "io/merge.hpp"
#include "io/output_dir.hpp"
#include "io/outputs.hpp"
#include "io/record.hpp"
#include "io/scene_file.hpp"
#include "io/sweep.hpp"
#include "plot/scene_frame.hpp"
#include "render/assets.hpp"
#include "render/renderer.hpp"
#include "render/snapshot.hpp"
#include "render/video.hpp"
#include "robot/export.hpp"
#include "scene/scene.hpp"
#include "parse/tree.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"
#include "sim/stats.hpp"

namespace {

using namespace keyhole;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

void print_errors(const SceneError& e) {
  std::cerr << format_diagnostics(e.diagnostics()) << "\n";
}

std::string fmt_mm(double m) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g mm", m * 1e3);
  return b;
}

void print_trial_line(const sim::TrialResult& r) {
  char conv[32] = "-";
  if (r.metrics.convergence_time) std::snprintf(conv, sizeof conv, "%.3f s", *r.metrics.convergence_time);
  char line[512];
  std::snprintf(line, sizeof line, "  %-16s %-9s %-14s final %-12s peak %-12s overshoot %-11s t_conv %s",
                r.name.c_str(), to_string(r.controller), sim::to_string(r.status),
                fmt_mm(r.metrics.final_error).c_str(), fmt_mm(r.metrics.peak_error).c_str(),
                fmt_mm(r.metrics.overshoot).c_str(), conv);
  std::cout << line;
  if (r.J_hat_updates > 0) std::cout << "  J_hat updates " << r.J_hat_updates;
  if (!r.stop_reason.empty()) std::cout << "  (stopped at " << r.end_time << " s: " << r.stop_reason << ")";
  std::cout << "\n";
}

std::string fmt_s(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g s", s);
  return b;
}

// The campaign's statistics, one line per convergence threshold (the summary's numbers):
//   campaign at 0.5 mm: tip 18.9 s (20/20), adaptive 15.8 s (20/20), tip/adaptive 1.19 [1.02, 1.41]
//   campaign at 0.5 mm: tip > 40 s (censored) (6/20), adaptive 20.3 s (19/20), tip/adaptive > 1.97 [>= 1.8]
void print_campaign(const Scene& s, const std::vector<sim::TrialResult>& results) {
  const sim::CampaignStats cs = sim::campaign_stats(s, results);
  for (std::size_t h = 0; h < cs.thresholds.size(); ++h) {
    const auto& ts = cs.thresholds[h];
    // the tolerance's line only when it is not one of the thresholds
    if (h == 0 && std::find(sim::kConvergenceThresholds.begin(), sim::kConvergenceThresholds.end(),
                            ts.threshold) != sim::kConvergenceThresholds.end())
      continue;
    std::cout << "  campaign at " << ts.threshold * 1e3 << " mm" << (h == 0 ? " (tolerance)" : "")
              << ":";
    for (std::size_t k = 0; k < cs.groups.size(); ++k) {
      const auto& m = ts.medians[k];
      std::cout << (k ? ", " : " ") << to_string(cs.groups[k].controller) << " "
                << (m.value ? fmt_s(*m.value) : m.lower_bound ? "> " + fmt_s(*m.lower_bound) + " (censored)" : "-")
                << " (" << ts.converged[k] << "/" << m.n << ")";
    }
    if (const auto& r = ts.tip_over_adaptive) {
      char b[96];
      std::cout << ", tip/adaptive ";
      if (r->value) {
        std::snprintf(b, sizeof b, "%.3g", *r->value);
        std::cout << b;
      } else if (r->lower_bound) {
        std::snprintf(b, sizeof b, "> %.3g", *r->lower_bound);
        std::cout << b;
      } else {
        std::cout << "-";
      }
      if (const auto& ci = r->ci) {
        // an undetermined end is left out: a one-sided interval prints as the bound it is
        if (ci->two_sided())
          std::snprintf(b, sizeof b, " [%.3g, %.3g]", *ci->lo, *ci->hi);
        else if (ci->lower_bound_only())
          std::snprintf(b, sizeof b, " [>= %.3g]", *ci->lo);
        else if (ci->upper_bound_only())
          std::snprintf(b, sizeof b, " [<= %.3g]", *ci->hi);
        else
          std::snprintf(b, sizeof b, " [undetermined]");
        std::cout << b << " (" << r->level * 100 << "% "
                  << (r->paired ? "paired bootstrap" : "bootstrap, unpaired: the controllers' starts differ") << ")";
      }
    }
    std::cout << "\n";
  }
}

// One line per variant of a sweep: its folder and, per controller group, the
// censored median convergence time and the converged count (the sweep.csv numbers).
void print_sweep(const Scene& s, const std::vector<std::vector<sim::TrialResult>>& results) {
  const io::SweepTable t = io::sweep_table(s, results);
  for (const io::SweepRow& r : t.rows) {
    std::cout << "  " << r.dir;
    for (std::size_t k = 0; k < t.groups.size(); ++k) {
      const io::SweepCell& c = r.groups[k];
      if (c.trials == 0) continue;
      std::cout << (k ? ", " : ": ") << to_string(t.groups[k]) << " "
                << (c.convergence.value ? fmt_s(*c.convergence.value)
                    : c.convergence.lower_bound ? "> " + fmt_s(*c.convergence.lower_bound) : "-")
                << " (" << c.converged << "/" << c.trials << ")";
    }
    std::cout << "\n";
  }
}

// SIGINT and SIGTERM during a run: blocked in every thread (this one starts before
// any other) and taken by one thread with sigwait(), which sets the flag that the
// trials poll; the run then removes its staging folder and exits 128 + the signal.
// Where nothing polls (reading the scene from a FIFO, a mesh, one long step), the
// watcher ends the process itself kGraceMs after the signal: nothing outside the
// staging folder has been touched then, the output swap is one rename, and the next
// run removes the staging folder a dead process left.
class SignalWatch {
 public:
  static constexpr int kGraceMs = 500;
  SignalWatch() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
    thread_ = std::thread([this] {
      int sig = 0;
      if (sigwait(&set_, &sig) != 0 || quitting_.load()) return;
      signal_ = sig;
      cancel_.store(true);
      std::unique_lock<std::mutex> lock(mutex_);
      if (ended_.wait_for(lock, std::chrono::milliseconds(kGraceMs), [this] { return quitting_.load(); })) return;
      const char msg[] = "keyhole: interrupted\n";
      [[maybe_unused]] const auto w = write(STDERR_FILENO, msg, sizeof msg - 1);
      _exit(128 + sig);
    });
  }
  // The signals stay blocked: a late one is ignored as the process ends.
  ~SignalWatch() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quitting_.store(true);
    }
    ended_.notify_all();
    if (!cancel_.load()) pthread_kill(thread_.native_handle(), SIGTERM);  // wakes sigwait
    thread_.join();
  }
  SignalWatch(const SignalWatch&) = delete;
  SignalWatch& operator=(const SignalWatch&) = delete;
  const std::atomic<bool>& cancel() const { return cancel_; }
  int exit_code() const { return 128 + signal_; }

 private:
  sigset_t set_;
  std::atomic<bool> cancel_{false}, quitting_{false};
  int signal_ = 0;  // written before cancel_ is set, read after
  std::mutex mutex_;
  std::condition_variable ended_;
  std::thread thread_;
};

// Bad command-line arguments: exit 2 with a message.
struct ArgError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What the pictures cannot draw as simulated: said on stderr, never fatal.
void print_scene_warnings(const Scene& s) {
  for (const Diagnostic& d : s.warnings) std::cerr << d.str() << "\n";
}

int cmd_validate(const std::string& scene_path, const std::vector<std::string>& sets,
                 const io::WorkCaps& caps, bool print) {
  const Scene s = load_scene(scene_path, sets);
  print_scene_warnings(s);
  sim::RunPlan plan;
  std::string why;
  if (!sim::plan_run(s, {}, plan, why)) throw ArgError(why);
  io::check_work(plan.variants, caps, scene_path, sets);  // what run would refuse, validate refuses
  for (const Scene& v : plan.variants) (void)sim::build_model(v);
  if (print) {  // the resolved scene alone on stdout, so that it can be saved and run
    std::cout << resolved_yaml_render(s);
    return kExitOk;
  }
  const std::size_t n = plan.variants.front().trials.size();
  std::cout << scene_path << ": ok (scene '" << s.name << "', ";
  if (s.sweep.enabled) std::cout << plan.variants.size() << " sweep variants of ";
  std::cout << n << " trial" << (n == 1 ? "" : "s") << ")\n";
  return kExitOk;
}

// The scene's robot as MJCF or URDF, to FILE (or stdout without --out).
int cmd_export(const std::string& scene_path, const std::vector<std::string>& sets, const std::string& format,
               const std::string& out) {
  const Scene s = load_scene(scene_path, sets);
  // the URDF's link visuals: the built-in meshes, by absolute path
  const std::string meshes = std::filesystem::absolute(render::asset_dir() + "/apollo").lexically_normal().string();
  const std::string text = format == "mjcf" ? robot::export_mjcf(s) : robot::export_urdf(s, meshes);
  if (out.empty()) {
    std::cout << text;
    return kExitOk;
  }
  std::ofstream f(out, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write '" + out + "'");
  std::cout << "keyhole: scene '" << s.name << "': wrote " << out << " (" << format << ")\n";
  return kExitOk;
}

// What `run` was asked beyond the scene: --trial, --shard.
struct RunChoice {
  std::vector<std::string> trials;
  std::string shard;      // "K/N"; empty: the whole run
  int progress_every = 0;  // --progress N: a line every N trials when stderr is no terminal
};

int cmd_run(const std::string& scene_path, const std::vector<std::string>& sets,
            const std::string& out_opt, int threads, const io::WorkCaps& caps, const RunChoice& choice) {
  SignalWatch signals;  // first: every thread started later has the signals blocked
  const Scene full = load_scene(scene_path, sets);
  print_scene_warnings(full);
  io::RunRequest req;
  req.scene_path = scene_path;
  req.overrides = sets;
  req.trials = choice.trials;
  req.shard = choice.shard;
  req.out = out_opt;
  req.threads = threads;
  req.caps = caps;
  req.cancel = &signals.cancel();
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto started = std::chrono::steady_clock::now();
  if (tty || choice.progress_every > 0) {
    // a bar redrawn in place on a terminal; elsewhere (with --progress N) one line
    // every N trials
    req.progress = [tty, every = choice.progress_every, started](std::size_t done, std::size_t total) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      const double rate = s > 0.0 ? static_cast<double>(done) / s : 0.0;
      const double eta = rate > 0.0 ? static_cast<double>(total - done) / rate : 0.0;
      char line[160];
      if (tty) {
        constexpr int kWidth = 30;
        const int fill = total ? static_cast<int>(kWidth * done / total) : kWidth;
        std::fprintf(stderr, "\rkeyhole: [%.*s%*s] %zu/%zu trials, %.3g trials/s, ETA %.0f s  ", fill,
                     "##############################", kWidth - fill, "", done, total, rate, eta);
        if (done == total) std::fprintf(stderr, "\n");
      } else if (done % static_cast<std::size_t>(every) == 0 || done == total) {
        std::snprintf(line, sizeof line, "keyhole: %zu/%zu trials, %.3g trials/s, ETA %.0f s\n", done, total,
                      rate, eta);
        std::fputs(line, stderr);
      }
    };
  }
  io::RunReport rep;
  try {
    rep = io::execute_run(full, req);
  } catch (const sim::Cancelled&) {
    const std::string shown = out_opt.empty() ? (std::filesystem::path("out") / full.name).string() : out_opt;
    std::cerr << "keyhole: interrupted; " << shown << " left as it was\n";
    return signals.exit_code();
  }
  const std::vector<std::string>& warnings = rep.warnings;
  const bool sharded = rep.shard.has_value();
  const bool sweep = full.sweep.enabled;
  const std::string& shown = rep.shown;
  const auto& results = rep.results;
  const auto& plan = rep.plan;
  const auto& units = rep.units;
  const std::size_t snapshots = rep.snapshots;
  for (const auto& w : warnings) std::cerr << "keyhole: warning: " << w << "\n";
  if (sharded) {
    std::cout << "keyhole: scene '" << full.name << "': shard " << rep.shard->k << "/" << rep.shard->n << ": wrote " << shown
              << " (" << units.size() << " of " << plan.units.size()
              << " trials; put the shards together with keyhole merge)\n";
    if (!sweep)
      for (const auto& r : results.front()) print_trial_line(r);
    return kExitOk;
  }
  if (sweep) {
    std::cout << "keyhole: scene '" << full.name << "': sweep of " << plan.variants.size() << " variants: wrote "
              << shown << " (sweep.csv, sweep.json, plots/, variants/*/, scene.resolved.yaml, run.json)\n";
    print_sweep(full, results);
    return kExitOk;
  }
  const Scene& s = plan.variants.front();
  std::cout << "keyhole: scene '" << s.name << "': wrote " << shown
            << " (summary.json, trials/*.csv, plots/" << (s.render.enabled ? ", snapshots/" : "")
            << (s.render.enabled && s.render.video ? ", videos/" : "") << ", scene.resolved.yaml, run.json)\n";
  if (s.render.enabled)
    std::cout << "keyhole: " << snapshots << " snapshot" << (snapshots == 1 ? "" : "s")
              << " written to " << (std::filesystem::path(shown) / "snapshots").string() << "\n";
  for (const auto& r : results.front()) print_trial_line(r);
  if (s.campaign.enabled) print_campaign(s, results.front());
  return kExitOk;
}

int cmd_merge(const std::string& out_opt, const std::vector<std::string>& shards) {
  const std::filesystem::path out = io::output_target(out_opt);
  const io::MergeReport rep = io::merge_shards(out, shards);
  for (const auto& w : rep.warnings) std::cerr << "keyhole: warning: " << w << "\n";
  std::cout << "keyhole: scene '" << rep.scene_name << "': merged " << rep.shards << " shard"
            << (rep.shards == 1 ? "" : "s") << " (" << rep.trials << " trials) into " << out_opt << "\n";
  return kExitOk;
}

// The trial `--trial NAME` names, or an argument error listing the scene's trials.
const TrialConfig& named_trial(const Scene& s, const std::string& name) {
  for (const auto& t : s.trials)
    if (t.name == name) return t;
  std::string names;
  for (const auto& t : s.trials) names += (names.empty() ? "" : ", ") + t.name;
  throw ArgError("--trial: no trial named '" + clip(name) + "' in scene '" + s.name + "' (trials: " +
                 names + ")");
}

// The scene's start pose as a trial: locked at W0 (settled there for physical orifices).
TrialConfig start_pose(const Scene& s, const std::string& name) {
  TrialConfig t;
  t.name = name;
  t.mode = Mode::locked;
  t.controller = s.controller;
  return t;
}

int cmd_probe(const std::string& scene_path, const std::vector<std::string>& sets,
              const std::string& trial_name, const std::string& out_file) {
  const Scene s = load_scene(scene_path, sets);
  const auto m = sim::make_model(s);
  const TrialConfig start = start_pose(s, "start");
  const TrialConfig* cfg = trial_name.empty() ? &start : &named_trial(s, trial_name);
  sim::Trial trial(m, *cfg);
  if (!trial_name.empty()) trial.finish();  // its end pose
  const sim::Probe p = sim::measure_jacobian(m, *cfg, trial.snapshot());
  const std::string json = io::probe_json(p);
  if (out_file.empty()) {
    std::cout << json;
  } else {
    io::write_text_atomic(out_file, json);
    std::cout << "keyhole: wrote " << out_file << "\n";
  }
  return kExitOk;
}

int cmd_render(const std::string& scene_path, const std::vector<std::string>& sets,
               const std::string& trial_name, double t, const std::string& out_file) {
  Scene s = load_scene(scene_path, sets);
  print_scene_warnings(s);
  const TrialConfig* cfg = &named_trial(s, trial_name);
  if (!(t >= 0.0 && t <= s.duration)) {
    char b[128];
    std::snprintf(b, sizeof b, "--time: must be within [0, %g] s, the scene's time.duration (got %g)",
                  s.duration, t);
    throw ArgError(b);
  }
  const TrialConfig trial = *cfg;
  std::unique_ptr<render::Renderer> renderer = io::require_renderer();
  // the trial up to T only (the run does not depend on its length), captured at T
  s.render.enabled = true;
  s.render.times = {t};
  s.duration = std::max(t, s.dt);
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, trial);
  const auto caps = render::snapshot_captures(s, r);
  if (caps.empty()) {
    char b[160];
    std::snprintf(b, sizeof b, "trial '%s' stopped at %g s (%s) before t = %g s: nothing to render",
                  r.name.c_str(), r.end_time, r.stop_reason.c_str(), t);
    throw std::runtime_error(b);
  }
  const render::Frame frame = render::build_frame(m, r, *caps.front().second);
  const std::filesystem::path out(out_file);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  render::render_png(*renderer, frame, render::scene_camera(s, frame), s.render.width,
                     s.render.height, out_file);
  std::cout << "keyhole: wrote " << out_file << " (trial '" << r.name << "' at " << t << " s, "
            << s.render.width << "x" << s.render.height << ")\n";
  return kExitOk;
}

// `keyhole render --from A --to B --out FILE.mp4|.gif`: the scene's render.video
// settings (or 30 fps, real time, render.width x height), the trial run up to B.
int cmd_render_clip(const std::string& scene_path, const std::vector<std::string>& sets,
                    const std::string& trial_name, double from, double to, const std::string& out_file) {
  Scene s = load_scene(scene_path, sets);
  print_scene_warnings(s);
  const TrialConfig trial = named_trial(s, trial_name);
  char b[200];
  if (!(from >= 0.0 && from < to && to <= s.duration)) {
    std::snprintf(b, sizeof b, "--from, --to: need 0 <= from < to <= %g s, the scene's time.duration (got %g, %g)",
                  s.duration, from, to);
    throw ArgError(b);
  }
  const std::string ext = std::filesystem::path(out_file).extension().string();
  if (ext != ".mp4" && ext != ".gif") throw ArgError("--out: a clip is written as .mp4 or .gif (got '" + out_file + "')");
  VideoConfig v = s.render.enabled && s.render.video ? *s.render.video : VideoConfig{};
  if (!(s.render.enabled && s.render.video)) {
    v.width = s.render.width;
    v.height = s.render.height;
  }
  v.format = ext == ".gif" ? VideoFormat::gif : VideoFormat::mp4;
  if (v.format == VideoFormat::mp4 && (v.width % 2 || v.height % 2)) {
    std::snprintf(b, sizeof b, "--out: an mp4 needs an even width and height (the scene gives %dx%d)", v.width, v.height);
    throw ArgError(b);
  }
  v.from = from;
  v.to = to;
  std::unique_ptr<render::Renderer> renderer = io::require_renderer();
  if (!render::ffmpeg_available())
    throw std::runtime_error("a clip needs ffmpeg: not found (install the Debian package ffmpeg)");
  // the trial up to B only (the run does not depend on its length), a frame per
  // speed / fps of trial time from A
  s.render.enabled = true;
  s.render.times.clear();
  s.render.video = v;
  s.duration = std::max(to, s.dt);
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, trial);
  const std::filesystem::path out(out_file);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  // written beside and renamed: a reader never sees half a video
  const std::string part = out_file + ".part-" + std::to_string(getpid());
  const std::size_t n = render::write_video(*renderer, m, r, part);
  if (n == 0) {
    std::snprintf(b, sizeof b, "trial '%s' stopped at %g s (%s) before t = %g s: nothing to render",
                  r.name.c_str(), r.end_time, r.stop_reason.c_str(), from);
    throw std::runtime_error(b);
  }
  std::filesystem::rename(part, out_file);
  std::cout << "keyhole: wrote " << out_file << " (trial '" << r.name << "' from " << from << " to "
            << to << " s, " << n << " frames at " << v.fps << " fps, " << v.width << "x" << v.height
            << ")\n";
  return kExitOk;
}

int cmd_interactive(const std::string& scene_path, const std::vector<std::string>& sets,
                    const std::string& trial_name) {
  const Scene s = load_scene(scene_path, sets);
  const auto m = sim::make_model(s);
  const TrialConfig start = start_pose(s, "session");
  const TrialConfig* cfg = trial_name.empty() ? &start : &named_trial(s, trial_name);
  // the console's `move` runs the trial's own law: an external one has none here
  if (cfg->controller.type == ControllerType::external)
    throw ArgError("--trial: trial '" + cfg->name + "' has an external controller, whose commands come from a "
                   "program (see docs/python.md); the console drives wrist, tip or adaptive");
  return cli::interactive(m, trial_name);
}

int cmd_serve(const std::string& scene_path, const std::vector<std::string>& sets, const serve::ServeOptions& o) {
  const Scene s = load_scene(scene_path, sets);
  const auto m = sim::make_model(s);
  const TrialConfig start = start_pose(s, "session");
  const TrialConfig* cfg = o.trial.empty() ? &start : &named_trial(s, o.trial);
  if (cfg->controller.type == ControllerType::external)
    throw ArgError("--trial: trial '" + cfg->name + "' has an external controller, whose commands come from a "
                   "program (see docs/python.md); the page drives wrist, tip or adaptive");
  try {
    return serve::serve(m, o, std::cout);
  } catch (const serve::ServeArgumentError& e) {
    throw ArgError(e.what());
  }
}

// A cap: a positive, finite number (CLI::PositiveNumber lets nan through, and a cap
// of nan or inf would switch the check off).
CLI::Validator positive_finite() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v <= 0.0)
          return "expected a positive, finite number, got '" + clip(text, 40) + "'";
        return {};
      },
      "POSITIVE", "positive finite");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"keyhole: a simulator for robotic keyhole surgery through an orifice of unknown behaviour"};
  app.require_subcommand(1);
  // the meshes' folder too: an installed keyhole reads its share/keyhole
  app.set_version_flag("--version", io::version_line() + "\nmeshes: " + render::asset_dir(),
                       "print the version, the git commit and the meshes' folder, then exit");
  std::string scene_path, out_dir;
  std::vector<std::string> sets;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));

  auto* run = app.add_subcommand("run", "run every trial of a scene and write its outputs");
  run->add_option("scene", scene_path, "scene file (YAML)")->required();
  auto* run_out = run->add_option("--out", out_dir, "output folder (default out/<scene name>)");
  run->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  run->add_option("--threads", threads, "trials run in parallel (outputs do not depend on it)")
      ->check(CLI::Range(1, 256));
  io::WorkCaps caps;
  run->add_option("--max-steps", caps.max_steps,
                  "refuse a run of more physics steps than this, all trials together (default 1e9)")
      ->check(positive_finite());
  run->add_option("--max-log-bytes", caps.max_log_bytes,
                  "refuse a run whose trial CSVs could exceed this many bytes (default 2 GiB)")
      ->check(positive_finite());
  RunChoice choice;
  run->add_option("--trial", choice.trials, "run only this trial (repeatable)");
  run->add_option("--progress", choice.progress_every,
                  "when stderr is not a terminal, print progress every N trials (a terminal gets a bar)")
      ->check(CLI::Range(1, 1000000000));
  run->add_option("--shard", choice.shard,
                  "run shard K of N (K/N, 1 <= K <= N) of the trials into a shard folder, for keyhole merge");

  std::string merge_out;
  std::vector<std::string> merge_shards;
  auto* merge = app.add_subcommand("merge", "put the shard folders of one run together into its outputs");
  merge->add_option("out", merge_out, "output folder")->required();
  merge->add_option("shards", merge_shards, "the shard folders (keyhole run --shard K/N), all N of them")
      ->required();

  auto* val = app.add_subcommand("validate", "check a scene and its overrides, write nothing");
  val->add_option("scene", scene_path, "scene file (YAML)")->required();
  val->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  val->add_option("--max-steps", caps.max_steps, "the cap on physics steps that run applies (default 1e9)")
      ->check(positive_finite());
  val->add_option("--max-log-bytes", caps.max_log_bytes, "the cap on trial CSV bytes that run applies (default 2 GiB)")
      ->check(positive_finite());
  bool print_resolved = false;
  val->add_flag("--print", print_resolved,
                "print the resolved scene (every default written out) as YAML on stdout");

  std::string trial_name, probe_out;
  auto* probe = app.add_subcommand("probe", "measure J at the start pose (or a trial's end) by small settled W moves");
  probe->add_option("scene", scene_path, "scene file (YAML)")->required();
  probe->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  probe->add_option("--trial", trial_name, "measure at the end pose of this trial");
  probe->add_option("--out", probe_out, "write the JSON here instead of stdout");

  std::string render_trial, render_out;
  double render_time = 0.0;
  std::optional<double> render_from, render_to;
  auto* rend = app.add_subcommand("render", "render one frame of a trial to a PNG file");
  rend->add_option("scene", scene_path, "scene file (YAML)")->required();
  rend->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  rend->add_option("--trial", render_trial, "the trial to run")->required();
  auto* time_opt = rend->add_option("--time", render_time, "trial time of the frame, s (0 to time.duration)");
  auto* from_opt = rend->add_option("--from", render_from, "start of a clip, s of trial time");
  auto* to_opt = rend->add_option("--to", render_to, "end of a clip, s of trial time (with --from)");
  time_opt->excludes(from_opt)->excludes(to_opt);
  from_opt->needs(to_opt);
  to_opt->needs(from_opt);
  rend->add_option("--out", render_out, "PNG file (--time), or MP4 / GIF file of a clip (--from, --to)")->required();

  std::string export_format, export_out;
  auto* exp = app.add_subcommand("export", "write the scene's robot and instrument as MJCF (MuJoCo) or URDF");
  exp->add_option("scene", scene_path, "scene file (YAML)")->required();
  exp->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  exp->add_option("--format", export_format, "mjcf or urdf")->required()->check(CLI::IsMember({"mjcf", "urdf"}));
  exp->add_option("--out", export_out, "file to write (default: stdout)");

  std::string session_trial;
  auto* inter = app.add_subcommand("interactive",
                                   "the adjust-mode console: commands on stdin, one JSON line each on stdout");
  inter->add_option("scene", scene_path, "scene file (YAML)")->required();
  inter->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  inter->add_option("--trial", session_trial, "start from this trial's start pose and controller");

  serve::ServeOptions serve_opt;
  auto* srv = app.add_subcommand("serve", "the console in a browser: a local HTTP + WebSocket server and its page");
  srv->add_option("scene", scene_path, "scene file (YAML)")->required();
  srv->add_option("--set", sets, "override a scene value before validation: PATH=VALUE (YAML)");
  srv->add_option("--trial", serve_opt.trial, "start from this trial's start pose and controller");
  srv->add_option("--port", serve_opt.port, "TCP port (0: a free one; the URL printed says which)")->capture_default_str();
  srv->add_option("--host", serve_opt.host, "IP address to listen on (anything but loopback warns)")->capture_default_str();
  srv->add_option("--speed", serve_opt.speed, "real-time factor, 0.01 to 100")->capture_default_str();
  srv->add_option("--rate", serve_opt.rate_hz, "state messages per second, 30 to 60")->capture_default_str();
  srv->add_option("--reach", serve_opt.reach, "how far from the tip a new target may lie, m (0 to 0.2)")->capture_default_str();
  srv->add_flag("--running", serve_opt.running, "start the clock at once (default: paused at t = 0 until the page runs it)");
  srv->add_option("--web-dir", serve_opt.web_dir, "the page's files (default: an installed keyhole's share/keyhole/web, else the source tree's web/)");
  srv->add_option("--latency-log", serve_opt.latency_log, "write the state-to-screen latency figures here at exit (JSON)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "keyhole: error: " << escape(e.what()) << "\n" << "run 'keyhole --help' for usage\n";
    return kExitBadInput;
  }

  try {
    if (*run) {
      // an empty --out is no folder, not the default out/<scene name> (as merge --out)
      if (run_out->count() && out_dir.empty()) throw io::OutputRefused("--out: empty path");
      return cmd_run(scene_path, sets, out_dir, threads, caps, choice);
    }
    if (*merge) return cmd_merge(merge_out, merge_shards);
    if (*val) return cmd_validate(scene_path, sets, caps, print_resolved);
    if (*probe) return cmd_probe(scene_path, sets, trial_name, probe_out);
    if (*inter) return cmd_interactive(scene_path, sets, session_trial);
    if (*srv) return cmd_serve(scene_path, sets, serve_opt);
    if (*exp) return cmd_export(scene_path, sets, export_format, export_out);
    if (*rend) {
      if (render_from) return cmd_render_clip(scene_path, sets, render_trial, *render_from, *render_to, render_out);
      if (time_opt->count() == 0) throw ArgError("render: give --time T (a PNG) or --from A --to B (a clip)");
      return cmd_render(scene_path, sets, render_trial, render_time, render_out);
    }
  } catch (const SceneError& e) {
    print_errors(e);
    return kExitBadInput;
  } catch (const ArgError& e) {
    std::cerr << "keyhole: error: " << escape(e.what()) << "\n";
    return kExitBadInput;
  } catch (const io::RunArgumentError& e) {
    std::cerr << "keyhole: error: " << escape(e.what()) << "\n";
    return kExitBadInput;
  } catch (const io::OutputRefused& e) {
    std::cerr << "keyhole: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const io::MergeRefused& e) {
    for (const auto& p : e.problems) std::cerr << "keyhole: error: merge: " << escape(p) << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "keyhole: error: " << escape(e.what()) << "\n";
    return kExitFailure;
  }
  return kExitFailure;
}
