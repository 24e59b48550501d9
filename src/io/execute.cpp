#include "io/execute.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "io/merge.hpp"
#include "io/output_dir.hpp"
#include "io/outputs.hpp"
#include "io/record.hpp"
#include "io/scene_file.hpp"
#include "io/sweep.hpp"
#include "render/renderer.hpp"
#include "render/video.hpp"
#include "parse/tree.hpp"
#include "sim/model.hpp"

namespace keyhole::io {

namespace {

// Where time.duration was given: its --set override (the last wins), else its line in
// the scene file; the caps' errors point there.
SourceLoc duration_loc(const std::string& scene_path, const std::vector<std::string>& sets) {
  for (auto it = sets.rbegin(); it != sets.rend(); ++it)
    if (it->rfind("time.duration=", 0) == 0) return {"--set " + *it, 1, 1};
  std::ifstream f(scene_path);
  std::stringstream text;
  text << f.rdbuf();
  std::vector<Diagnostic> diags;
  const scene::SNode root = scene::parse_tree(text.str(), scene_path, diags);
  const scene::SNode* time = root.find("time");
  const scene::SNode* d = time ? time->find("duration") : nullptr;
  return d ? d->loc : SourceLoc{scene_path, 1, 1};
}

// A trial's rows to its CSV file and, when asked, to memory too.
class RowSink : public sim::SampleSink {
 public:
  RowSink(std::unique_ptr<CsvSink> csv, std::vector<sim::Sample>* rows) : csv_(std::move(csv)), rows_(rows) {}
  void write(const sim::Sample& s) override {
    csv_->write(s);
    if (rows_) rows_->push_back(s);
  }
  void close() { csv_->close(); }

 private:
  std::unique_ptr<CsvSink> csv_;
  std::vector<sim::Sample>* rows_;
};

}  // namespace

void check_work(const std::vector<Scene>& variants, const WorkCaps& caps, const std::string& scene_path,
                const std::vector<std::string>& sets) {
  // every variant of a sweep together
  const Scene& s = variants.front();
  sim::WorkEstimate w;
  double bytes = 0.0;
  std::size_t trials = 0;
  for (const Scene& v : variants) {
    const sim::WorkEstimate e = sim::estimate_work(v);
    w.steps += e.steps;
    w.rows += e.rows;
    bytes += e.rows * static_cast<double>(io::csv_row_bytes_max(v.probe_dt > 0.0, logs_measurements(v)));
    trials += v.trials.size();
  }
  const std::string count = s.campaign.enabled ? "the trial count (trials and campaign.trials_per_controller)"
                                               : "the trial count (trials)";
  std::vector<Diagnostic> diags;
  char b[512];
  if (w.steps > caps.max_steps) {
    std::snprintf(b, sizeof b,
                  "the run needs %.3g physics steps (%zu trials x (time.settle + time.duration)/time.dt, "
                  "plus the J-measurement holds), above the cap of %.3g: shorten time.duration, "
                  "raise time.dt, lower %s, or raise the cap with --max-steps",
                  w.steps, trials, caps.max_steps, count.c_str());
    diags.push_back({duration_loc(scene_path, sets), "time.duration", b});
  }
  if (bytes > caps.max_log_bytes) {
    std::snprintf(b, sizeof b,
                  "the run's trial CSVs may take %.3g bytes (%.3g rows x %zu columns, time.duration/"
                  "output.log_dt per trial), above the cap of %.3g: shorten time.duration, raise "
                  "output.log_dt, lower %s, or raise the cap with --max-log-bytes",
                  bytes, w.rows, io::csv_columns(s.probe_dt > 0.0, logs_measurements(s)), caps.max_log_bytes, count.c_str());
    diags.push_back({duration_loc(scene_path, sets), "time.duration", b});
  }
  if (!diags.empty()) throw SceneError(std::move(diags));
}

void check_runnable(const sim::RunPlan& plan) {
  std::vector<Diagnostic> diags;
  for (const sim::WorkUnit& u : plan.units) {
    if (u.variant != 0) break;  // a sweep's variants share the trials' controllers
    const std::size_t i = u.trial;
    const TrialConfig& t = plan.variants[0].trials[i];
    if (t.controller.type != ControllerType::external) continue;
    diags.push_back({t.loc, "trials." + std::to_string(i) + ".controller.type",
                     "trial '" + t.name + "' has an external controller: its commands come from a program "
                     "(keyhole.Trial or keyhole.run_trial in Python), so it cannot be run here; choose "
                     "wrist, tip or adaptive, or leave the trial out with --trial"});
  }
  if (!diags.empty()) throw SceneError(std::move(diags));
}

RunReport execute_run(const Scene& full, const RunRequest& req) {
  std::string why;
  sim::RunPlan plan;
  if (!sim::plan_run(full, req.trials, plan, why)) throw RunArgumentError("--trial: " + why);
  sim::ShardSpec shard;
  if (!req.shard.empty() && !sim::parse_shard(req.shard, shard, why)) throw RunArgumentError("--shard: " + why);
  const bool sharded = !req.shard.empty();
  const bool sweep = full.sweep.enabled;
  check_work(plan.variants, req.caps, req.scene_path, req.overrides);
  check_runnable(plan);
  // as the user gave it, for messages
  const std::string shown = req.out.empty() ? (std::filesystem::path("out") / full.name).string() : req.out;
  const std::filesystem::path out = output_target(shown);
  check_target(out);  // before anything runs or is written
  std::vector<std::unique_ptr<const sim::WorldModel>> models;
  std::vector<const sim::WorldModel*> model_ptrs;
  bool any_render = false, any_video = false;
  for (const Scene& v : plan.variants) {
    models.push_back(std::make_unique<const sim::WorldModel>(sim::build_model(v)));
    model_ptrs.push_back(models.back().get());
    any_render = any_render || v.render.enabled;
    any_video = any_video || (v.render.enabled && v.render.video);
  }
  // a scene that asks for snapshots needs a renderer (and ffmpeg for videos): say so
  // before the trials run
  std::unique_ptr<render::Renderer> renderer;
  if (any_render && !sharded) renderer = require_renderer();
  if (any_video && !sharded && !render::ffmpeg_available())
    throw std::runtime_error("render.video needs ffmpeg: not found (install the Debian package ffmpeg)");
  sim::RunOptions run;
  run.threads = req.threads;
  run.cancel = req.cancel;
  run.max_kept = kKeptRows;
  run.progress = req.progress;
  // the one list of work units; a shard takes its share of it
  std::vector<sim::WorkUnit> units;
  for (std::size_t i = 0; i < plan.units.size(); ++i)
    if (!sharded || sim::in_shard(i, shard)) units.push_back(plan.units[i]);
  std::vector<std::vector<sim::TrialResult>> results(plan.variants.size());
  std::size_t snapshots = 0;
  std::vector<std::string> warnings;
  {
    // the output phase starts here: trial CSVs stream into the staging folder
    Staging staging(out);
    for (const std::string& d : plan.dirs) std::filesystem::create_directories(staging.dir() / d / "trials");
    if (req.every_row) req.every_row->assign(units.size(), {});
    run.sink = [&](std::size_t i) -> std::unique_ptr<sim::SampleSink> {
      const sim::WorkUnit& u = units[i];
      const Scene& v = plan.variants[u.variant];
      return std::make_unique<RowSink>(
          std::make_unique<CsvSink>(staging.dir() / plan.dirs[u.variant] / "trials" / (v.trials[u.trial].name + ".csv"),
                                    staging.faults(), v.probe_dt > 0.0, logs_measurements(v)),
          req.every_row ? &(*req.every_row)[i] : nullptr);
    };
    run.close_sink = [](std::size_t, sim::SampleSink& sink) { static_cast<RowSink&>(sink).close(); };
    std::vector<sim::TrialResult> flat = sim::run_units(model_ptrs, units, run);
    for (std::size_t i = 0; i < units.size(); ++i) results[units[i].variant].push_back(std::move(flat[i]));
    for (std::size_t v = 0; v < plan.variants.size(); ++v) {
      if (sharded) {
        stage_shard_results(staging, results[v], plan.dirs[v]);
        continue;
      }
      OutputOptions opts;
      opts.renderer = renderer.get();
      opts.model = model_ptrs[v];
      std::size_t n = 0;
      opts.snapshots_written = &n;
      for (auto& w : stage_outputs(staging, plan.variants[v], results[v], opts, false, plan.dirs[v]))
        if (std::find(warnings.begin(), warnings.end(), w) == warnings.end()) warnings.push_back(w);
      snapshots += n;
    }
    if (sweep) {
      for (std::size_t v = 0; v < plan.variants.size(); ++v)
        staging.write_file(std::filesystem::path(plan.dirs[v]) / kResolvedName,
                           resolved_yaml_render(*full.sweep.variants[v].scene));
      if (!sharded) {
        const std::vector<std::string> w = stage_sweep_table(staging, full, results);
        warnings.insert(warnings.end(), w.begin(), w.end());
      }
    }
    staging.write_file(kResolvedName, resolved_yaml_render(full));
    RunInfo info;
    info.scene_file = req.scene_path;
    info.overrides = req.overrides;
    info.trials = req.trials;
    info.threads = req.threads;
    info.writer = req.writer;
    if (sharded) info.shard = shard;
    info.units = units.size();
    info.total_units = plan.units.size();
    stage_run_record(staging, info);
    if (req.cancel && req.cancel->load()) throw sim::Cancelled{};
    staging.commit();
  }
  RunReport rep;
  rep.plan = std::move(plan);
  if (sharded) rep.shard = shard;
  rep.units = std::move(units);
  rep.results = std::move(results);
  rep.snapshots = snapshots;
  rep.warnings = std::move(warnings);
  rep.shown = shown;
  return rep;
}

}  // namespace keyhole::io
