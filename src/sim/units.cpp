#include "sim/units.hpp"

#include <algorithm>
#include <charconv>

namespace keyhole::sim {

std::vector<WorkUnit> work_units(const std::vector<const Scene*>& variants) {
  std::vector<WorkUnit> units;
  for (std::size_t v = 0; v < variants.size(); ++v)
    for (std::size_t t = 0; t < variants[v]->trials.size(); ++t) units.push_back({v, t});
  return units;
}

bool in_shard(std::size_t unit_index, const ShardSpec& shard) {
  return unit_index % static_cast<std::size_t>(shard.n) == static_cast<std::size_t>(shard.k - 1);
}

bool parse_shard(const std::string& text, ShardSpec& out, std::string& why) {
  const std::size_t slash = text.find('/');
  const auto whole = [](const std::string& s, int& v) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
  };
  int k = 0, n = 0;
  if (slash == std::string::npos || !whole(text.substr(0, slash), k) || !whole(text.substr(slash + 1), n)) {
    why = "expected K/N (two whole numbers, e.g. 3/8), got '" + clip(text) + "'";
    return false;
  }
  if (n < 1 || n > 100000) {
    why = "N must be within [1, 100000], got " + std::to_string(n);
    return false;
  }
  if (k < 1 || k > n) {
    why = "K must be within [1, N] = [1, " + std::to_string(n) + "], got " + std::to_string(k);
    return false;
  }
  out = {k, n};
  return true;
}

}  // namespace keyhole::sim

namespace keyhole::sim {

bool select_trials(Scene& s, const std::vector<std::string>& names, std::string& why) {
  if (names.empty()) return true;
  for (const std::string& n : names) {
    const bool known = std::any_of(s.trials.begin(), s.trials.end(), [&](const TrialConfig& t) { return t.name == n; });
    if (known) continue;
    std::string all;
    for (std::size_t i = 0; i < s.trials.size(); ++i) {
      if (i == 12) {
        all += ", ... (" + std::to_string(s.trials.size()) + " in all)";
        break;
      }
      all += (i ? ", " : "") + s.trials[i].name;
    }
    why = "no trial named '" + clip(n) + "' in scene '" + s.name + "' (trials: " + all + ")";
    return false;
  }
  std::vector<TrialConfig> kept;
  for (const TrialConfig& t : s.trials)
    if (std::find(names.begin(), names.end(), t.name) != names.end()) kept.push_back(t);
  s.trials = std::move(kept);
  return true;
}

}  // namespace keyhole::sim

namespace keyhole::sim {

bool plan_run(const Scene& scene, const std::vector<std::string>& trials, RunPlan& out, std::string& why) {
  out = {};
  if (scene.sweep.enabled) {
    for (const SweepVariant& v : scene.sweep.variants) {
      out.variants.push_back(*v.scene);
      out.dirs.push_back("variants/" + v.dir);
    }
  } else {
    out.variants.push_back(scene);
    out.dirs.emplace_back();
  }
  for (std::size_t i = 0; i < out.variants.size(); ++i) {
    if (select_trials(out.variants[i], trials, why)) continue;
    if (scene.sweep.enabled) why += " (sweep variant " + scene.sweep.variants[i].dir + ")";
    return false;
  }
  std::vector<const Scene*> ptrs;
  for (const Scene& v : out.variants) ptrs.push_back(&v);
  out.units = work_units(ptrs);
  return true;
}

}  // namespace keyhole::sim
