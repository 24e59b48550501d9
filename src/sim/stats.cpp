#include "sim/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace keyhole::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// as in the campaign generator: the standard fixes mt19937_64's output, not
// uniform_real_distribution's, so doubles are made by hand
double unit(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }

// the median of values where +inf stands for a censored time
double median_of(std::vector<double>& v) {
  const std::size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + n / 2, v.end());
  const double hi = v[n / 2];
  if (n % 2) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + n / 2);
  return 0.5 * (lo + hi);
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
  MedianRatio r;
  r.resamples = resamples;
  r.level = level;
  const CensoredMedian ma = censored_median(a), mb = censored_median(b);
  if (ma.value && mb.value && *mb.value > 0.0) r.value = *ma.value / *mb.value;
  if (!ma.value && ma.lower_bound && mb.value && *mb.value > 0.0)
    r.lower_bound = *ma.lower_bound / *mb.value;
  if (a.empty() || b.empty() || resamples < 1) return r;

  auto as_values = [](const std::vector<Observation>& o) {
    std::vector<double> v;
    for (const auto& x : o) v.push_back(x.censored ? kInf : x.value);
    return v;
  };
  const std::vector<double> va = as_values(a), vb = as_values(b);
  std::vector<double> ra(va.size()), rb(vb.size());
  std::vector<double> low(static_cast<std::size_t>(resamples)), high(low.size());
  std::mt19937_64 g(seed);
  auto draw = [&](const std::vector<double>& from, std::vector<double>& to) {
    const double n = static_cast<double>(from.size());
    for (double& x : to) {
      const auto i = std::min(from.size() - 1, static_cast<std::size_t>(unit(g) * n));
      x = from[i];
    }
  };
  for (int k = 0; k < resamples; ++k) {
    draw(va, ra);
    draw(vb, rb);
    const double m1 = median_of(ra), m2 = median_of(rb);
    // both censored: the ratio is unknown, so it widens the interval both ways
    double lo_v, hi_v;
    if (std::isinf(m1) && std::isinf(m2)) {
      lo_v = 0.0;
      hi_v = kInf;
    } else if (std::isinf(m2) || std::isinf(m1)) {
      lo_v = hi_v = std::isinf(m1) ? kInf : 0.0;
    } else if (m2 > 0.0) {
      lo_v = hi_v = m1 / m2;
    } else {
      lo_v = 0.0;
      hi_v = kInf;
    }
    low[static_cast<std::size_t>(k)] = lo_v;
    high[static_cast<std::size_t>(k)] = hi_v;
  }
  std::sort(low.begin(), low.end());
  std::sort(high.begin(), high.end());
  const double B = static_cast<double>(resamples);
  const auto i_lo = static_cast<std::size_t>(std::floor(0.5 * (1.0 - level) * B));
  const auto i_hi = static_cast<std::size_t>(
      std::clamp(std::ceil(0.5 * (1.0 + level) * B) - 1.0, 0.0, B - 1.0));
  r.lo = low[std::min(i_lo, low.size() - 1)];
  if (std::isfinite(high[i_hi])) r.hi = high[i_hi];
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
  // the mean's percentile bootstrap, as median_ratio's (same generator, same quantiles)
  std::mt19937_64 g(seed);
  std::vector<double> means(static_cast<std::size_t>(kBootstrapResamples));
  for (double& m : means) {
    double s = 0.0;
    for (std::size_t i = 0; i < ts.rms.size(); ++i)
      s += ts.rms[std::min(ts.rms.size() - 1, static_cast<std::size_t>(unit(g) * n))];
    m = s / n;
  }
  std::sort(means.begin(), means.end());
  const double B = static_cast<double>(kBootstrapResamples);
  const auto i_lo = static_cast<std::size_t>(std::floor(0.5 * (1.0 - kConfidenceLevel) * B));
  const auto i_hi = static_cast<std::size_t>(
      std::clamp(std::ceil(0.5 * (1.0 + kConfidenceLevel) * B) - 1.0, 0.0, B - 1.0));
  ts.rms_lo = means[i_lo];
  ts.rms_hi = means[i_hi];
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
    if (it != ctrls.end() && ia != ctrls.end())
      ts.tip_over_adaptive = median_ratio(obs[static_cast<std::size_t>(it - ctrls.begin())],
                                          obs[static_cast<std::size_t>(ia - ctrls.begin())], scene.seed);
    cs.thresholds.push_back(std::move(ts));
  }
  return cs;
}

}  // namespace keyhole::sim
