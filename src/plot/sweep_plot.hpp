// A sweep's plots: sweep.metric against each swept path whose values are numbers,
// one line per controller group (plots/sweep_<k>.dat/.gp/.png, k the path's index in
// sweep.csv). A censored median has no value and is left out of its line.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sim/sweep_table.hpp"
#include "plot/plot.hpp"

namespace keyhole::plot {

// Each plot in every format of `formats` (png, pdf, svg) from its one script.
PlotReport write_sweep_plots(const std::filesystem::path& dir, const sim::SweepTable& table,
                             const std::string& gnuplot = "gnuplot",
                             const std::vector<std::string>& formats = {"png"});

}  // namespace keyhole::plot
