#include "io/sweep.hpp"

#include "io/tracking_json.hpp"
#include "core/text.hpp"

#include <algorithm>
#include <charconv>

#include <nlohmann/json.hpp>

namespace keyhole::io {

using nlohmann::ordered_json;

namespace {

// a CSV field: quoted when it holds a separator, a quote or a line break
std::string field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

ordered_json opt(const std::optional<double>& v) { return v ? ordered_json(*v) : ordered_json(nullptr); }

}  // namespace

ordered_json tracking_json(const sim::TrackingStats& t) {
  ordered_json j;
  j["trials"] = t.trials;
  j["reached"] = t.reached;
  ordered_json rms;
  rms["mean"] = t.rms_mean * 1e3;
  rms["sd"] = t.rms_sd * 1e3;
  rms["ci"] = {t.rms_lo * 1e3, t.rms_hi * 1e3};
  rms["min"] = *std::min_element(t.rms.begin(), t.rms.end()) * 1e3;
  rms["max"] = *std::max_element(t.rms.begin(), t.rms.end()) * 1e3;
  j["rms_error_mm"] = std::move(rms);
  j["max_error_mm"] = t.max_error * 1e3;
  j["within_tolerance"] = t.within_tolerance;
  j["mean_lag_s"] = opt(t.mean_lag);
  return j;
}

std::string sweep_csv(const SweepTable& t) {
  std::string out = "variant";
  for (const std::string& p : t.paths) out += "," + field(p);
  for (std::size_t k = 0; k < t.groups.size(); ++k) {
    const std::string g = to_string(t.groups[k]);
    out += "," + g + "_trials," + g + "_converged," + g + "_median_convergence_time_s," + g +
           "_median_convergence_lower_bound_s," + g + "_median_final_error_mm";
    if (t.tracked[k])
      for (const char* k : {"_tracking_trials", "_tracking_reached", "_rms_error_mm", "_rms_error_sd_mm",
                            "_rms_error_ci_lo_mm", "_rms_error_ci_hi_mm", "_max_error_mm",
                            "_within_tolerance", "_mean_lag_s"})
        out += "," + g + k;
  }
  out += "\n";
  for (const SweepRow& r : t.rows) {
    out += field(r.dir);
    for (const auto& v : r.values) out += "," + (v ? field(*v) : std::string());
    for (std::size_t k = 0; k < r.groups.size(); ++k) {
      const SweepCell& c = r.groups[k];
      out += "," + std::to_string(c.trials) + "," + std::to_string(c.converged) + ",";
      if (c.convergence.value) out += shortest(*c.convergence.value);
      out += ",";
      if (c.convergence.lower_bound) out += shortest(*c.convergence.lower_bound);
      out += ",";
      if (c.final_error.value) out += shortest(*c.final_error.value * 1e3);
      if (!t.tracked[k]) continue;
      if (!c.tracking) {
        out += ",,,,,,,,,";  // this variant's trials of the group have no tracking metrics
        continue;
      }
      const sim::TrackingStats& m = *c.tracking;
      out += "," + std::to_string(m.trials) + "," + std::to_string(m.reached);
      for (double v : {m.rms_mean, m.rms_sd, m.rms_lo, m.rms_hi, m.max_error}) out += "," + shortest(v * 1e3);
      out += "," + shortest(m.within_tolerance) + ",";
      if (m.mean_lag) out += shortest(*m.mean_lag);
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
      if (c.tracking) g["tracking"] = tracking_json(*c.tracking);
      groups[to_string(t.groups[k])] = std::move(g);
    }
    row["controllers"] = std::move(groups);
    rows.push_back(std::move(row));
  }
  j["variants"] = std::move(rows);
  return j.dump(2) + "\n";
}

}  // namespace keyhole::io
