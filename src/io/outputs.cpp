#include "io/outputs.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <system_error>

#include <nlohmann/json.hpp>

#include "plot/plot.hpp"
#include "render/renderer.hpp"
#include "render/scene_frame.hpp"
#include "sim/model.hpp"

namespace keyhole::io {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {
ordered_json mat_json(const Mat3& m) {
  ordered_json rows = ordered_json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return rows;
}
ordered_json vec_json(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// shortest text that reads back to the same double: deterministic and exact
void put(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
}  // namespace

namespace {
ordered_json campaign_stats(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  if (!scene.campaign.enabled) return nullptr;
  ordered_json ctrls = ordered_json::object();
  std::vector<double> medians;
  for (ControllerType type : scene.campaign.controllers) {
    int n = 0, ok = 0;
    std::vector<double> t;
    const std::string prefix = std::string(to_string(type)) + "_";
    for (const auto& r : results) {
      if (r.name.rfind(prefix, 0) != 0 || r.controller != type) continue;
      ++n;
      if (r.status == sim::Status::converged && r.metrics.convergence_time) {
        ++ok;
        t.push_back(*r.metrics.convergence_time);
      }
    }
    ordered_json c;
    c["trials"] = n;
    c["converged"] = ok;
    if (t.empty()) {
      for (const char* k : {"median_convergence_time_s", "mean_convergence_time_s",
                            "min_convergence_time_s", "max_convergence_time_s"})
        c[k] = nullptr;
      medians.push_back(-1.0);
    } else {
      std::sort(t.begin(), t.end());
      const std::size_t m = t.size();
      const double median = m % 2 ? t[m / 2] : 0.5 * (t[m / 2 - 1] + t[m / 2]);
      double sum = 0.0;
      for (double v : t) sum += v;
      c["median_convergence_time_s"] = median;
      c["mean_convergence_time_s"] = sum / static_cast<double>(m);
      c["min_convergence_time_s"] = t.front();
      c["max_convergence_time_s"] = t.back();
      medians.push_back(median);
    }
    ctrls[to_string(type)] = std::move(c);
  }
  ordered_json j;
  j["controllers"] = std::move(ctrls);
  // the paper's comparison: the fixed-estimate tip law against the adaptive one
  const auto& cs = scene.campaign.controllers;
  const auto it = std::find(cs.begin(), cs.end(), ControllerType::tip);
  const auto ia = std::find(cs.begin(), cs.end(), ControllerType::adaptive);
  if (it != cs.end() && ia != cs.end() && medians[it - cs.begin()] > 0 && medians[ia - cs.begin()] > 0)
    j["median_ratio"] = medians[it - cs.begin()] / medians[ia - cs.begin()];
  else
    j["median_ratio"] = nullptr;
  return j;
}
}  // namespace

std::string probe_json(const sim::Probe& p) {
  ordered_json j;
  j["J_measured"] = mat_json(p.J);
  j["W"] = vec_json(p.W);
  j["T"] = vec_json(p.T);
  j["pivot"] = vec_json(p.pivot);
  return j.dump(2) + "\n";
}

std::string campaign_json(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  return campaign_stats(scene, results).dump(2);
}

std::string summary_json(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  ordered_json j;
  j["scene"] = scene.name;
  j["file"] = scene.file;
  j["seed"] = scene.seed;
  j["dt_s"] = scene.dt;
  j["duration_s"] = scene.duration;
  j["tolerance_mm"] = scene.metrics.tolerance * 1e3;
  ordered_json trials = ordered_json::array();
  for (const auto& r : results) {
    ordered_json t;
    t["name"] = r.name;
    t["controller"] = to_string(r.controller);
    t["mode"] = to_string(r.mode);
    t["orifice"] = to_string(r.orifice);
    t["status"] = sim::to_string(r.status);
    t["final_error_mm"] = r.metrics.final_error * 1e3;
    if (r.metrics.convergence_time) {
      t["convergence_time_s"] = *r.metrics.convergence_time;
    } else {
      t["convergence_time_s"] = nullptr;
    }
    t["peak_error_mm"] = r.metrics.peak_error * 1e3;
    t["overshoot_mm"] = r.metrics.overshoot * 1e3;
    t["max_orifice_force_N"] = r.max_orifice_force;
    t["peak_contact_pressure_kPa"] = r.peak_contact_pressure * 1e-3;
    t["peak_strain"] = r.peak_strain;
    t["time_over_force_limit_s"] = r.time_over_force_limit;
    t["settle_time_s"] = r.settle_time;
    t["final_J_hat"] = mat_json(r.final_J_hat);
    t["J_hat_updates"] = r.J_hat_updates;
    t["damped_solves"] = r.damped_solves;
    t["end_time_s"] = r.end_time;
    if (!r.stop_reason.empty()) t["stop_reason"] = r.stop_reason;
    if (r.probe_start) {
      t["J_measured_start"] = mat_json(r.probe_start->J);
      t["pivot_start"] = vec_json(r.probe_start->pivot);
    }
    if (!r.log.empty()) {
      t["T0"] = vec_json(r.log.front().T);
      t["T_final"] = vec_json(r.log.back().T);
    }
    trials.push_back(std::move(t));
  }
  j["trials"] = std::move(trials);
  if (scene.campaign.enabled) j["campaign"] = campaign_stats(scene, results);
  return j.dump(2) + "\n";
}

std::string trial_csv(const sim::TrialResult& r) {
  std::string out =
      "t,W_x,W_y,W_z,Wd_x,Wd_y,Wd_z,T_x,T_y,T_z,Td_x,Td_y,Td_z,e,"
      "Jh_00,Jh_01,Jh_02,Jh_10,Jh_11,Jh_12,Jh_20,Jh_21,Jh_22,tau_1,tau_2,tau_3,F_x,F_y,F_z\n";
  out.reserve(out.size() + r.log.size() * 400);
  for (const auto& s : r.log) {
    put(out, s.t);
    auto vec = [&](const Vec3& v) {
      for (int i = 0; i < 3; ++i) {
        out += ',';
        put(out, v[i]);
      }
    };
    vec(s.W);
    vec(s.W_d);
    vec(s.T);
    vec(s.T_d);
    out += ',';
    put(out, s.e);
    for (int i = 0; i < 3; ++i) vec(s.J_hat.row(i).transpose());
    vec(s.tau);
    vec(s.F);
    out += '\n';
  }
  return out;
}

namespace {
void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + p.string());
}
}  // namespace

void write_text_atomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp-" + std::to_string(getpid());
  try {
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    write_file(tmp, text);
    fs::rename(tmp, path);
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot write " + path.string() + ": " + e.what());
  }
}

std::unique_ptr<render::Renderer> require_renderer() {
  std::string why;
  auto r = render::make_renderer(&why);
  if (!r) {
    const std::string prefix = "renderer: ";
    if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
    throw std::runtime_error("rendering unavailable: " + (why.empty() ? std::string("no renderer") : why));
  }
  return r;
}

std::vector<std::string> write_outputs(const fs::path& dir, const Scene& scene,
                                       const std::vector<sim::TrialResult>& results,
                                       const OutputOptions& options) {
  std::vector<std::string> warnings;
  if (options.snapshots_written) *options.snapshots_written = 0;
  // the renderer and the model first: without them nothing is written at all
  std::unique_ptr<render::Renderer> own_renderer;
  render::Renderer* renderer = options.renderer;
  std::optional<sim::WorldModel> own_model;
  const sim::WorldModel* model = options.model;
  if (scene.render.enabled) {
    if (!renderer) {
      own_renderer = require_renderer();
      renderer = own_renderer.get();
    }
    if (!model) model = &own_model.emplace(sim::build_model(scene));
  }
  const fs::path target = fs::absolute(dir).lexically_normal();
  const fs::path parent = target.parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw std::runtime_error("cannot create " + parent.string() + ": " + ec.message());
  const std::string tag = "." + target.filename().string() + ".tmp-" + std::to_string(getpid());
  const fs::path staging = parent / tag;
  fs::remove_all(staging, ec);
  try {
    fs::create_directories(staging / "trials");
    write_file(staging / "summary.json", summary_json(scene, results));
    for (const auto& r : results) write_file(staging / "trials" / (r.name + ".csv"), trial_csv(r));
    warnings = plot::write_plots(staging, scene, results).warnings;
    std::size_t snapshots = 0;
    if (scene.render.enabled) snapshots = render::write_snapshots(*renderer, *model, results, staging);
    // swap in: the old output (if any) goes aside first, then is removed
    const fs::path old = parent / (tag + ".old");
    const bool had_old = fs::exists(target);
    if (had_old) fs::rename(target, old);
    fs::rename(staging, target);
    if (had_old) fs::remove_all(old);
    if (options.snapshots_written) *options.snapshots_written = snapshots;
  } catch (const std::exception& e) {
    fs::remove_all(staging, ec);
    throw std::runtime_error(std::string("cannot write outputs to ") + target.string() + ": " +
                             e.what());
  }
  return warnings;
}

}  // namespace keyhole::io
