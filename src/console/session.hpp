// The console's session: one trial driven by the command language (command.hpp), for
// every transport (stdin, a pipe, the WebSocket of `keyhole serve`). It owns the
// trial, its clock (paused, a speed factor, the run and step jobs) and the callers'
// queues; a transport hands it lines and the wall time that passed, and writes out
// the events it returns.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "console/command.hpp"
#include "render/mesh.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"

namespace keyhole::render {
class Renderer;
}

namespace keyhole::console {

using Json = nlohmann::ordered_json;

// A reply or a streamed state line, for one caller.
struct Event {
  int caller = 0;   // the transport's id of who sent the command
  Json id;          // the request's own id (WebSocket), null on stdin
  Json msg;         // the console's JSON: {"ok":..., "command":..., ...} or {"event":"state", ...}
  bool partial = false;  // a state line of `run ... every N`; the reply comes later
};

// How a caller's commands meet a running `run` or `step`: an ordered caller (a pipe)
// waits for its end, in order, except `stop`, which ends it; an interrupting caller (a
// terminal, a page) ends it with any command that changes the trial.
enum class Order { ordered, interrupting };

// Who may change the trial: the transport decides (a page that watches may not).
enum class Right { control, watch };

// Where the console's `move` and `target` may put the tip's target. A terminal's or a
// pipe's console takes any target within kMaxMove of the tip; the page (`keyhole
// serve`) keeps a click's target near the tip and inside the orifice's region.
struct Aim {
  double reach = 0.2;   // m, the most a new target may lie from the tip
  bool region = false;  // a physical orifice's target past its entry and within its holding radius
};

class Session {
 public:
  // `trial`: a trial of the scene, or "" / "session" for the scene's start pose
  // (locked at W0). Throws std::invalid_argument naming the scene's trials for an
  // unknown one or a trial with an external controller.
  Session(std::shared_ptr<const sim::WorldModel> model, const std::string& trial, bool paused, Aim aim = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // One line from `caller`. Replies (now, or when its job ends) go to `out`.
  void submit(int caller, Order order, Right right, const Json& id, std::string_view line,
              std::vector<Event>& out);
  void submit(int caller, Order order, Right right, const Json& id, const ParsedLine& parsed,
              std::vector<Event>& out);
  // `wall` seconds of real time passed: the clock's steps at the speed factor (at most
  // kMaxLag of simulated time behind), a step job's next chunk, then queued lines.
  void advance(double wall, std::vector<Event>& out);
  // A caller left: its queued lines go, its running job ends without a reply.
  void forget(int caller);

  // nothing to do until the next line: no job, no resumed clock, nothing queued
  bool idle() const;
  bool busy() const { return job_.kind != Job::none; }
  bool stepping() const { return job_.kind == Job::step; }
  // a job runs or lines wait for it
  bool waiting() const { return busy() || !queue_.empty(); }
  bool quit() const { return quit_; }
  // Ends the renderer (started by the first snapshot) on the calling thread: its GL
  // context is current on the thread that made the snapshots, which must end it.
  void end_renderer();

  const sim::Trial& trial() const { return *trial_; }
  const sim::WorldModel& model() const { return *model_; }
  const std::string& trial_name() const { return trial_name_; }
  std::vector<std::string> trial_names() const;
  const TrialConfig& config() const { return cfg_; }
  bool paused() const { return paused_; }
  double speed() const { return speed_; }
  void set_speed(double s) { speed_ = s; }  // real-time factor, [kMinSpeed, kMaxSpeed]
  // in adjust mode, the tip is within metrics.tolerance of its target
  bool converged() const;
  // free mode has no target
  bool has_target() const { return trial_->mode() != Mode::free; }
  // counts the trial's rebuilds (reset, trial, controller, estimator): a transport
  // resends the scene when it changes
  std::uint64_t generation() const { return generation_; }
  // the aim's rule for the page: {"reach": m, "region": {"entry", "axis", "radius"} or null}
  Json aim_json() const;
  // why a target at T (robot frame) is refused, or "" (reach, then region)
  std::string aim_refusal(const Vec3& T) const;
  // targets `undo` returns to, the latest last
  std::size_t undo_depth() const { return undo_.size(); }
  static constexpr std::size_t kUndoDepth = 64;

  // the console's state object (SI units, J_hat as rows)
  Json state_json() const;
  // the clock's figures: simulated / wall time while it ran, compute per simulated second
  Json stats_json() const;

  static constexpr double kMaxLag = 0.25;        // s of simulated time owed at most
  static constexpr std::int64_t kStepChunk = 2000;  // steps of a `step` job per advance

 private:
  struct Job {
    enum Kind { none, step, run } kind = none;
    int caller = 0;
    Json id;
    std::string word;
    std::int64_t left = 0;   // steps
    std::int64_t every = 0;  // a state line every so many steps (0: none)
    std::int64_t done = 0;
  };
  struct Queued {
    int caller;
    Right right;
    Json id;
    ParsedLine parsed;
  };
  void execute(int caller, Right right, const Json& id, const Command& c, std::vector<Event>& out);
  void rebuild(TrialConfig cfg);
  void steps(std::int64_t n, std::vector<Event>& out);
  void end_job(std::vector<Event>& out, bool interrupted);
  void drain(std::vector<Event>& out);
  std::string stopped_error() const;
  Json snapshot(const Command& c);

  std::shared_ptr<const sim::WorldModel> model_;
  std::string trial_name_;
  TrialConfig cfg_;
  std::unique_ptr<sim::Trial> trial_;
  std::unique_ptr<render::Renderer> renderer_;  // started on the first snapshot
  render::MeshCache meshes_;                     // the orifice's body, for the camera
  Vec3 T_start_ = Vec3::Zero();  // m, the tip at t = 0 (`target` is relative to it)
  Aim aim_;
  // the orifice's region for the aim: the channel's entry and axis and the radius it
  // is held at (0: no radius; region_ false: a kinematic plant, no region)
  bool region_ = false;
  Vec3 region_entry_ = Vec3::Zero(), region_axis_ = Vec3::UnitY();
  double region_radius_ = 0.0;
  std::vector<Vec3> undo_;  // the targets before each move or target, the latest last
  bool paused_ = true;
  double speed_ = 1.0;
  double owed_ = 0.0;  // steps the clock owes (fractional)
  Job job_;
  std::deque<Queued> queue_;
  std::uint64_t generation_ = 0;
  bool quit_ = false;
  // the clock's figures
  double wall_running_ = 0.0, sim_running_ = 0.0, compute_ = 0.0;
  std::int64_t steps_total_ = 0;
};

}  // namespace keyhole::console
