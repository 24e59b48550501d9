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

// A percentile-bootstrap interval whose ends may each be undetermined: an end is
// empty when the resamples that decide it have a censored median on that side (the
// ratio is then only known to exceed, or to stay below, what they bound). One
// empty end makes the interval a one-sided bound, never a number at infinity.
struct RatioInterval {
  std::optional<double> lo, hi;
  bool two_sided() const { return lo && hi; }
  bool lower_bound_only() const { return lo && !hi; }
  bool upper_bound_only() const { return !lo && hi; }
};

// The ratio of medians a / b with a percentile-bootstrap confidence interval.
struct MedianRatio {
  std::optional<double> value;        // both medians known (and b's > 0)
  std::optional<double> lower_bound;  // a's median censored, b's known: ratio > this
  std::optional<RatioInterval> ci;    // empty when a sample is empty or resamples < 1
  bool paired = false;                // resampled by pairs (a[i], b[i]) or each on its own
  int resamples = 0;
  double level = 0.0;
};

inline constexpr int kBootstrapResamples = 2000;
inline constexpr double kConfidenceLevel = 0.95;

// Paired: a[i] and b[i] come from the same start (the same campaign index), so each
// resample draws a.size() indices with replacement from a std::mt19937_64 seeded with
// `seed` and takes both observations of each drawn index. Each resample's medians are
// censored medians; its ratio is a number when both are known, else the one-sided
// bound they give (a's censored: > a's bound / b's median; b's censored: < a's
// median / b's bound; both: nothing). `lo` is the (1 - level)/2 quantile of the
// resamples' lower ends, `hi` the (1 + level)/2 quantile of their upper ends, each
// empty where that quantile falls on a resample with no bound on that side.
// Throws std::invalid_argument when a and b differ in size (no pairs).
MedianRatio median_ratio(const std::vector<Observation>& a, const std::vector<Observation>& b,
                         std::uint64_t seed, int resamples = kBootstrapResamples,
                         double level = kConfidenceLevel);

// The same ratio and interval with a and b resampled independently, each to its own
// size (from one std::mt19937_64(seed), a then b in each resample): for samples
// that are not paired. `paired` is false.
MedianRatio median_ratio_unpaired(const std::vector<Observation>& a, const std::vector<Observation>& b,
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
  // when both controllers are in the campaign; paired by start when both groups hold
  // the same starts (campaign indices), else resampled unpaired (`paired` false)
  std::optional<MedianRatio> tip_over_adaptive;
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
