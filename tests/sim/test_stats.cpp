// Censored campaign statistics against hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "io/outputs.hpp"
#include "scene/scene.hpp"
#include "sim/metrics.hpp"
#include "sim/stats.hpp"

using namespace keyhole;
using sim::Observation;

namespace {
std::vector<Observation> times(std::initializer_list<double> v, int censored = 0, double bound = 40.0) {
  std::vector<Observation> o;
  for (double x : v) o.push_back({x, false});
  for (int i = 0; i < censored; ++i) o.push_back({bound, true});
  return o;
}
}  // namespace

TEST(CensoredMedian, OddAndEvenCounts) {
  const auto odd = sim::censored_median(times({5.0, 1.0, 3.0}));
  ASSERT_TRUE(odd.value);
  EXPECT_EQ(*odd.value, 3.0);
  EXPECT_EQ(odd.n, 3);
  EXPECT_EQ(odd.censored, 0);
  const auto even = sim::censored_median(times({4.0, 1.0, 3.0, 2.0}));
  ASSERT_TRUE(even.value);
  EXPECT_EQ(*even.value, 2.5);
  EXPECT_FALSE(sim::censored_median({}).value);
  EXPECT_FALSE(sim::censored_median({}).lower_bound);
}

TEST(CensoredMedian, CensoredTrialsCountAsSlowest) {
  // 1, 2, (>40), (>40) , 3: sorted 1 2 3 >40 >40, median 3, the two censored counted
  const auto m = sim::censored_median(times({2.0, 1.0, 3.0}, 2));
  ASSERT_TRUE(m.value);
  EXPECT_EQ(*m.value, 3.0);
  EXPECT_EQ(m.n, 5);
  EXPECT_EQ(m.censored, 2);
  // dropping them would have given 2
  EXPECT_EQ(*sim::censored_median(times({2.0, 1.0, 3.0})).value, 2.0);
}

TEST(CensoredMedian, MoreThanHalfCensoredIsABound) {
  // 1, 2, >40, >40, >40: the median is censored, known only to exceed 40
  const auto m = sim::censored_median(times({1.0, 2.0}, 3));
  EXPECT_FALSE(m.value);
  ASSERT_TRUE(m.lower_bound);
  EXPECT_EQ(*m.lower_bound, 40.0);
  EXPECT_EQ(m.censored, 3);
  // exactly half of an even count: the upper middle is censored, median > (2 + 40)/2
  const auto h = sim::censored_median(times({1.0, 2.0}, 2));
  EXPECT_FALSE(h.value);
  ASSERT_TRUE(h.lower_bound);
  EXPECT_EQ(*h.lower_bound, 21.0);
  // all censored
  const auto all = sim::censored_median(times({}, 4));
  EXPECT_FALSE(all.value);
  EXPECT_EQ(*all.lower_bound, 40.0);
}

TEST(MedianRatio, PointEstimateAndBounds) {
  const auto r = sim::median_ratio(times({4.0, 6.0, 8.0}), times({1.0, 2.0, 3.0}), 1);
  ASSERT_TRUE(r.value);
  EXPECT_DOUBLE_EQ(*r.value, 3.0);
  EXPECT_EQ(r.level, 0.95);
  EXPECT_EQ(r.resamples, sim::kBootstrapResamples);
  // the resampled medians are sample values: the ratio lies in [4/3, 8/1]
  ASSERT_TRUE(r.lo && r.hi);
  EXPECT_GE(*r.lo, 4.0 / 3.0);
  EXPECT_LE(*r.hi, 8.0);
  EXPECT_LE(*r.lo, *r.value);
  EXPECT_GE(*r.hi, *r.value);

  // numerator median censored: a lower bound 40 / 2, and an interval unbounded above
  const auto c = sim::median_ratio(times({1.0}, 2), times({1.0, 2.0, 3.0}), 1);
  EXPECT_FALSE(c.value);
  ASSERT_TRUE(c.lower_bound);
  EXPECT_DOUBLE_EQ(*c.lower_bound, 20.0);
  ASSERT_TRUE(c.lo);
  EXPECT_FALSE(c.hi);
  // denominator median censored: no ratio, no bound
  const auto d = sim::median_ratio(times({1.0, 2.0, 3.0}), times({1.0}, 2), 1);
  EXPECT_FALSE(d.value);
  EXPECT_FALSE(d.lower_bound);
  // empty sample: nothing
  const auto e = sim::median_ratio({}, times({1.0}), 1);
  EXPECT_FALSE(e.value);
  EXPECT_FALSE(e.lo);
}

TEST(MedianRatio, BootstrapIsDeterministicAndShrinksWithN) {
  // two spread samples: tip around 2x adaptive
  std::vector<Observation> a, b;
  for (int i = 0; i < 20; ++i) {
    a.push_back({10.0 + 0.5 * ((i * 7) % 20), false});
    b.push_back({5.0 + 0.25 * ((i * 11) % 20), false});
  }
  const auto r1 = sim::median_ratio(a, b, 2024), r2 = sim::median_ratio(a, b, 2024);
  ASSERT_TRUE(r1.lo && r1.hi && r1.value);
  EXPECT_EQ(*r1.lo, *r2.lo);  // bit-identical for a seed
  EXPECT_EQ(*r1.hi, *r2.hi);
  EXPECT_LT(*r1.lo, *r1.value);
  EXPECT_GT(*r1.hi, *r1.value);
  const auto other = sim::median_ratio(a, b, 2025);
  EXPECT_TRUE(*other.lo != *r1.lo || *other.hi != *r1.hi);  // the seed matters
  // the same distribution sampled 4x as often: the interval narrows (about 1/2)
  std::vector<Observation> a4, b4;
  for (int k = 0; k < 4; ++k) {
    a4.insert(a4.end(), a.begin(), a.end());
    b4.insert(b4.end(), b.begin(), b.end());
  }
  const auto r4 = sim::median_ratio(a4, b4, 2024);
  EXPECT_LT(*r4.hi - *r4.lo, 0.75 * (*r1.hi - *r1.lo));
  EXPECT_LE(*r4.lo, *r4.value);
  EXPECT_GE(*r4.hi, *r4.value);
}

TEST(Metrics, ConvergenceAtEachThreshold) {
  // e(t) = 10 mm - t (mm per s) for t = 0 .. 10 s, then stays at 0: crosses 2 mm at
  // t = 8, 1 mm at t = 9, 0.5 mm at t = 9.5
  sim::MetricsAccumulator m(0.5e-3, Vec3::Zero(), Vec3(0.01, 0, 0));
  const Vec3 Td(0.01, 0, 0);
  for (int k = 0; k <= 2000; ++k) {
    const double t = k * 0.01;
    const double e = std::max(0.0, 0.01 - 1e-3 * t);
    m.add(t, Td - Vec3(e, 0, 0), Td);
  }
  const auto r = m.result();
  ASSERT_TRUE(r.convergence_time);
  // within one sample (rounding of the samples at the crossing)
  EXPECT_NEAR(*r.convergence_time, 9.5, 0.0101);
  ASSERT_TRUE(r.convergence_at[0] && r.convergence_at[1] && r.convergence_at[2]);
  EXPECT_NEAR(*r.convergence_at[0], 9.5, 0.0101);
  EXPECT_NEAR(*r.convergence_at[1], 9.0, 0.0101);
  EXPECT_NEAR(*r.convergence_at[2], 8.0, 0.0101);

  // leaving 2 mm again at the end: only that threshold restarts
  sim::MetricsAccumulator n(0.5e-3, Vec3::Zero(), Vec3(0.01, 0, 0));
  n.add(0.0, Td, Td);
  n.add(1.0, Td - Vec3(1.5e-3, 0, 0), Td);
  const auto q = n.result();
  EXPECT_FALSE(q.convergence_time);
  EXPECT_FALSE(q.convergence_at[0]);
  EXPECT_FALSE(q.convergence_at[1]);
  ASSERT_TRUE(q.convergence_at[2]);
  EXPECT_EQ(*q.convergence_at[2], 0.0);
}

TEST(CampaignStats, MembershipIsDataAndCensoredTrialsCount) {
  Scene s = default_scene();
  s.seed = 3;
  s.duration = 10.0;
  s.campaign.enabled = true;
  s.campaign.trials_per_controller = 3;
  expand_campaign(s);
  ASSERT_EQ(s.trials.size(), 6u);
  for (std::size_t i = 0; i < s.trials.size(); ++i) {
    ASSERT_TRUE(s.trials[i].campaign);
    EXPECT_EQ(s.trials[i].campaign->group, static_cast<int>(i / 3));
    EXPECT_EQ(s.trials[i].campaign->index, static_cast<int>(i % 3));
  }
  // results named unlike the generator's, in a shuffled order: grouping uses the slot
  const double tc[6] = {4.0, 2.0, 3.0, 1.0, -1.0, -1.0};  // -1: never converged
  std::vector<sim::TrialResult> rs;
  for (int i : {5, 0, 3, 1, 4, 2}) {
    sim::TrialResult r;
    r.name = "x" + std::to_string(i);
    r.campaign = s.trials[static_cast<std::size_t>(i)].campaign;
    r.controller = s.trials[static_cast<std::size_t>(i)].controller.type;
    if (tc[i] > 0) {
      r.status = sim::Status::converged;
      r.metrics.convergence_time = tc[i];
      for (auto& c : r.metrics.convergence_at) c = tc[i];
    }
    rs.push_back(r);
  }
  sim::TrialResult outsider;  // a `trials:` entry, not in the campaign
  outsider.status = sim::Status::converged;
  outsider.metrics.convergence_time = 0.1;
  rs.push_back(outsider);

  const auto cs = sim::campaign_stats(s, rs);
  EXPECT_EQ(cs.censor_bound, 10.0);
  ASSERT_EQ(cs.groups.size(), 2u);
  ASSERT_EQ(cs.groups[0].trials.size(), 3u);
  EXPECT_EQ(cs.groups[0].trials[0]->name, "x0");
  EXPECT_EQ(cs.groups[0].trials[2]->name, "x2");
  EXPECT_EQ(cs.groups[0].converged, 3);
  EXPECT_EQ(cs.groups[1].converged, 1);
  EXPECT_EQ(*cs.groups[0].min_time, 2.0);
  EXPECT_EQ(*cs.groups[0].max_time, 4.0);
  ASSERT_EQ(cs.thresholds.size(), 1 + sim::kConvergenceThresholds.size());
  for (const auto& ts : cs.thresholds) {
    ASSERT_TRUE(ts.medians[0].value);
    EXPECT_EQ(*ts.medians[0].value, 3.0);
    // adaptive: 1, >10, >10: censored median, no ratio, a ratio interval from 0
    EXPECT_FALSE(ts.medians[1].value);
    EXPECT_EQ(*ts.medians[1].lower_bound, 10.0);
    EXPECT_EQ(ts.medians[1].censored, 2);
    ASSERT_TRUE(ts.tip_over_adaptive);
    EXPECT_FALSE(ts.tip_over_adaptive->value);
  }

  // the summary reports the same: counted, censored, no number for the median
  const auto j = nlohmann::json::parse(io::summary_json(s, rs));
  const auto& c = j.at("campaign");
  EXPECT_EQ(c.at("censor_bound_s"), 10.0);
  EXPECT_EQ(c.at("ratio_ci").at("level"), 0.95);
  const auto& tip = c.at("controllers").at("tip");
  EXPECT_EQ(tip.at("trials"), 3);
  EXPECT_EQ(tip.at("median_convergence_time_s"), 3.0);
  EXPECT_EQ(tip.at("median_censored"), false);
  const auto& ad = c.at("controllers").at("adaptive");
  EXPECT_EQ(ad.at("trials"), 3);
  EXPECT_EQ(ad.at("converged"), 1);
  EXPECT_EQ(ad.at("censored"), 2);
  EXPECT_TRUE(ad.at("median_convergence_time_s").is_null());
  EXPECT_EQ(ad.at("median_censored"), true);
  EXPECT_EQ(ad.at("median_lower_bound_s"), 10.0);
  EXPECT_TRUE(c.at("median_ratio").is_null());
  ASSERT_EQ(c.at("thresholds").size(), 3u);
  EXPECT_EQ(c.at("thresholds")[2].at("threshold_mm"), 2.0);
  EXPECT_EQ(c.at("thresholds")[2].at("controllers").at("tip").at("median_s"), 3.0);
}
