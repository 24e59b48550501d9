#include "io/merge.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "io/record.hpp"
#include "io/scene_file.hpp"
#include "render/renderer.hpp"
#include "io/results_file.hpp"
#include "io/sha256.hpp"
#include "io/sweep.hpp"
#include "plot/sweep_plot.hpp"
#include "plot/tracking_plot.hpp"
#include "sim/units.hpp"

namespace keyhole::io {

namespace fs = std::filesystem;

namespace {

std::string join_lines(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& p : v) s += (s.empty() ? "" : "\n") + p;
  return s;
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + p.string());
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A trial's CSV as a run writes it: below the header, numbers only (a run never writes
// a non-finite one; a shard's file could hold one written by hand, hash and all).
bool finite_csv(const std::string& csv) {
  const std::size_t body = csv.find('\n');
  if (body == std::string::npos) return true;
  for (std::size_t i = body; i < csv.size(); ++i) {
    const char c = static_cast<char>(csv[i] | 0x20);  // lower case
    if (c == 'n' || c == 'i') return false;            // nan, inf, infinity
  }
  return true;
}

std::string result_rel(const std::string& trial) { return "results/" + trial + ".bin"; }
std::string csv_rel(const std::string& trial) { return "trials/" + trial + ".csv"; }

}  // namespace

MergeRefused::MergeRefused(std::vector<std::string> p) : std::runtime_error(join_lines(p)), problems(std::move(p)) {}

void stage_shard_results(Staging& staging, const std::vector<sim::TrialResult>& results, const std::string& rel) {
  fs::create_directories(staging.dir() / rel / "results");
  for (const auto& r : results) staging.write_file(fs::path(rel) / result_rel(r.name), encode_result(r));
}

std::vector<std::string> stage_sweep_table(Staging& staging, const Scene& scene,
                                           const std::vector<std::vector<sim::TrialResult>>& results,
                                           const std::string& gnuplot) {
  const SweepTable t = sweep_table(scene, results);
  staging.write_file("sweep.csv", sweep_csv(t));
  staging.write_file("sweep.json", sweep_json(t));
  std::vector<std::string> warnings = plot::write_sweep_plots(staging.dir(), t, gnuplot, scene.plots.formats).warnings;
  for (std::string& w : plot::write_sweep_tracking_plot(staging.dir(), t, gnuplot, scene.plots.formats).warnings)
    warnings.push_back(std::move(w));
  return warnings;
}

MergeReport merge_shards(const fs::path& target, const std::vector<std::string>& shard_dirs,
                         const OutputOptions& options) {
  std::vector<std::string> problems;
  std::vector<RunRecord> recs;
  for (const std::string& d : shard_dirs) {
    fs::path dir;
    try {
      dir = output_target(d);
    } catch (const OutputRefused&) {
      dir = fs::absolute(d);
    }
    if (dir == target) {
      problems.push_back(d + ": is the merge's own output folder");
      continue;
    }
    try {
      RunRecord r = read_run_record(dir);
      r.dir = d;  // as given, for messages
      if (!r.shard) {
        problems.push_back(d + ": a complete output, not a shard (its run.json has no shard)");
        continue;
      }
      recs.push_back(std::move(r));
    } catch (const std::exception& e) {
      problems.push_back(d + ": not a keyhole shard folder: " + e.what());
    }
  }
  if (recs.empty()) {
    if (problems.empty()) problems.push_back("no shard folders given");
    throw MergeRefused(problems);
  }

  // one run: the same build, resolved scene, trial choice and shard count
  const RunRecord& ref = recs.front();
  const std::string refd = ref.dir.string();
  for (std::size_t i = 1; i < recs.size(); ++i) {
    const RunRecord& r = recs[i];
    const std::string d = r.dir.string();
    if (r.version != ref.version || r.commit != ref.commit)
      problems.push_back(d + ": made by keyhole " + r.version + " (commit " + r.commit + "), " + refd +
                         " by keyhole " + ref.version + " (commit " + ref.commit + ")");
    if (r.resolved_sha256 != ref.resolved_sha256)
      problems.push_back(d + ": from another scene than " + refd + " (their " + kResolvedName + " differ)");
    if (r.trials != ref.trials) problems.push_back(d + ": ran other trials (--trial) than " + refd);
    if (r.shard->n != ref.shard->n)
      problems.push_back(d + ": shard " + std::to_string(r.shard->k) + "/" + std::to_string(r.shard->n) + " of " +
                         std::to_string(r.shard->n) + " shards, " + refd + " is one of " +
                         std::to_string(ref.shard->n));
  }
  const int n = ref.shard->n;
  std::map<int, std::vector<const RunRecord*>> by_k;
  for (const RunRecord& r : recs)
    if (r.shard->n == n) by_k[r.shard->k].push_back(&r);
  for (const auto& [k, rs] : by_k) {
    if (rs.size() < 2) continue;
    std::string dirs;
    for (const RunRecord* r : rs) dirs += (dirs.empty() ? "" : ", ") + r->dir.string();
    problems.push_back("shard " + std::to_string(k) + "/" + std::to_string(n) + " given " +
                       std::to_string(rs.size()) + " times: " + dirs);
  }
  std::string missing;
  int n_missing = 0;
  for (int k = 1; k <= n; ++k) {
    if (by_k.count(k)) continue;
    if (++n_missing <= 20) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
  }
  if (n_missing > 20) missing += ", ... (" + std::to_string(n_missing) + " in all)";
  if (n_missing) problems.push_back("missing shard" + std::string(n_missing > 1 ? "s " : " ") + missing + " of " + std::to_string(n));
  if (!problems.empty()) throw MergeRefused(problems);

  // every file each shard lists, as it was written
  for (const RunRecord& r : recs) {
    for (const auto& [rel, sum] : r.files) {
      const fs::path p = r.dir / rel;
      std::string got;
      try {
        got = sha256_file(p);
      } catch (const std::exception&) {
        problems.push_back(r.dir.string() + ": " + rel + " is missing or unreadable");
        continue;
      }
      if (got != sum) problems.push_back(r.dir.string() + ": " + rel + " does not match its SHA-256 in run.json");
    }
  }
  if (!problems.empty()) throw MergeRefused(problems);

  // the run's units, from the resolved scene; unit i lies in shard i % n + 1
  const fs::path resolved = ref.dir / kResolvedName;
  const std::string resolved_text = read_file(resolved);
  const Scene full = parse_scene(resolved_text, resolved.string());
  std::string why;
  sim::RunPlan plan;
  if (!sim::plan_run(full, ref.trials, plan, why)) throw MergeRefused({refd + ": " + why});
  const std::vector<sim::WorkUnit>& units = plan.units;
  const auto unit_rel = [&](const sim::WorkUnit& u, const std::string& rel) {
    return (fs::path(plan.dirs[u.variant]) / rel).generic_string();
  };
  std::vector<const RunRecord*> shard_of(static_cast<std::size_t>(n) + 1);
  for (const auto& [k, rs] : by_k) shard_of[static_cast<std::size_t>(k)] = rs.front();
  std::vector<std::set<std::string>> listed(shard_of.size());
  for (const RunRecord& r : recs)
    for (const auto& f : r.files) listed[static_cast<std::size_t>(r.shard->k)].insert(f.first);

  std::vector<sim::TrialResult> results(units.size());
  for (std::size_t i = 0; i < units.size(); ++i) {
    const RunRecord& r = *shard_of[i % static_cast<std::size_t>(n) + 1];
    const std::string& name = plan.variants[units[i].variant].trials[units[i].trial].name;
    const std::string res = unit_rel(units[i], result_rel(name));
    const auto& files = listed[static_cast<std::size_t>(r.shard->k)];
    if (!files.count(res) || !files.count(unit_rel(units[i], csv_rel(name)))) {
      problems.push_back(r.dir.string() + ": lacks trial '" + name + "' (" + res + ")");
      continue;
    }
    try {
      results[i] = decode_result(read_file(r.dir / res), (r.dir / res).string());
    } catch (const std::runtime_error& e) {
      problems.push_back(e.what());
      continue;
    }
    // the plan says what each unit is; a file that says otherwise is not this run's
    const TrialConfig& cfg = plan.variants[units[i].variant].trials[units[i].trial];
    const bool same_slot = results[i].campaign.has_value() == cfg.campaign.has_value() &&
                           (!cfg.campaign || (results[i].campaign->group == cfg.campaign->group &&
                                              results[i].campaign->index == cfg.campaign->index));
    if (results[i].name != name)
      problems.push_back(r.dir.string() + ": " + res + " holds trial '" + results[i].name + "'");
    else if (!same_slot || results[i].controller != cfg.controller.type)
      problems.push_back(r.dir.string() + ": " + res + " holds another controller or campaign slot than trial '" +
                         name + "' of the scene");
  }
  if (!problems.empty()) throw MergeRefused(problems);

  MergeReport rep;
  rep.scene_name = full.name;
  rep.shards = recs.size();
  rep.trials = results.size();
  Staging staging(target);
  for (const std::string& d : plan.dirs) fs::create_directories(staging.dir() / d / "trials");
  std::vector<std::vector<sim::TrialResult>> by_variant(plan.variants.size());
  for (std::size_t i = 0; i < units.size(); ++i) {
    const std::string& name = plan.variants[units[i].variant].trials[units[i].trial].name;
    const RunRecord& r = *shard_of[i % static_cast<std::size_t>(n) + 1];
    const std::string csv_path = unit_rel(units[i], csv_rel(name));
    const std::string csv = read_file(r.dir / csv_path);
    if (!finite_csv(csv)) {
      problems.push_back(r.dir.string() + ": " + csv_path + " holds a non-finite number");
      continue;
    }
    staging.write_file(csv_path, csv);
    by_variant[units[i].variant].push_back(std::move(results[i]));
  }
  if (!problems.empty()) throw MergeRefused(problems);
  std::unique_ptr<render::Renderer> own_renderer;
  OutputOptions opts = options;
  if (!opts.renderer && std::any_of(plan.variants.begin(), plan.variants.end(), [](const Scene& v) { return v.render.enabled; })) {
    own_renderer = require_renderer();
    opts.renderer = own_renderer.get();
  }
  for (std::size_t v = 0; v < plan.variants.size(); ++v) {
    std::size_t shots = 0;
    opts.snapshots_written = &shots;
    opts.model = nullptr;
    for (auto& w : stage_outputs(staging, plan.variants[v], by_variant[v], opts, false, plan.dirs[v]))
      if (std::find(rep.warnings.begin(), rep.warnings.end(), w) == rep.warnings.end()) rep.warnings.push_back(w);
    rep.snapshots += shots;
  }
  if (full.sweep.enabled) {
    for (std::size_t v = 0; v < plan.variants.size(); ++v)
      staging.write_file(fs::path(plan.dirs[v]) / kResolvedName, resolved_yaml_render(*full.sweep.variants[v].scene));
    const std::vector<std::string> w = stage_sweep_table(staging, full, by_variant, options.gnuplot);
    rep.warnings.insert(rep.warnings.end(), w.begin(), w.end());
  }
  staging.write_file(kResolvedName, resolved_text);
  RunInfo info;
  info.writer = "keyhole merge";
  info.scene_file = ref.scene_file;
  info.overrides = ref.overrides;
  info.trials = ref.trials;
  info.units = info.total_units = units.size();
  for (const RunRecord& r : recs) info.merged_from.push_back(fs::absolute(r.dir).lexically_normal().string());
  stage_run_record(staging, info);
  staging.commit();
  return rep;
}

}  // namespace keyhole::io
