// Where a trial's rows go: streamed to a sink, a bounded copy in memory, cancellation,
// and the work estimate behind the caps of `keyhole run`.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/outputs.hpp"
#include "paper_util.hpp"

namespace keyhole::testing {
namespace {

namespace fs = std::filesystem;

Scene log_scene() {
  Scene s = default_scene();
  s.name = "log";
  s.duration = 3.0;
  s.dt = 2e-3;
  s.log_dt = 0.01;  // a row every 5 steps: 301 rows
  TrialConfig t;
  t.name = "t";
  t.delta_T = Vec3(0.01, 0, 0);
  t.controller = s.controller;
  s.trials = {t};
  return s;
}

std::string row(const sim::Sample& s) {
  std::string out;
  io::append_csv_row(out, s, false);
  return out;
}

TEST(Log, StreamedCsvIsTheFullLogAndTheCopyIsThinned) {
  const Scene s = log_scene();
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult full = sim::run_trial(m, s.trials[0]);
  ASSERT_EQ(full.log.size(), 301u);

  const fs::path file = fs::temp_directory_path() / ("keyhole_log_" + std::to_string(getpid()) + ".csv");
  io::FaultPoint faults;
  sim::TrialResult thin;
  {
    io::CsvSink sink(file, faults, false);
    sim::LogPolicy log;
    log.sink = &sink;
    log.max_kept = 50;
    thin = sim::run_trial(m, s.trials[0], log);
    sink.close();
  }
  std::ifstream f(file, std::ios::binary);
  std::stringstream text;
  text << f.rdbuf();
  fs::remove(file);
  // the file holds every row, byte for byte what the in-memory path writes
  EXPECT_EQ(text.str(), io::trial_csv(full));

  // the copy: every 7th row (ceil(302 / 50)) and the last, nothing else differs
  ASSERT_LE(thin.log.size(), 50u);
  ASSERT_EQ(thin.log.size(), 44u);  // rows 0, 7, ..., 294 and 300
  for (std::size_t i = 0; i + 1 < thin.log.size(); ++i) EXPECT_EQ(row(thin.log[i]), row(full.log[7 * i]));
  EXPECT_EQ(row(thin.log.back()), row(full.log.back()));
  EXPECT_EQ(thin.end_time, full.end_time);
  EXPECT_EQ(thin.metrics.final_error, full.metrics.final_error);
  EXPECT_EQ(thin.metrics.convergence_time, full.metrics.convergence_time);
  EXPECT_EQ(io::summary_json(s, {thin}), io::summary_json(s, {full}));
}

TEST(Log, RecentWindowStaysBoundedInAnOpenEndedTrial) {
  const Scene s = log_scene();
  const auto m = sim::make_model(s);
  sim::LogPolicy log;
  log.max_kept = 20;
  log.recent = true;
  sim::Trial t(m, s.trials[0], log);
  t.unlimited();
  for (int i = 0; i < 5000; ++i) {
    t.step();
    const auto& kept = t.result_so_far().log;
    ASSERT_LE(kept.size(), 40u);
  }
  const auto& kept = t.result_so_far().log;
  EXPECT_GE(kept.size(), 20u);
  EXPECT_NEAR(kept.back().t, t.time(), 1e-12);  // the latest row is there
  for (std::size_t i = 1; i < kept.size(); ++i) EXPECT_NEAR(kept[i].t - kept[i - 1].t, 0.01, 1e-9);
}

TEST(Log, CancelStopsTrialsAndTheScene) {
  Scene s = log_scene();
  s.trials.push_back(s.trials[0]);
  s.trials[1].name = "u";
  const sim::WorldModel m = sim::build_model(s);
  std::atomic<bool> cancel{true};
  EXPECT_THROW(sim::run_trial(m, s.trials[0], {}, &cancel), sim::Cancelled);
  sim::RunOptions opt;
  opt.threads = 2;
  opt.cancel = &cancel;
  EXPECT_THROW(sim::run_scene(m, opt), sim::Cancelled);
  cancel = false;
  EXPECT_EQ(sim::run_scene(m, opt).size(), 2u);
}

TEST(Work, EstimateCountsSettlingProbeAndTrialSteps) {
  Scene s = log_scene();
  // 3 s / 2 ms = 1500 steps, and the J measurement's 6 holds of 1 s = 3000 steps
  sim::WorkEstimate w = sim::estimate_work(s);
  EXPECT_EQ(w.steps, 4500.0);
  EXPECT_EQ(w.rows, 302.0);  // an upper bound on the 301 rows written
  s.settle = 2.0;
  s.trials.push_back(s.trials[0]);
  w = sim::estimate_work(s);
  EXPECT_EQ(w.steps, 2 * (1000.0 + 4500.0));
  EXPECT_EQ(w.rows, 604.0);
  // the byte bound holds for the rows written
  const sim::TrialResult r = sim::run_trial(sim::build_model(log_scene()), log_scene().trials[0]);
  EXPECT_LE(io::trial_csv(r).size(), r.log.size() * io::csv_row_bytes_max(false) + io::csv_header(false).size());
}

}  // namespace
}  // namespace keyhole::testing
