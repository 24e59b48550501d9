// Campaign statistics (paper §V, Fig. 15), one module for the summary, the console and
// the plots. A trial that never converges is right-censored: its convergence time is
// only known to exceed its trial's duration. It is counted, never dropped, and a
// median that falls on censored trials is reported as a bound, not as a number.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "sim/trial.hpp"

namespace keyhole::sim {

// One convergence time (s); censored: the true time is only known to be > value.
struct Observation {
  double value = 0.0;
  bool censored = false;
};

struct CensoredMedian {
  int n = 0;
  int censored = 0;
  // the sample median; empty when a middle order statistic is censored (more than
  // half the trials censored, or exactly half with an even count)
  std::optional<double> value;
  // when `value` is empty and n > 0: the median is > this (censored values at their bound)
  std::optional<double> lower_bound;
};

// Censored observations sort after every observed one (their times exceed the trial
// duration, which bounds every observed time).
CensoredMedian censored_median(const std::vector<Observation>& obs);

// The ratio of medians a / b with a percentile-bootstrap confidence interval.
struct MedianRatio {
  std::optional<double> value;        // both medians known (and b's > 0)
  std::optional<double> lower_bound;  // a's median censored, b's known: ratio > this
  // interval ends; `hi` empty = unbounded above (censored resamples of a reach it)
  std::optional<double> lo, hi;
  int resamples = 0;
  double level = 0.0;
};

inline constexpr int kBootstrapResamples = 2000;
inline constexpr double kConfidenceLevel = 0.95;

// Resamples a and b with replacement (each to its own size) `resamples` times from a
// std::mt19937_64 seeded with `seed`, takes the ratio of the resamples' medians (a
// censored median counted as +inf: a/inf = 0, inf/b = +inf, inf/inf bounds both ends)
// and returns the (1 - level)/2 and (1 + level)/2 quantiles. Empty interval when
// either sample is empty.
MedianRatio median_ratio(const std::vector<Observation>& a, const std::vector<Observation>& b,
                         std::uint64_t seed, int resamples = kBootstrapResamples,
                         double level = kConfidenceLevel);

// ---- tracking (a moving or measured target) ---------------------------------------

// The tracking metrics of a group of trials (TrialResult::tracking, each over its own
// window from its first time within tolerance): each trial's RMS error, summarised
// over the trials by their mean, sd and a percentile-bootstrap interval of the mean;
// the largest error of any trial; the mean fraction of samples within tolerance; the
// mean lag over the trials that have one.
struct TrackingStats {
  int trials = 0;                  // with tracking metrics
  int reached = 0;                 // came within tolerance at least once (a window start)
  std::vector<double> rms;         // m, each trial's RMS error, in the given order
  double rms_mean = 0.0, rms_sd = 0.0;  // m; sd with n - 1 (0 for one trial)
  double rms_lo = 0.0, rms_hi = 0.0;    // m, the mean's bootstrap interval (kConfidenceLevel)
  double max_error = 0.0;          // m, over every trial's window
  double within_tolerance = 0.0;   // mean fraction
  std::optional<double> mean_lag;  // s, mean over the trials with a lag (null: none)
};

// Empty when no trial has tracking metrics. The interval resamples the trials' RMS
// errors kBootstrapResamples times from std::mt19937_64(seed).
std::optional<TrackingStats> tracking_stats(const std::vector<const TrialResult*>& trials,
                                            std::uint64_t seed);

// ---- a campaign's trials ----------------------------------------------------------

// One convergence threshold over every group: the trial's tolerance first, then
// kConvergenceThresholds.
struct ThresholdStats {
  double threshold = 0.0;                // m
  std::vector<CensoredMedian> medians;   // per group
  std::vector<int> converged;            // per group, trials with a time at this threshold
  std::optional<MedianRatio> tip_over_adaptive;  // when both controllers are in the campaign
};

struct GroupStats {
  ControllerType controller = ControllerType::tip;
  std::vector<const TrialResult*> trials;  // by campaign index
  int converged = 0, diverged = 0;         // by status (the trial's tolerance)
  std::optional<double> min_time, max_time;  // s, over the converged trials
  std::optional<TrackingStats> tracking;     // when its trials have tracking metrics
};

struct CampaignStats {
  double censor_bound = 0.0;  // s, the trial duration: a censored time exceeds it
  std::vector<GroupStats> groups;  // in campaign.controllers order
  std::vector<ThresholdStats> thresholds;  // [0] = metrics.tolerance (the status), then 0.5/1/2 mm
};

// Groups the results by their campaign slot (trials outside the campaign are
// ignored) and computes every statistic; bootstraps are seeded from the scene seed.
CampaignStats campaign_stats(const Scene& scene, const std::vector<TrialResult>& results);

}  // namespace keyhole::sim
