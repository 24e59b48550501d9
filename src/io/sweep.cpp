#include "io/sweep.hpp"

#include <algorithm>
#include <charconv>

#include <nlohmann/json.hpp>

namespace keyhole::io {

using nlohmann::ordered_json;

namespace {

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// a CSV field: quoted when it holds a separator, a quote or a line break
std::string field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

ordered_json opt(const std::optional<double>& v) { return v ? ordered_json(*v) : ordered_json(nullptr); }

}  // namespace

SweepTable sweep_table(const Scene& scene, const std::vector<std::vector<sim::TrialResult>>& results) {
  SweepTable t;
  t.paths = scene.sweep.paths;
  t.metric = scene.sweep.metric;
  for (ControllerType c : {ControllerType::wrist, ControllerType::tip, ControllerType::adaptive}) {
    const bool used = std::any_of(results.begin(), results.end(), [&](const auto& rs) {
      return std::any_of(rs.begin(), rs.end(), [&](const sim::TrialResult& r) { return r.controller == c; });
    });
    if (used) t.groups.push_back(c);
  }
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
      std::vector<sim::Observation> times, errors;
      for (const sim::TrialResult& r : results[v]) {
        if (r.controller != c) continue;
        ++cell.trials;
        const bool ok = r.status == sim::Status::converged && r.metrics.convergence_time;
        cell.converged += ok;
        times.push_back(ok ? sim::Observation{*r.metrics.convergence_time, false} : sim::Observation{bound, true});
        errors.push_back({r.metrics.final_error, false});
      }
      cell.convergence = sim::censored_median(times);
      cell.final_error = sim::censored_median(errors);
      row.groups.push_back(cell);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::optional<double> sweep_metric(const SweepTable& t, const SweepCell& c) {
  if (c.trials == 0) return std::nullopt;
  if (t.metric == "converged") return c.converged;
  if (t.metric == "median_final_error") return c.final_error.value ? std::optional<double>(*c.final_error.value * 1e3) : std::nullopt;
  return c.convergence.value;
}

std::string sweep_csv(const SweepTable& t) {
  std::string out = "variant";
  for (const std::string& p : t.paths) out += "," + field(p);
  for (ControllerType c : t.groups) {
    const std::string g = to_string(c);
    out += "," + g + "_trials," + g + "_converged," + g + "_median_convergence_time_s," + g +
           "_median_convergence_lower_bound_s," + g + "_median_final_error_mm";
  }
  out += "\n";
  for (const SweepRow& r : t.rows) {
    out += field(r.dir);
    for (const auto& v : r.values) out += "," + (v ? field(*v) : std::string());
    for (const SweepCell& c : r.groups) {
      out += "," + std::to_string(c.trials) + "," + std::to_string(c.converged) + ",";
      if (c.convergence.value) out += num(*c.convergence.value);
      out += ",";
      if (c.convergence.lower_bound) out += num(*c.convergence.lower_bound);
      out += ",";
      if (c.final_error.value) out += num(*c.final_error.value * 1e3);
    }
    out += "\n";
  }
  return out;
}

std::string sweep_json(const SweepTable& t) {
  ordered_json j;
  j["paths"] = t.paths;
  j["metric"] = t.metric;
  ordered_json rows = ordered_json::array();
  for (const SweepRow& r : t.rows) {
    ordered_json row;
    row["variant"] = r.dir;
    ordered_json vals = ordered_json::object();
    for (std::size_t i = 0; i < t.paths.size(); ++i)
      vals[t.paths[i]] = r.values[i] ? ordered_json(*r.values[i]) : ordered_json(nullptr);
    row["values"] = std::move(vals);
    ordered_json groups = ordered_json::object();
    for (std::size_t k = 0; k < t.groups.size(); ++k) {
      const SweepCell& c = r.groups[k];
      ordered_json g;
      g["trials"] = c.trials;
      g["converged"] = c.converged;
      g["median_convergence_time_s"] = opt(c.convergence.value);
      g["median_censored"] = !c.convergence.value && c.convergence.n > 0;
      if (c.convergence.lower_bound) g["median_lower_bound_s"] = *c.convergence.lower_bound;
      g["median_final_error_mm"] = c.final_error.value ? ordered_json(*c.final_error.value * 1e3) : ordered_json(nullptr);
      groups[to_string(t.groups[k])] = std::move(g);
    }
    row["controllers"] = std::move(groups);
    rows.push_back(std::move(row));
  }
  j["variants"] = std::move(rows);
  return j.dump(2) + "\n";
}

}  // namespace keyhole::io
