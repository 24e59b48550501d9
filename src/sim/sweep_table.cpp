#include "sim/sweep_table.hpp"

#include <algorithm>

#include "control/laws.hpp"

namespace keyhole::sim {

SweepTable sweep_table(const Scene& scene, const std::vector<std::vector<TrialResult>>& results) {
  SweepTable t;
  t.paths = scene.sweep.paths;
  t.metric = scene.sweep.metric;
  // every law some variant runs, in the laws' table order
  for (const control::Law& law : control::laws()) {
    const ControllerType c = law.type;
    const bool used = std::any_of(results.begin(), results.end(), [&](const auto& rs) {
      return std::any_of(rs.begin(), rs.end(), [&](const TrialResult& r) { return r.controller == c; });
    });
    if (used) t.groups.push_back(c);
  }
  t.tracked.assign(t.groups.size(), false);
  for (std::size_t v = 0; v < scene.sweep.variants.size() && v < results.size(); ++v) {
    const SweepVariant& var = scene.sweep.variants[v];
    SweepRow row;
    row.dir = var.dir;
    for (const std::string& p : t.paths) {
      std::optional<std::string> val;
      for (const auto& [path, text] : var.values)
        if (path == p) val = text;
      row.values.push_back(val);
    }
    const double bound = var.scene->duration;
    for (ControllerType c : t.groups) {
      SweepCell cell;
      std::vector<Observation> times, errors;
      std::vector<const TrialResult*> members;
      for (const TrialResult& r : results[v]) {
        if (r.controller != c) continue;
        ++cell.trials;
        members.push_back(&r);
        const bool ok = r.status == Status::converged && r.metrics.convergence_time;
        cell.converged += ok;
        times.push_back(ok ? Observation{*r.metrics.convergence_time, false} : Observation{bound, true});
        errors.push_back({r.metrics.final_error, false});
      }
      cell.convergence = censored_median(times);
      cell.final_error = censored_median(errors);
      cell.tracking = tracking_stats(members, var.scene->seed);
      if (cell.tracking) t.tracked[row.groups.size()] = true;
      row.groups.push_back(cell);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::optional<double> sweep_metric(const SweepTable& t, const SweepCell& c) {
  if (c.trials == 0) return std::nullopt;
  if (t.metric == "converged") return c.converged;
  if (t.metric == "rms_tracking_error") return c.tracking ? std::optional<double>(c.tracking->rms_mean * 1e3) : std::nullopt;
  if (t.metric == "median_final_error") return c.final_error.value ? std::optional<double>(*c.final_error.value * 1e3) : std::nullopt;
  return c.convergence.value;
}

}  // namespace keyhole::sim
