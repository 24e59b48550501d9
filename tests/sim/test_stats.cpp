// Censored campaign statistics against hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "io/outputs.hpp"
#include "scene/scene.hpp"
#include "sim/metrics.hpp"
#include "sim/stats.hpp"
#include "sim/target.hpp"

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
  EXPECT_TRUE(r.paired);
  // the resampled medians are sample values: the ratio lies in [4/3, 8/1]
  ASSERT_TRUE(r.ci && r.ci->two_sided());
  EXPECT_GE(*r.ci->lo, 4.0 / 3.0);
  EXPECT_LE(*r.ci->hi, 8.0);
  EXPECT_LE(*r.ci->lo, *r.value);
  EXPECT_GE(*r.ci->hi, *r.value);

  // numerator median censored: a lower bound 40 / 2, and an interval that is a lower
  // bound only (finite: the resamples' censored medians bound the ratio from below)
  const auto c = sim::median_ratio(times({1.0}, 2), times({1.0, 2.0, 3.0}), 1);
  EXPECT_FALSE(c.value);
  ASSERT_TRUE(c.lower_bound);
  EXPECT_DOUBLE_EQ(*c.lower_bound, 20.0);
  ASSERT_TRUE(c.ci && c.ci->lower_bound_only());
  EXPECT_TRUE(std::isfinite(*c.ci->lo));
  EXPECT_GE(*c.ci->lo, 1.0 / 3.0);  // no resample gives less than tip's 1 over adaptive's 3
  // denominator median censored: no ratio, no bound; the interval an upper bound only
  const auto d = sim::median_ratio(times({1.0, 2.0, 3.0}), times({1.0}, 2), 1);
  EXPECT_FALSE(d.value);
  EXPECT_FALSE(d.lower_bound);
  ASSERT_TRUE(d.ci && d.ci->upper_bound_only());
  EXPECT_LE(*d.ci->hi, 3.0);  // no resample gives more than 3 / 1
  // both censored in every resample: nothing determined, on either side
  const auto both = sim::median_ratio(times({}, 3), times({}, 3), 1);
  ASSERT_TRUE(both.ci);
  EXPECT_FALSE(both.ci->lo || both.ci->hi);
  // empty samples: nothing; samples of different sizes have no pairs
  const auto e = sim::median_ratio({}, {}, 1);
  EXPECT_FALSE(e.value);
  EXPECT_FALSE(e.ci);
  EXPECT_THROW(sim::median_ratio({}, times({1.0}), 1), std::invalid_argument);
  EXPECT_THROW(sim::median_ratio(times({1.0, 2.0}), times({1.0}), 1), std::invalid_argument);
  const auto u = sim::median_ratio_unpaired({}, times({1.0}), 1);
  EXPECT_FALSE(u.paired);
  EXPECT_FALSE(u.ci);
}

TEST(MedianRatio, BootstrapIsDeterministicAndShrinksWithN) {
  // two spread samples: tip around 2x adaptive
  std::vector<Observation> a, b;
  for (int i = 0; i < 20; ++i) {
    a.push_back({10.0 + 0.5 * ((i * 7) % 20), false});
    b.push_back({5.0 + 0.25 * ((i * 11) % 20), false});
  }
  for (const bool paired : {true, false}) {
    SCOPED_TRACE(paired ? "paired" : "unpaired");
    const auto ratio = [&](const std::vector<Observation>& x, const std::vector<Observation>& y, std::uint64_t seed) {
      return paired ? sim::median_ratio(x, y, seed) : sim::median_ratio_unpaired(x, y, seed);
    };
    const auto r1 = ratio(a, b, 2024), r2 = ratio(a, b, 2024);
    ASSERT_TRUE(r1.ci && r1.ci->two_sided() && r1.value);
    EXPECT_EQ(*r1.ci->lo, *r2.ci->lo);  // bit-identical for a seed
    EXPECT_EQ(*r1.ci->hi, *r2.ci->hi);
    EXPECT_LT(*r1.ci->lo, *r1.value);
    EXPECT_GT(*r1.ci->hi, *r1.value);
    const auto other = ratio(a, b, 2025);
    EXPECT_TRUE(*other.ci->lo != *r1.ci->lo || *other.ci->hi != *r1.ci->hi);  // the seed matters
    // the same distribution sampled 4x as often: the interval narrows (about 1/2)
    std::vector<Observation> a4, b4;
    for (int k = 0; k < 4; ++k) {
      a4.insert(a4.end(), a.begin(), a.end());
      b4.insert(b4.end(), b.begin(), b.end());
    }
    const auto r4 = ratio(a4, b4, 2024);
    EXPECT_LT(*r4.ci->hi - *r4.ci->lo, 0.75 * (*r1.ci->hi - *r1.ci->lo));
    EXPECT_LE(*r4.ci->lo, *r4.value);
    EXPECT_GE(*r4.ci->hi, *r4.value);
  }
}

TEST(MedianRatio, PairedBootstrapSeesThroughTheStartsSpread) {
  // 20 starts whose times spread over 5 .. 15 s (the start matters far more than the
  // controller), tip 2x adaptive at each start within +-2 %. Resampled by start, the
  // ratio of medians stays near 2; resampled independently, each median moves with
  // the starts it happens to draw and the interval is wide.
  std::vector<Observation> tip, ad;
  for (int i = 0; i < 20; ++i) {
    const double base = 5.0 * (1.0 + 2.0 * ((i * 7) % 20) / 19.0);
    const double noise = 0.04 * (((i * 13) % 20) / 19.0 - 0.5);
    ad.push_back({base, false});
    tip.push_back({2.0 * base * (1.0 + noise), false});
  }
  const auto p = sim::median_ratio(tip, ad, 2024), u = sim::median_ratio_unpaired(tip, ad, 2024);
  ASSERT_TRUE(p.ci && p.ci->two_sided() && u.ci && u.ci->two_sided() && p.value);
  const double wp = *p.ci->hi - *p.ci->lo, wu = *u.ci->hi - *u.ci->lo;
  std::printf("tip/adaptive %.4g: paired [%.4g, %.4g] (width %.3g), unpaired [%.4g, %.4g] (width %.3g)\n",
              *p.value, *p.ci->lo, *p.ci->hi, wp, *u.ci->lo, *u.ci->hi, wu);
  EXPECT_TRUE(p.paired);
  EXPECT_FALSE(u.paired);
  EXPECT_LE(*p.ci->lo, 2.0);
  EXPECT_GE(*p.ci->hi, 2.0);
  EXPECT_LT(wp, 0.1);       // within the per-start spread of the ratio (+-2 %)
  EXPECT_GT(wu, 0.5);       // the starts' spread, which pairing removes
  EXPECT_LT(wp, wu / 10.0);  // paired: at least 10x narrower here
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
    // adaptive: 1, >10, >10: censored median, no ratio, a ratio interval with no
    // lower end (the denominator's censored resamples bound the ratio from above only)
    EXPECT_FALSE(ts.medians[1].value);
    EXPECT_EQ(*ts.medians[1].lower_bound, 10.0);
    EXPECT_EQ(ts.medians[1].censored, 2);
    ASSERT_TRUE(ts.tip_over_adaptive);
    EXPECT_FALSE(ts.tip_over_adaptive->value);
    EXPECT_TRUE(ts.tip_over_adaptive->paired);
    ASSERT_TRUE(ts.tip_over_adaptive->ci);
    EXPECT_TRUE(ts.tip_over_adaptive->ci->upper_bound_only());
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
  EXPECT_EQ(c.at("median_ratio_ci_kind"), "upper_bound_only");
  ASSERT_EQ(c.at("thresholds").size(), 3u);
  EXPECT_EQ(c.at("thresholds")[2].at("threshold_mm"), 2.0);
  EXPECT_EQ(c.at("thresholds")[2].at("controllers").at("tip").at("median_s"), 3.0);
}

namespace {
// a campaign of n starts per controller and results with the given convergence times
// (-1: never converged), by campaign slot
struct Campaign {
  Scene s;
  std::vector<sim::TrialResult> rs;
};
Campaign campaign(int n, const std::vector<double>& tip, const std::vector<double>& ad) {
  Campaign c{default_scene(), {}};
  c.s.seed = 11;
  c.s.duration = 40.0;
  c.s.campaign.enabled = true;
  c.s.campaign.trials_per_controller = n;
  expand_campaign(c.s);
  for (const TrialConfig& t : c.s.trials) {
    const double tc = (t.campaign->group == 0 ? tip : ad)[static_cast<std::size_t>(t.campaign->index)];
    sim::TrialResult r;
    r.name = t.name;
    r.campaign = t.campaign;
    r.controller = t.controller.type;
    r.status = sim::Status::not_converged;
    if (tc > 0) {
      r.status = sim::Status::converged;
      r.metrics.convergence_time = tc;
      for (auto& x : r.metrics.convergence_at) x = tc;
    }
    c.rs.push_back(r);
  }
  return c;
}
}  // namespace

TEST(CampaignStats, MostlyCensoredTipGivesALowerBoundOnly) {
  // 14 of 20 tip trials never converge (40 s): the tip median is censored in nearly
  // every resample, so the ratio's interval has no upper end, and its lower end is the
  // bound that those resamples give (40 s over adaptive's median), not infinity
  std::vector<double> tip(20, -1.0), ad;
  for (int i = 0; i < 6; ++i) tip[static_cast<std::size_t>(3 * i)] = 20.0 + i;
  for (int i = 0; i < 20; ++i) ad.push_back(10.0 + 0.5 * ((i * 7) % 20));
  const Campaign c = campaign(20, tip, ad);
  const auto cs = sim::campaign_stats(c.s, c.rs);
  const auto& r = cs.thresholds.front().tip_over_adaptive;
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->paired);
  EXPECT_FALSE(r->value);
  ASSERT_TRUE(r->lower_bound);
  ASSERT_TRUE(r->ci);
  EXPECT_TRUE(r->ci->lower_bound_only());
  ASSERT_TRUE(r->ci->lo);
  EXPECT_TRUE(std::isfinite(*r->ci->lo));
  // a resample's censored median is at least (20 + 40) / 2 (the fastest tip trial and
  // the bound), the adaptive median at most 19.5 s; uncensored tip medians (at least
  // 11 of 20 converged trials drawn, p = 0.5 %) fall below the 2.5 % quantile
  std::printf("tip/adaptive > %.4g, interval [%.4g, -]\n", *r->lower_bound, *r->ci->lo);
  EXPECT_GE(*r->ci->lo, 30.0 / 19.5);
  EXPECT_LE(*r->ci->lo, *r->lower_bound);

  // the summary: [lo, null], said to be a lower bound only; no end is ever infinite
  const std::string text = io::summary_json(c.s, c.rs);
  EXPECT_EQ(text.find("inf"), std::string::npos);
  const auto j = nlohmann::json::parse(text).at("campaign");
  EXPECT_EQ(j.at("ratio_ci").at("paired"), true);
  EXPECT_TRUE(j.at("median_ratio").is_null());
  const auto& ci = j.at("median_ratio_ci");
  ASSERT_EQ(ci.size(), 2u);
  EXPECT_EQ(ci[0].get<double>(), *r->ci->lo);
  EXPECT_TRUE(ci[1].is_null());
  EXPECT_EQ(j.at("median_ratio_ci_kind"), "lower_bound_only");
  for (const auto& t : j.at("thresholds")) EXPECT_EQ(t.at("median_ratio_ci_kind"), "lower_bound_only");

  // the mirror case: adaptive mostly censored, an upper bound only
  const Campaign m = campaign(20, ad, tip);
  const auto rm = sim::campaign_stats(m.s, m.rs).thresholds.front().tip_over_adaptive;
  ASSERT_TRUE(rm && rm->ci);
  EXPECT_TRUE(rm->ci->upper_bound_only());
  const auto jm = nlohmann::json::parse(io::summary_json(m.s, m.rs)).at("campaign");
  EXPECT_TRUE(jm.at("median_ratio_ci")[0].is_null());
  EXPECT_EQ(jm.at("median_ratio_ci")[1].get<double>(), *rm->ci->hi);
  EXPECT_EQ(jm.at("median_ratio_ci_kind"), "upper_bound_only");
}

TEST(CampaignStats, PairsByStartAndFallsBackWhenStartsDiffer) {
  std::vector<double> tip, ad;
  for (int i = 0; i < 8; ++i) {
    ad.push_back(5.0 + 1.5 * ((i * 3) % 8));
    tip.push_back(2.0 * ad.back());
  }
  Campaign c = campaign(8, tip, ad);
  // shuffled results: pairs are made by campaign index, not by order
  std::reverse(c.rs.begin(), c.rs.end());
  const auto paired = sim::campaign_stats(c.s, c.rs).thresholds.front().tip_over_adaptive;
  ASSERT_TRUE(paired && paired->ci && paired->value);
  EXPECT_TRUE(paired->paired);
  // tip = 2 x adaptive at every start: every paired resample's ratio is exactly 2
  EXPECT_EQ(*paired->value, 2.0);
  EXPECT_EQ(*paired->ci->lo, 2.0);
  EXPECT_EQ(*paired->ci->hi, 2.0);
  // the same observations in campaign order give the same interval
  std::vector<Observation> a, b;
  for (int i = 0; i < 8; ++i) {
    a.push_back({tip[static_cast<std::size_t>(i)], false});
    b.push_back({ad[static_cast<std::size_t>(i)], false});
  }
  EXPECT_EQ(*sim::median_ratio(a, b, c.s.seed).ci->hi, *paired->ci->hi);

  // one adaptive trial missing (a run of some trials only): no pairs, the documented
  // fallback resamples each group on its own and says so
  std::vector<sim::TrialResult> some;
  for (const auto& r : c.rs)
    if (!(r.campaign->group == 1 && r.campaign->index == 3)) some.push_back(r);
  const auto unpaired = sim::campaign_stats(c.s, some).thresholds.front().tip_over_adaptive;
  ASSERT_TRUE(unpaired && unpaired->ci);
  EXPECT_FALSE(unpaired->paired);
  EXPECT_GT(*unpaired->ci->hi - *unpaired->ci->lo, 0.5);  // the starts' spread is back
  const auto j = nlohmann::json::parse(io::summary_json(c.s, some)).at("campaign");
  EXPECT_EQ(j.at("ratio_ci").at("paired"), false);
  // as many trials but different starts: no pairs either
  std::vector<sim::TrialResult> shifted = c.rs;
  for (auto& r : shifted)
    if (r.campaign->group == 1 && r.campaign->index == 3) r.campaign->index = 9;
  EXPECT_FALSE(sim::campaign_stats(c.s, shifted).thresholds.front().tip_over_adaptive->paired);
}

TEST(TrackingLag, IsTakenAfterFirstConvergenceAsTheRms) {
  // A target at v = 0.6 mm/s followed with a steady lag of 0.5 s (0.3 mm behind, inside
  // the 0.5 mm tolerance), after a start transient: the tip begins 10 mm further back,
  // which decays with 0.2 s. First within tolerance at 0.2 ln(10 / 0.2) = 0.78 s.
  const double tol = 0.5e-3, dt = 1e-3, T = 30.0, lag = 0.5, tau = 0.2;
  const Vec3 v(0.6e-3, 0, 0);
  sim::TrackingAccumulator acc(tol, T);
  double ev_all = 0.0, vv_all = 0.0;  // the fit over every sample, transient included
  for (int k = 0; k <= static_cast<int>(std::lround(T / dt)); ++k) {
    const double t = k * dt;
    const Vec3 e = lag * v + Vec3(10e-3 * std::exp(-t / tau), 0, 0);
    acc.add(t, e, v);
    ev_all += e.dot(v);
    vv_all += v.squaredNorm();
  }
  const auto r = acc.result();
  ASSERT_TRUE(r.from && r.mean_lag);
  EXPECT_NEAR(*r.from, tau * std::log(10e-3 / (tol - lag * v.norm())), 2 * dt);
  std::printf("mean lag %.5g s after first convergence (%.4g s), %.5g s over every sample\n", *r.mean_lag,
              *r.from, ev_all / vv_all);
  EXPECT_NEAR(*r.mean_lag, lag, 0.01 * lag);
  // with the transient the same fit is off by a fifth: the window is what matters
  EXPECT_GT(std::abs(ev_all / vv_all - lag), 0.1 * lag);
  // the RMS over the same window: the steady 0.3 mm, the transient's tail aside
  EXPECT_NEAR(r.rms_error, lag * v.norm(), 0.02 * lag * v.norm());
}
