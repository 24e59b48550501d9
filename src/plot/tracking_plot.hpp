// Tracking plots. Per trial (of a scene with sensors or a moving target):
// <trial>_tracking, the target's true and measured path with the tip, axis by axis,
// and the tracking error against time. Per sweep whose trials track a target:
// sweep_tracking, each variant's RMS tracking error per controller group (every trial
// a dot, the mean with its bootstrap interval), the sweep table's numbers.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sim/sweep_table.hpp"
#include "plot/plot.hpp"

namespace keyhole::plot {

struct PlotScript {
  std::string stem, dat, gp;  // stem.dat, stem.gp (drawing stem.<format>)
};

// plots/<trial>_tracking: x, y, z of the true target (solid), the measured target
// (dots: what T_d followed), the tip (solid) and, with a tip tracker or quantized
// encoders, the measured tip (dots), in mm from the true target at t = 0; below, the
// error |target - T| against the truth and |T_d - T| as the controller saw it, with the
// tolerance dashed.
PlotScript trial_tracking_plot(const Scene& scene, const sim::TrialResult& r);

// plots/sweep_tracking.dat/.gp/.<format> when some group of the table has tracking
// metrics (nothing otherwise), each format of `formats` from its one script.
PlotReport write_sweep_tracking_plot(const std::filesystem::path& dir, const sim::SweepTable& table,
                                     const std::string& gnuplot = "gnuplot",
                                     const std::vector<std::string>& formats = {"png"});

}  // namespace keyhole::plot
