#include "cli/interactive.hpp"

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/outputs.hpp"
#include "render/renderer.hpp"
#include "render/scene_frame.hpp"
#include "render/snapshot.hpp"
#include "sim/trial.hpp"

namespace keyhole::cli {

namespace {

using nlohmann::ordered_json;

ordered_json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// Reads exactly `n` finite numbers from the rest of the line.
bool numbers(std::istringstream& is, int n, double* out, std::string& why) {
  for (int i = 0; i < n; ++i) {
    std::string tok;
    if (!(is >> tok)) {
      why = "expected " + std::to_string(n) + " numbers";
      return false;
    }
    std::size_t used = 0;
    try {
      out[i] = std::stod(tok, &used);
    } catch (...) {
      used = 0;
    }
    if (used != tok.size() || !std::isfinite(out[i])) {
      why = "not a finite number: '" + tok + "'";
      return false;
    }
  }
  std::string extra;
  if (is >> extra) {
    why = "unexpected '" + extra + "' after " + std::to_string(n) + " numbers";
    return false;
  }
  return true;
}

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

const char* kHelp =
    "mode free|locked|adjust; move DX DY DZ (m); push FX FY FZ (N, 0 0 0 releases); "
    "step [N]; run SECONDS (real time); state; snapshot FILE.png; help; quit";

}  // namespace

int interactive(const sim::WorldModel& model, const TrialConfig& cfg, std::istream& in,
                std::ostream& out) {
  // an open-ended session: only the latest rows stay in memory (the snapshots' trail)
  sim::LogPolicy log;
  log.max_kept = kRecentRows;
  log.recent = true;
  sim::Trial trial(model, cfg, log);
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
  while (std::getline(in, line)) {
    std::istringstream is(line);
    std::string cmd;
    if (!(is >> cmd) || cmd[0] == '#') continue;  // blank lines and comments
    ordered_json reply;
    reply["ok"] = true;
    reply["command"] = cmd;
    std::string why;
    if (cmd == "quit" || cmd == "exit") {
      out << reply.dump() << "\n" << std::flush;
      return 0;
    } else if (cmd == "help") {
      reply["help"] = kHelp;
    } else if (cmd == "state") {
      reply["state"] = state(trial);
    } else if (cmd == "mode") {
      std::string m, extra;
      is >> m;
      if (is >> extra) {
        reply_error(out, cmd, "unexpected '" + extra + "'");
        continue;
      }
      if (m == "free") trial.set_mode(Mode::free);
      else if (m == "locked") trial.set_mode(Mode::locked);
      else if (m == "adjust") trial.set_mode(Mode::adjust);
      else {
        reply_error(out, cmd, "expected free, locked or adjust, got '" + m + "'");
        continue;
      }
      reply["state"] = state(trial);
    } else if (cmd == "move") {
      double d[3];
      if (!numbers(is, 3, d, why)) {
        reply_error(out, cmd, why);
        continue;
      }
      const Vec3 dT(d[0], d[1], d[2]);
      if (dT.norm() > 0.2) {
        reply_error(out, cmd, "|dT| must be <= 0.2 m");
        continue;
      }
      trial.command(dT);
      reply["state"] = state(trial);
    } else if (cmd == "push") {
      double f[3];
      if (!numbers(is, 3, f, why)) {
        reply_error(out, cmd, why);
        continue;
      }
      const Vec3 F(f[0], f[1], f[2]);
      if (F.norm() > 100.0) {
        reply_error(out, cmd, "|F| must be <= 100 N");
        continue;
      }
      trial.push(F);
      reply["push_N"] = vec(F);
    } else if (cmd == "step" || cmd == "run") {
      std::string tok, extra;
      double amount = cmd == "step" ? 1.0 : 0.0;
      if (is >> tok) {
        std::size_t used = 0;
        try {
          amount = std::stod(tok, &used);
        } catch (...) {
          used = 0;
        }
        if (used != tok.size() || !std::isfinite(amount) || amount < 0) {
          reply_error(out, cmd, "expected a non-negative number, got '" + tok + "'");
          continue;
        }
      } else if (cmd == "run") {
        reply_error(out, cmd, "expected SECONDS");
        continue;
      }
      if (is >> extra) {
        reply_error(out, cmd, "unexpected '" + extra + "'");
        continue;
      }
      const auto n = static_cast<std::int64_t>(cmd == "step" ? std::llround(amount)
                                                             : std::llround(amount / dt));
      if (n > 100000000) {
        reply_error(out, cmd, "too long: at most 1e8 steps at a time");
        continue;
      }
      const auto start = std::chrono::steady_clock::now();
      for (std::int64_t i = 0; i < n && !trial.done(); ++i) {
        trial.step();
        // run paces the simulation to the wall clock, as a real 1 kHz loop would
        if (cmd == "run" && (i % 10 == 9)) {
          std::this_thread::sleep_until(start + std::chrono::duration<double>((i + 1) * dt));
        }
      }
      reply["state"] = state(trial);
    } else if (cmd == "snapshot") {
      std::string file, extra;
      if (!(is >> file) || (is >> extra)) {
        reply_error(out, cmd, "expected one FILE.png");
        continue;
      }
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
    } else {
      reply_error(out, cmd, std::string("unknown command (") + kHelp + ")");
      continue;
    }
    out << reply.dump() << "\n" << std::flush;
  }
  return 0;
}

}  // namespace keyhole::cli
