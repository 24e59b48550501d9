#include "cli/interactive.hpp"

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/command.hpp"
#include "io/outputs.hpp"
#include "render/renderer.hpp"
#include "render/scene_frame.hpp"
#include "render/snapshot.hpp"
#include "sim/trial.hpp"

namespace keyhole::cli {

namespace {

using nlohmann::ordered_json;

ordered_json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

ordered_json state(const sim::Trial& t) {
  ordered_json j;
  j["t"] = t.time();
  j["mode"] = to_string(t.mode());
  j["W"] = vec(t.wrist());
  j["T"] = vec(t.tip());
  j["T_d"] = vec(t.target());
  j["e_mm"] = (t.target() - t.tip()).norm() * 1e3;
  ordered_json jh = ordered_json::array();
  for (int i = 0; i < 3; ++i) jh.push_back({t.J_hat()(i, 0), t.J_hat()(i, 1), t.J_hat()(i, 2)});
  j["J_hat"] = jh;
  j["F"] = vec(t.orifice_force());
  ordered_json q = ordered_json::array();
  for (int i = 0; i < 6; ++i) q.push_back(t.joints()[i]);
  j["q"] = q;
  const auto& r = t.result_so_far();
  if (t.done() && !r.stop_reason.empty()) j["stopped"] = r.stop_reason;
  return j;
}

void reply_error(std::ostream& out, const std::string& cmd, const std::string& why) {
  ordered_json j;
  j["ok"] = false;
  j["command"] = cmd;
  j["error"] = why;
  out << j.dump() << "\n" << std::flush;
}

// rows the console keeps: at 100 Hz logging, the last 50 to 100 s
constexpr std::size_t kRecentRows = 5000;

// std::getline, but a line longer than kMaxLineBytes keeps only its first
// kMaxLineBytes + 1 bytes (enough to refuse it): endless input cannot grow memory.
bool read_line(std::istream& in, std::string& line) {
  line.clear();
  std::streambuf* buf = in.rdbuf();
  bool any = false;
  for (;;) {
    const int ch = buf->sbumpc();
    if (ch == std::char_traits<char>::eof()) {
      if (!any) in.setstate(std::ios::eofbit);
      return any;
    }
    any = true;
    if (ch == '\n') return true;
    if (line.size() <= kMaxLineBytes) line += static_cast<char>(ch);
  }
}

const char* kHelp =
    "mode free|locked|adjust; move DX DY DZ (m); push FX FY FZ (N, 0 0 0 releases); "
    "step [N]; run SECONDS (real time); state; snapshot FILE.png; help; quit";

}  // namespace

int interactive(const std::shared_ptr<const sim::WorldModel>& model_ptr, const TrialConfig& cfg,
                std::istream& in, std::ostream& out) {
  const sim::WorldModel& model = *model_ptr;
  // an open-ended session: only the latest rows stay in memory (the snapshots' trail)
  sim::LogPolicy log;
  log.max_kept = kRecentRows;
  log.recent = true;
  sim::Trial trial(model_ptr, cfg, log);
  trial.unlimited();
  trial.set_mode(Mode::locked);
  std::unique_ptr<render::Renderer> renderer;  // started on the first snapshot
  const double dt = model.scene.dt;

  {
    ordered_json hello;
    hello["ok"] = true;
    hello["ready"] = model.scene.name;
    hello["help"] = kHelp;
    hello["state"] = state(trial);
    out << hello.dump() << "\n" << std::flush;
  }
  std::string line;
  while (read_line(in, line)) {
    const ParsedLine parsed = parse_command(line);
    const Command& c = parsed.cmd;
    const std::string& cmd = c.word;
    if (!parsed.error.empty()) {
      const bool unknown = parsed.error == "unknown command";
      reply_error(out, cmd, unknown ? parsed.error + " (" + kHelp + ")" : parsed.error);
      continue;
    }
    if (c.kind == Command::Kind::none) continue;  // blank lines and comments
    ordered_json reply;
    reply["ok"] = true;
    reply["command"] = cmd;
    if (c.kind == Command::Kind::quit) {
      out << reply.dump() << "\n" << std::flush;
      return 0;
    } else if (c.kind == Command::Kind::help) {
      reply["help"] = kHelp;
    } else if (c.kind == Command::Kind::state) {
      reply["state"] = state(trial);
    } else if (c.kind == Command::Kind::mode) {
      if (c.mode == "free") trial.set_mode(Mode::free);
      else if (c.mode == "locked") trial.set_mode(Mode::locked);
      else trial.set_mode(Mode::adjust);
      reply["state"] = state(trial);
    } else if (c.kind == Command::Kind::move) {
      const Vec3 dT(c.v[0], c.v[1], c.v[2]);
      if (!(dT.norm() <= 0.2)) {
        reply_error(out, cmd, "|dT| must be <= 0.2 m");
        continue;
      }
      trial.command(dT);
      reply["state"] = state(trial);
    } else if (c.kind == Command::Kind::push) {
      const Vec3 F(c.v[0], c.v[1], c.v[2]);
      if (!(F.norm() <= 100.0)) {
        reply_error(out, cmd, "|F| must be <= 100 N");
        continue;
      }
      trial.push(F);
      reply["push_N"] = vec(F);
    } else if (c.kind == Command::Kind::step || c.kind == Command::Kind::run) {
      const bool run = c.kind == Command::Kind::run;
      const double steps = run ? std::round(c.seconds / dt) : static_cast<double>(c.steps);
      if (steps > static_cast<double>(kMaxStepsPerCommand)) {
        reply_error(out, cmd, "too long: at most " + std::to_string(kMaxStepsPerCommand) +
                                  " steps at a time (time.dt = " + std::to_string(dt) + " s)");
        continue;
      }
      const auto n = static_cast<std::int64_t>(steps);
      const auto start = std::chrono::steady_clock::now();
      for (std::int64_t i = 0; i < n && !trial.done(); ++i) {
        trial.step();
        // run paces the simulation to the wall clock, as a real 1 kHz loop would
        if (run && (i % 10 == 9)) {
          std::this_thread::sleep_until(start + std::chrono::duration<double>((i + 1) * dt));
        }
      }
      reply["state"] = state(trial);
    } else if (c.kind == Command::Kind::snapshot) {
      const std::string& file = c.file;
      try {
        if (!renderer) renderer = io::require_renderer();
        const sim::Capture c = trial.capture_now();
        const render::Frame frame = render::build_frame(model, trial.result_so_far(), c);
        const int w = model.scene.render.enabled ? model.scene.render.width : 640;
        const int h = model.scene.render.enabled ? model.scene.render.height : 480;
        render::render_png(*renderer, frame, render::scene_camera(model.scene, frame), w, h, file);
        reply["file"] = file;
      } catch (const std::exception& e) {
        reply_error(out, cmd, e.what());
        continue;
      }
    }
    out << reply.dump() << "\n" << std::flush;
  }
  return 0;
}

}  // namespace keyhole::cli
