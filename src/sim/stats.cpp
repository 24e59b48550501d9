#include "sim/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace keyhole::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// as in the campaign generator: the standard fixes mt19937_64's output, not
// uniform_real_distribution's, so doubles are made by hand
double unit(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }

// an index in [0, n) from one draw
std::size_t pick(std::mt19937_64& g, std::size_t n) {
  return std::min(n - 1, static_cast<std::size_t>(unit(g) * static_cast<double>(n)));
}

// the sorted positions of a percentile interval's ends among `resamples` values
std::size_t quantile_lo(int resamples, double level) {
  return static_cast<std::size_t>(std::floor(0.5 * (1.0 - level) * static_cast<double>(resamples)));
}
std::size_t quantile_hi(int resamples, double level) {
  const double B = static_cast<double>(resamples);
  return static_cast<std::size_t>(std::clamp(std::ceil(0.5 * (1.0 + level) * B) - 1.0, 0.0, B - 1.0));
}

// What one resample tells of the ratio a / b: an interval, -inf / +inf where it gives
// no bound on that side. A censored median is only a lower bound on the true one, so
// a censored numerator bounds the ratio from below, a censored denominator from above.
struct Ends {
  double lo, hi;
};
Ends resample_ratio(const CensoredMedian& a, const CensoredMedian& b) {
  if (a.value && b.value && *b.value > 0.0) return {*a.value / *b.value, *a.value / *b.value};
  if (!a.value && b.value && *b.value > 0.0) return {*a.lower_bound / *b.value, kInf};
  if (a.value && !b.value && *b.lower_bound > 0.0) return {-kInf, *a.value / *b.lower_bound};
  return {-kInf, kInf};  // both censored (or a zero denominator): nothing
}

// the point estimate, shared by both bootstraps
MedianRatio point_ratio(const std::vector<Observation>& a, const std::vector<Observation>& b, int resamples,
                        double level) {
  MedianRatio r;
  r.resamples = resamples;
  r.level = level;
  const CensoredMedian ma = censored_median(a), mb = censored_median(b);
  if (ma.value && mb.value && *mb.value > 0.0) r.value = *ma.value / *mb.value;
  if (!ma.value && ma.lower_bound && mb.value && *mb.value > 0.0)
    r.lower_bound = *ma.lower_bound / *mb.value;
  return r;
}

// the percentile interval of the resamples' ends: an end whose quantile falls on a
// resample without a bound on that side stays empty (undetermined, not infinite)
RatioInterval interval_of(const std::vector<Ends>& ends, double level) {
  std::vector<double> low, high;
  for (const Ends& e : ends) {
    low.push_back(e.lo);
    high.push_back(e.hi);
  }
  std::sort(low.begin(), low.end());
  std::sort(high.begin(), high.end());
  const int B = static_cast<int>(ends.size());
  RatioInterval ci;
  const double lo = low[std::min(quantile_lo(B, level), low.size() - 1)], hi = high[quantile_hi(B, level)];
  if (std::isfinite(lo)) ci.lo = lo;
  if (std::isfinite(hi)) ci.hi = hi;
  return ci;
}
}  // namespace

CensoredMedian censored_median(const std::vector<Observation>& obs) {
  CensoredMedian m;
  m.n = static_cast<int>(obs.size());
  if (obs.empty()) return m;
  std::vector<Observation> s = obs;
  std::stable_sort(s.begin(), s.end(), [](const Observation& a, const Observation& b) {
    if (a.censored != b.censored) return b.censored;
    return a.value < b.value;
  });
  for (const auto& o : s) m.censored += o.censored;
  const std::size_t n = s.size();
  const Observation& hi = s[n / 2];
  const Observation& lo = n % 2 ? hi : s[n / 2 - 1];
  const double mid = 0.5 * (lo.value + hi.value);
  if (lo.censored || hi.censored)
    m.lower_bound = mid;
  else
    m.value = mid;
  return m;
}

MedianRatio median_ratio(const std::vector<Observation>& a, const std::vector<Observation>& b,
                         std::uint64_t seed, int resamples, double level) {
  if (a.size() != b.size())
    throw std::invalid_argument("median_ratio: a paired bootstrap needs one observation of each sample per pair, got " +
                                std::to_string(a.size()) + " and " + std::to_string(b.size()));
  MedianRatio r = point_ratio(a, b, resamples, level);
  r.paired = true;
  if (a.empty() || resamples < 1) return r;
  // one draw per pair: both observations of a start move together, so whatever a
  // start does to both laws stays together in every resample
  const std::size_t n = a.size();
  std::vector<Observation> ra(n), rb(n);
  std::vector<Ends> ends(static_cast<std::size_t>(resamples));
  std::mt19937_64 g(seed);
  for (Ends& e : ends) {
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t i = pick(g, n);
      ra[j] = a[i];
      rb[j] = b[i];
    }
    e = resample_ratio(censored_median(ra), censored_median(rb));
  }
  r.ci = interval_of(ends, level);
  return r;
}

MedianRatio median_ratio_unpaired(const std::vector<Observation>& a, const std::vector<Observation>& b,
                                  std::uint64_t seed, int resamples, double level) {
  MedianRatio r = point_ratio(a, b, resamples, level);
  if (a.empty() || b.empty() || resamples < 1) return r;
  std::vector<Observation> ra(a.size()), rb(b.size());
  std::vector<Ends> ends(static_cast<std::size_t>(resamples));
  std::mt19937_64 g(seed);
  for (Ends& e : ends) {
    for (Observation& x : ra) x = a[pick(g, a.size())];
    for (Observation& x : rb) x = b[pick(g, b.size())];
    e = resample_ratio(censored_median(ra), censored_median(rb));
  }
  r.ci = interval_of(ends, level);
  return r;
}

std::optional<TrackingStats> tracking_stats(const std::vector<const TrialResult*>& trials,
                                            std::uint64_t seed) {
  TrackingStats ts;
  double within = 0.0, lag = 0.0;
  int lags = 0;
  for (const TrialResult* t : trials) {
    if (!t || !t->tracking) continue;
    const TrackingResult& k = *t->tracking;
    ++ts.trials;
    ts.reached += k.from.has_value();
    ts.rms.push_back(k.rms_error);
    ts.max_error = std::max(ts.max_error, k.max_error);
    within += k.within_tolerance;
    if (k.mean_lag) {
      lag += *k.mean_lag;
      ++lags;
    }
  }
  if (ts.trials == 0) return std::nullopt;
  const double n = static_cast<double>(ts.trials);
  double sum = 0.0;
  for (double v : ts.rms) sum += v;
  ts.rms_mean = sum / n;
  double sq = 0.0;
  for (double v : ts.rms) sq += (v - ts.rms_mean) * (v - ts.rms_mean);
  ts.rms_sd = ts.trials > 1 ? std::sqrt(sq / (n - 1.0)) : 0.0;
  ts.within_tolerance = within / n;
  if (lags > 0) ts.mean_lag = lag / lags;
  // the mean's percentile bootstrap, as median_ratio_unpaired's (same generator, same quantiles)
  std::mt19937_64 g(seed);
  std::vector<double> means(static_cast<std::size_t>(kBootstrapResamples));
  for (double& m : means) {
    double s = 0.0;
    for (std::size_t i = 0; i < ts.rms.size(); ++i)
      s += ts.rms[std::min(ts.rms.size() - 1, static_cast<std::size_t>(unit(g) * n))];
    m = s / n;
  }
  std::sort(means.begin(), means.end());
  ts.rms_lo = means[quantile_lo(kBootstrapResamples, kConfidenceLevel)];
  ts.rms_hi = means[quantile_hi(kBootstrapResamples, kConfidenceLevel)];
  return ts;
}

CampaignStats campaign_stats(const Scene& scene, const std::vector<TrialResult>& results) {
  CampaignStats cs;
  cs.censor_bound = scene.duration;
  const auto& ctrls = scene.campaign.controllers;
  for (ControllerType c : ctrls) {
    GroupStats g;
    g.controller = c;
    cs.groups.push_back(g);
  }
  for (const auto& r : results) {
    if (!r.campaign) continue;
    const int k = r.campaign->group;
    if (k < 0 || k >= static_cast<int>(cs.groups.size())) continue;
    cs.groups[static_cast<std::size_t>(k)].trials.push_back(&r);
  }
  for (auto& g : cs.groups) {
    std::stable_sort(g.trials.begin(), g.trials.end(), [](const TrialResult* a, const TrialResult* b) {
      return a->campaign->index < b->campaign->index;
    });
    for (const TrialResult* t : g.trials) {
      g.diverged += t->status == Status::diverged;
      if (t->status != Status::converged || !t->metrics.convergence_time) continue;
      ++g.converged;
      const double v = *t->metrics.convergence_time;
      g.min_time = std::min(g.min_time.value_or(v), v);
      g.max_time = std::max(g.max_time.value_or(v), v);
    }
    g.tracking = tracking_stats(g.trials, scene.seed);
  }

  const auto it = std::find(ctrls.begin(), ctrls.end(), ControllerType::tip);
  const auto ia = std::find(ctrls.begin(), ctrls.end(), ControllerType::adaptive);
  // Both controllers run the same starts, so the trials pair by campaign index. A run
  // of some trials only (--trial) may leave the groups with different starts: then
  // there are no pairs and the ratio's interval falls back to resampling each group
  // on its own (reported as unpaired).
  bool paired = false;
  if (it != ctrls.end() && ia != ctrls.end()) {
    const auto starts = [&](std::size_t k) {
      std::vector<int> v;
      for (const TrialResult* t : cs.groups[k].trials) v.push_back(t->campaign->index);
      return v;
    };
    const std::vector<int> st = starts(static_cast<std::size_t>(it - ctrls.begin())),
                           sa = starts(static_cast<std::size_t>(ia - ctrls.begin()));
    // sorted by index: equal lists without repeats are the same starts, once each
    paired = st == sa && std::adjacent_find(st.begin(), st.end()) == st.end();
  }
  for (std::size_t h = 0; h <= kConvergenceThresholds.size(); ++h) {
    ThresholdStats ts;
    ts.threshold = h == 0 ? scene.metrics.tolerance : kConvergenceThresholds[h - 1];
    std::vector<std::vector<Observation>> obs;
    for (const auto& g : cs.groups) {
      std::vector<Observation> o;
      int ok = 0;
      for (const TrialResult* t : g.trials) {
        const std::optional<double>& c =
            h == 0 ? (t->status == Status::converged ? t->metrics.convergence_time : std::nullopt)
                   : t->metrics.convergence_at[h - 1];
        if (c) {
          o.push_back({*c, false});
          ++ok;
        } else {
          o.push_back({cs.censor_bound, true});
        }
      }
      ts.medians.push_back(censored_median(o));
      ts.converged.push_back(ok);
      obs.push_back(std::move(o));
    }
    if (it != ctrls.end() && ia != ctrls.end()) {
      const std::vector<Observation>& tip = obs[static_cast<std::size_t>(it - ctrls.begin())];
      const std::vector<Observation>& ad = obs[static_cast<std::size_t>(ia - ctrls.begin())];
      ts.tip_over_adaptive = paired ? median_ratio(tip, ad, scene.seed) : median_ratio_unpaired(tip, ad, scene.seed);
    }
    cs.thresholds.push_back(std::move(ts));
  }
  return cs;
}

}  // namespace keyhole::sim
