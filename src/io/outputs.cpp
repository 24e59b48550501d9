#include "io/outputs.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <optional>
#include <random>
#include <stdexcept>
#include <system_error>

#include <nlohmann/json.hpp>

#include "io/tracking_json.hpp"
#include "plot/plot.hpp"
#include "plot/scene_frame.hpp"
#include "render/renderer.hpp"
#include "sim/model.hpp"
#include "sim/stats.hpp"
#include "core/text.hpp"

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

}  // namespace

namespace {
ordered_json opt_json(const std::optional<double>& v) { return v ? ordered_json(*v) : ordered_json(nullptr); }

// a censored median: {"median_s": x, "median_censored": false} or
// {"median_s": null, "median_censored": true, "median_lower_bound_s": bound}
void put_median(ordered_json& j, const char* key, const sim::CensoredMedian& m) {
  j[key] = opt_json(m.value);
  j["median_censored"] = !m.value && m.n > 0;
  if (m.lower_bound) j["median_lower_bound_s"] = *m.lower_bound;
}

// the interval's form, so that a null end is never read as a number or as infinity
const char* ci_kind(const sim::RatioInterval& ci) {
  if (ci.two_sided()) return "two_sided";
  if (ci.lower_bound_only()) return "lower_bound_only";
  if (ci.upper_bound_only()) return "upper_bound_only";
  return "undetermined";
}

void put_ratio(ordered_json& j, const std::optional<sim::MedianRatio>& r) {
  if (!r) {
    j["median_ratio"] = nullptr;
    j["median_ratio_ci"] = nullptr;
    j["median_ratio_ci_kind"] = nullptr;
    return;
  }
  j["median_ratio"] = opt_json(r->value);
  if (r->lower_bound) j["median_ratio_lower_bound"] = *r->lower_bound;
  // [lo, hi]; a null end is undetermined (the kind says which statement is left)
  j["median_ratio_ci"] = r->ci ? ordered_json{opt_json(r->ci->lo), opt_json(r->ci->hi)} : ordered_json(nullptr);
  j["median_ratio_ci_kind"] = r->ci ? ordered_json(ci_kind(*r->ci)) : ordered_json(nullptr);
}

ordered_json campaign_block(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  if (!scene.campaign.enabled) return nullptr;
  const sim::CampaignStats cs = sim::campaign_stats(scene, results);
  ordered_json j;
  j["censor_bound_s"] = cs.censor_bound;
  const sim::ThresholdStats& status = cs.thresholds.front();
  // paired over starts unless the groups' starts differ (see campaign_stats); null
  // without a ratio (a campaign without both tip and adaptive)
  const auto& ratio = status.tip_over_adaptive;
  j["ratio_ci"] = {{"method", "percentile bootstrap"},
                   {"paired", ratio ? ordered_json(ratio->paired) : ordered_json(nullptr)},
                   {"level", sim::kConfidenceLevel},
                   {"resamples", sim::kBootstrapResamples}};
  ordered_json ctrls = ordered_json::object();
  for (std::size_t k = 0; k < cs.groups.size(); ++k) {
    const auto& g = cs.groups[k];
    ordered_json c;
    c["trials"] = g.trials.size();
    c["converged"] = g.converged;
    c["censored"] = status.medians[k].censored;
    c["diverged"] = g.diverged;
    put_median(c, "median_convergence_time_s", status.medians[k]);
    c["min_convergence_time_s"] = opt_json(g.min_time);
    c["max_convergence_time_s"] = opt_json(g.max_time);
    if (g.tracking) c["tracking"] = tracking_json(*g.tracking);  // a moving or measured target
    ctrls[to_string(g.controller)] = std::move(c);
  }
  j["controllers"] = std::move(ctrls);
  put_ratio(j, status.tip_over_adaptive);
  ordered_json th = ordered_json::array();
  for (std::size_t h = 1; h < cs.thresholds.size(); ++h) {
    const auto& ts = cs.thresholds[h];
    ordered_json t;
    t["threshold_mm"] = ts.threshold * 1e3;
    ordered_json per = ordered_json::object();
    for (std::size_t k = 0; k < cs.groups.size(); ++k) {
      ordered_json c;
      c["converged"] = ts.converged[k];
      c["censored"] = ts.medians[k].censored;
      put_median(c, "median_s", ts.medians[k]);
      per[to_string(cs.groups[k].controller)] = std::move(c);
    }
    t["controllers"] = std::move(per);
    put_ratio(t, ts.tip_over_adaptive);
    th.push_back(std::move(t));
  }
  j["thresholds"] = std::move(th);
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

std::string summary_json(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  ordered_json j;
  j["scene"] = scene.name;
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
    if (r.limited) t["time_saturated_s"] = r.time_saturated;  // robot.torque_limit / speed_limit
    if (r.time_out_of_view) t["time_out_of_view_s"] = *r.time_out_of_view;  // sensors.target.fov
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
    if (r.probe_final) {
      // the estimate against the orifice's J probed at the last sample
      t["J_probed_final"] = mat_json(r.probe_final->J);
      t["J_probed_final_t_s"] = r.probe_final_t;
      t["J_hat_error_final_F"] = (r.final_J_hat - r.probe_final->J).norm();
    }
    if (r.tracking) {
      // against the true target, from the first time the tip was within tolerance
      ordered_json k;
      k["from_s"] = opt_json(r.tracking->from);
      k["rms_error_mm"] = r.tracking->rms_error * 1e3;
      k["max_error_mm"] = r.tracking->max_error * 1e3;
      k["within_tolerance"] = r.tracking->within_tolerance;
      k["mean_lag_s"] = opt_json(r.tracking->mean_lag);
      t["tracking"] = std::move(k);
    }
    if (!r.log.empty()) {
      t["T0"] = vec_json(r.log.front().T);
      t["T_final"] = vec_json(r.log.back().T);
    }
    trials.push_back(std::move(t));
  }
  j["trials"] = std::move(trials);
  if (scene.campaign.enabled) j["campaign"] = campaign_block(scene, results);
  return j.dump(2) + "\n";
}

std::string csv_header(bool probed, bool measured) {
  std::string h =
      "t,W_x,W_y,W_z,Wd_x,Wd_y,Wd_z,T_x,T_y,T_z,Td_x,Td_y,Td_z,e,"
      "Jh_00,Jh_01,Jh_02,Jh_10,Jh_11,Jh_12,Jh_20,Jh_21,Jh_22,tau_1,tau_2,tau_3,F_x,F_y,F_z,"
      "q_1,q_2,q_3,q_4,q_5,q_6,e_axial,e_lateral";
  if (probed) h += ",Jp_00,Jp_01,Jp_02,Jp_10,Jp_11,Jp_12,Jp_20,Jp_21,Jp_22";
  // with sensors, what the controller measured beside the truth W, T
  if (measured) h += ",Wm_x,Wm_y,Wm_z,Tm_x,Tm_y,Tm_z,X_x,X_y,X_z";
  return h + "\n";
}

std::size_t csv_columns(bool probed, bool measured) {
  const std::string h = csv_header(probed, measured);
  return static_cast<std::size_t>(std::count(h.begin(), h.end(), ',')) + 1;
}

void append_csv_row(std::string& out, const sim::Sample& s, bool probed, bool measured) {
  auto vec = [&](const Vec3& v) {
    for (int i = 0; i < 3; ++i) {
      out += ',';
      append_shortest(out, v[i]);
    }
  };
  auto one = [&](double v) {
    out += ',';
    append_shortest(out, v);
  };
  append_shortest(out, s.t);
  vec(s.W);
  vec(s.W_d);
  vec(s.T);
  vec(s.T_d);
  one(s.e);
  for (int i = 0; i < 3; ++i) vec(s.J_hat.row(i).transpose());
  vec(s.tau);
  vec(s.F);
  for (int i = 0; i < 6; ++i) one(s.q[i]);
  one(s.e_axial);
  one(s.e_lateral);
  if (probed)
    for (int i = 0; i < 3; ++i) vec(s.J_p.row(i).transpose());
  if (measured) {
    vec(s.W_m);
    vec(s.T_m);
    vec(s.X);
  }
  out += '\n';
}

std::string trial_csv(const sim::TrialResult& r) {
  std::string out = csv_header(r.probed, r.measured);
  out.reserve(out.size() + r.log.size() * (r.probed ? 700 : 520));
  for (const auto& s : r.log) append_csv_row(out, s, r.probed, r.measured);
  return out;
}

CsvSink::CsvSink(const fs::path& path, FaultPoint& faults, bool probed, bool measured)
    : file_(std::make_unique<FileWriter>(path, faults)), probed_(probed), measured_(measured) {
  file_->append(csv_header(probed, measured));
}
CsvSink::~CsvSink() = default;

void CsvSink::write(const sim::Sample& s) {
  row_.clear();
  append_csv_row(row_, s, probed_, measured_);
  file_->append(row_);
}

void CsvSink::close() { file_->close(); }

void write_text_atomic(const fs::path& path, const std::string& text) {
  std::random_device rd;
  const fs::path tmp = path.string() + ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(rd());
  try {
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    {
      std::ofstream f(tmp, std::ios::binary);
      f << text;
      f.close();
      if (!f) throw std::runtime_error("cannot write " + tmp.string());
    }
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

std::vector<std::string> stage_outputs(Staging& staging, const Scene& scene,
                                       const std::vector<sim::TrialResult>& results,
                                       const OutputOptions& options, bool with_csv,
                                       const fs::path& rel) {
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
  const fs::path dir = staging.dir() / rel;
  fs::create_directories(dir / "trials");
  if (with_csv)
    for (const auto& r : results) staging.write_file(rel / "trials" / (r.name + ".csv"), trial_csv(r));
  staging.write_file(rel / "summary.json", summary_json(scene, results));
  auto warnings = plot::write_plots(dir, scene, results, options.gnuplot).warnings;
  std::size_t snapshots = 0;
  if (scene.render.enabled) snapshots = render::write_snapshots(*renderer, *model, results, dir);
  if (scene.render.enabled) render::write_videos(*renderer, *model, results, dir);
  if (options.snapshots_written) *options.snapshots_written = snapshots;
  return warnings;
}

std::vector<std::string> write_outputs(const fs::path& dir, const Scene& scene,
                                       const std::vector<sim::TrialResult>& results,
                                       const OutputOptions& options) {
  const fs::path target = output_target(dir.string());
  try {
    Staging staging(target);
    auto warnings = stage_outputs(staging, scene, results, options, true);
    staging.commit();
    return warnings;
  } catch (const OutputRefused&) {
    throw;
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("cannot write outputs to ") + target.string() + ": " + e.what());
  }
}

}  // namespace keyhole::io
