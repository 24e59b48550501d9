// Result plots: gnuplot data files and scripts for a run, rendered to PNG by
// running gnuplot as a child process. The scripts are kept beside the PNGs and name
// their data by relative path, so `cd DIR/plots && gnuplot tip.gp` re-renders (or
// restyles) a plot.
#pragma once

#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "scene/scene.hpp"
#include "sim/trial.hpp"

namespace keyhole::plot {

struct PlotReport {
  std::vector<std::string> written;   // paths relative to `dir`, e.g. "plots/tip.png"
  std::vector<std::string> warnings;  // plotter missing or failing; the run still counts
};

// Writes DIR/plots/ (replacing an existing one):
//   tip.dat / tip.gp / tip.png           every trial's tip displacement along its
//                                        commanded dT and its error, versus time (mm)
//   <trial>_J_hat.dat / .gp / .png       the nine entries of J_hat versus time, for
//                                        each trial with the adaptive controller; dashed,
//                                        the true J (jacobian plant) or, for a physical
//                                        orifice with output.probe_dt, the probed J
//   force.dat / .gp / .png               physical orifices: |F| of the orifice on the
//                                        instrument versus time for every trial (with
//                                        the scene's force limit, when it has one) and
//                                        its components below
//   <trial>_tracking.dat / .gp / .png    trials that log measurements (sensors or a
//                                        moving target): the true and measured target
//                                        and the tip per axis, and the tracking error
//                                        (plot/tracking_plot.hpp)
// and, when scene.campaign.enabled (paper §V), for the generated trials (those with a
// campaign slot, grouped by it):
//   campaign_displacement.dat/.gp/.png   Figs. 13-14: |T - T0| (mm) versus time of every
//                                        campaign trial, one panel per controller (same
//                                        axes; y clipped at twice campaign.distance),
//                                        the target distance dashed and the tolerance
//                                        band shaded
//   campaign_error.gp/.png               every campaign trial's error |T_d - T| versus
//                                        time, one panel per controller, log scale,
//                                        the tolerance dashed (data: column 3 of
//                                        campaign_displacement.dat)
//   campaign_convergence.dat/.gp/.png    Fig. 15: each trial's convergence time, one
//                                        column per controller (trials spread across it
//                                        by index), the median as a bar and in the key;
//                                        trials that did not converge on a top row
//                                        (crosses), counted in the key. Medians and the
//                                        title's tip/adaptive ratio with its bootstrap
//                                        interval come from sim::campaign_stats, as the
//                                        summary's: censored trials count, a censored
//                                        median is shown as a "> bound"
// tip.png is still drawn for a campaign, but its campaign trials are thin lines in one
// colour per controller with one key entry per controller (no per-trial legend);
// trials of the scene's own `trials:` keep theirs.
// Each script draws its figure as .png, or as .pdf or .svg when gnuplot is given
// `format` (`gnuplot -e "format='pdf'" tip.gp`); every format of scene.plots.formats
// is rendered. A trial with no logged samples cannot be drawn: each plot names it
// (in the figure), and a warning says so.
// The folder is staged under DIR and renamed into place once complete. PNGs are
// rendered with `gnuplot` (a name looked up on PATH, or a path); if it is missing or
// fails, the .gp and .dat files are still written and a warning says so. Throws
// std::runtime_error only when the files cannot be written.
// The scene's force limit on the orifice (N) for force.png, when the scene type has a
// `metrics.force_limit` (a double or an optional) set > 0: read through a
// requires-expression, so the plot draws the line as soon as the key exists.
inline double force_limit_value(double v) { return v; }
inline double force_limit_value(const std::optional<double>& v) { return v.value_or(0.0); }
template <class S>
std::optional<double> force_limit(const S& scene) {
  if constexpr (requires { scene.metrics.force_limit; }) {
    const double v = force_limit_value(scene.metrics.force_limit);
    if (v > 0.0 && std::isfinite(v)) return v;
  }
  return std::nullopt;
}

PlotReport write_plots(const std::filesystem::path& dir, const Scene& scene,
                       const std::vector<sim::TrialResult>& results,
                       const std::string& gnuplot = "gnuplot");

// Runs `gnuplot -d SCRIPT` (with `-e "format='FORMAT'"` when format is given) with the
// working directory `cwd` and waits for it. Returns an empty string on success, else
// why it failed ("not found: ..." when the program cannot be started because it does
// not exist). Exposed for tests.
std::string run_gnuplot(const std::string& gnuplot, const std::filesystem::path& cwd,
                        const std::string& script, const std::string& format = "");

// gnuplot's missing-data marker, for a value a .dat file has not (absent, or not
// finite): every script's head declares it, so that no data file holds "nan" or "inf".
inline constexpr const char* kMissingValue = "?";

// The head of a plot script: the terminal for `format` (png unless gnuplot is given
// -e "format='pdf'" or 'svg'), the output STEM.<format>, the shared style (with
// kMissingValue as the missing-data marker).
std::string script_head(const std::string& stem, int width, int height);

// Sets a cairo PDF's /CreationDate to the epoch (same length), so that a run repeats
// byte for byte.
void fix_pdf_date(const std::filesystem::path& pdf);

// Renders plots/STEM.gp (in `plots`) in each format: a format gnuplot fails on is a
// warning, its .gp and .dat kept; a PDF gets fix_pdf_date. False when gnuplot cannot
// be started (nothing rendered from then on).
bool render_formats(const std::string& gnuplot, const std::filesystem::path& plots, const std::string& stem,
                    const std::vector<std::string>& formats, PlotReport& report);

// Whether `gnuplot --version` can be run and succeeds.
bool gnuplot_available(const std::string& gnuplot = "gnuplot");

}  // namespace keyhole::plot
