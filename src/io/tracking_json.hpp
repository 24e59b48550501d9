// The tracking statistics of a group of trials as JSON, one shape for the summary's
// campaign block and the sweep table (millimetres, seconds).
#pragma once

#include <nlohmann/json.hpp>

#include "sim/stats.hpp"

namespace keyhole::io {

// {"trials", "reached", "rms_error_mm": {"mean", "sd", "ci": [lo, hi], "min", "max"},
//  "max_error_mm", "within_tolerance", "mean_lag_s"}
nlohmann::ordered_json tracking_json(const sim::TrackingStats& t);

}  // namespace keyhole::io
