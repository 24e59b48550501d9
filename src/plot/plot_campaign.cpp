#include "plot/plot_detail.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <system_error>

#include "plot/tracking_plot.hpp"
#include "sim/stats.hpp"


namespace keyhole::plot::detail {

// ---- campaign (paper Figs. 13-15) -----------------------------------------------------

// Figs. 13 and 14: every campaign trial's |T - T0| versus time, one panel per controller.
Files campaign_displacement(const Scene& scene, const std::vector<CampaignGroup>& groups) {
  Files f;
  f.stem = "campaign_displacement";
  const double target = scene.campaign.distance * 1e3;   // mm
  const double tol = scene.metrics.tolerance * 1e3;      // mm

  std::string& d = f.dat;
  d += "# keyhole campaign tip displacement, scene " + scene.name + "\n";
  d += "# columns: t [s], disp [mm] = |T - T0|, e [mm] = |T_d - T|\n";
  d += "# one block per trial, two blank lines apart, grouped by controller:\n";
  // which blocks belong to which controller (gnuplot's `index FIRST:LAST`)
  std::vector<std::pair<int, int>> range(groups.size(), {-1, -1});
  int block = 0;
  for (size_t k = 0; k < groups.size(); ++k) {
    int n = 0;
    for (const auto& t : groups[k].trials) n += !t.r->log.empty();
    if (n) range[k] = {block, block + n - 1};
    block += n;
    d += std::string("#   ") + to_string(groups[k].controller) + ": " +
         (n ? "index " + std::to_string(range[k].first) + ":" + std::to_string(range[k].second)
            : std::string("no samples")) +
         "\n";
  }
  double t_max = 0.0, disp_max = 0.0;
  block = 0;
  std::vector<std::string> skipped;
  for (const auto& g : groups) {
    for (const auto& t : g.trials) {
      const auto& r = *t.r;
      if (r.log.empty()) {  // an empty block would shift the indexes
        skipped.push_back(r.name);
        continue;
      }
      const Vec3 T0 = r.log.front().T;
      d += block ? "\n\n" : "\n";
      d += "# index " + std::to_string(block) + ": " + trial_title(r) + ", " +
           to_string(r.status) + "\n";
      d += "# t disp e\n";
      for (const auto& s : r.log) {
        const double disp = (s.T - T0).norm() * 1e3;
        put(d, s.t);
        d += ' ';
        put(d, disp);
        d += ' ';
        put(d, s.e * 1e3);
        d += '\n';
        if (std::isfinite(s.t)) t_max = std::max(t_max, s.t);
        if (std::isfinite(disp)) disp_max = std::max(disp_max, disp);
      }
      ++block;
    }
  }
  // the same axes in every panel; a diverging trial is clipped rather than squashing
  // the others (the y range stops at twice the target)
  const double x_max = t_max > 0 ? t_max : std::max(scene.duration, 1.0);
  double y_max = std::max(disp_max, target + tol);
  if (target > 0) y_max = std::min(y_max, 2.0 * target);
  if (!(y_max > 0)) y_max = 1.0;
  y_max *= 1.06;

  const size_t panels = std::max<size_t>(groups.size(), 1);
  std::string& g = f.gp;
  g += "# keyhole: tip displacement |T - T0| of every campaign trial of scene " + scene.name +
       " (paper Figs. 13-14)\n";
  g += "# Re-render with: cd plots && gnuplot " + f.stem + ".gp  (data: " + f.stem + ".dat)\n";
  g += terminal_head(f.stem, 1000, std::max(700, 330 * static_cast<int>(panels) + 40));
  g += undrawn_label(skipped);
  g += "set multiplot layout " + std::to_string(panels) + ",1 title " +
       quote("scene " + scene.name + ": tip displacement of every campaign trial") +
       " font ',13'\n";
  g += "set grid\n";
  g += "set xrange [0:" + num(x_max) + "]\n";
  g += "set yrange [0:" + num(y_max) + "]\n";
  g += "set xlabel 'time [s]'\n";
  g += "set ylabel '|T - T0| [mm]'\n";
  g += "set key right bottom box opaque\n";
  g += "set lmargin at screen 0.08\n";
  g += "set rmargin at screen 0.97\n";
  const std::string band = "'+' using 1:(" + num(target - tol) + "):(" + num(target + tol) +
                           ") with filledcurves fc rgb '#b0b0b0' fs solid 0.5 noborder title " +
                           quote("tolerance \u00b1" + short_num(tol) + " mm");
  const std::string goal = num(target) + " with lines dt 2 lw 1.5 lc rgb '#404040' title " +
                           quote("target " + short_num(target) + " mm");
  if (groups.empty()) {
    g += "set title 'no campaign trials'\n";
    g += "plot " + band + ", \\\n     " + goal + "\n";
  }
  for (size_t k = 0; k < groups.size(); ++k) {
    const auto& gr = groups[k];
    const size_t n = gr.trials.size();
    g += "set title " +
         quote(controller_caption(gr.controller) + ", " + std::to_string(n) + " trial" +
               (n == 1 ? "" : "s") + ", " + std::to_string(gr.converged) + " converged") +
         "\n";
    g += "plot " + band;
    if (range[k].first >= 0) {
      g += ", \\\n     " + quote(f.stem + ".dat") + " index " + std::to_string(range[k].first) +
           ":" + std::to_string(range[k].second) + " using 1:2 with lines lw 1 lc rgb '" +
           controller_colour(gr.controller) + "' notitle";
    }
    g += ", \\\n     " + goal + "\n";
  }
  g += "unset multiplot\n";
  g += "unset output\n";
  return f;
}

// Every campaign trial's error |T_d - T| versus time, one panel per controller, on a
// log scale (from the move's size down to below the tolerance), drawn from
// campaign_displacement.dat's third column.
Files campaign_error(const Scene& scene, const std::vector<CampaignGroup>& groups) {
  Files f;
  f.stem = "campaign_error";
  const double tol = scene.metrics.tolerance * 1e3;  // mm
  std::vector<std::pair<int, int>> range(groups.size(), {-1, -1});
  std::vector<std::string> skipped;
  int block = 0;
  for (size_t k = 0; k < groups.size(); ++k) {
    int n = 0;
    for (const auto& t : groups[k].trials) {
      if (t.r->log.empty()) skipped.push_back(t.r->name);
      n += !t.r->log.empty();
    }
    if (n) range[k] = {block, block + n - 1};
    block += n;
  }
  const size_t panels = std::max<size_t>(groups.size(), 1);
  std::string& g = f.gp;
  g += "# keyhole: tip error |T_d - T| of every campaign trial of scene " + scene.name + "\n";
  g += "# Re-render with: cd plots && gnuplot " + f.stem +
       ".gp  (data: campaign_displacement.dat, column 3)\n";
  g += terminal_head(f.stem, 1000, std::max(700, 330 * static_cast<int>(panels) + 40));
  g += undrawn_label(skipped);
  g += "set multiplot layout " + std::to_string(panels) + ",1 title " +
       quote("scene " + scene.name + ": tip error of every campaign trial") + " font ',13'\n";
  g += "set grid\n";
  g += "set logscale y\n";
  g += "set format y '%g'\n";
  g += "set xrange [0:*]\n";
  g += "set yrange [" + num(std::max(tol * 1e-2, 1e-6)) + ":*]\n";
  g += "set xlabel 'time [s]'\n";
  g += "set ylabel '|T_d - T| [mm]'\n";
  g += "set key right top box opaque\n";
  g += "set lmargin at screen 0.08\n";
  g += "set rmargin at screen 0.97\n";
  const std::string band = num(tol) + " with lines dt 2 lw 1.5 lc rgb '#404040' title " +
                           quote("tolerance " + short_num(tol) + " mm");
  if (groups.empty()) {
    g += "set title 'no campaign trials'\n";
    g += "plot [0:1] " + band + "\n";
  }
  for (size_t k = 0; k < groups.size(); ++k) {
    const auto& gr = groups[k];
    const size_t n = gr.trials.size();
    g += "set title " +
         quote(controller_caption(gr.controller) + ", " + std::to_string(n) + " trial" +
               (n == 1 ? "" : "s") + ", " + std::to_string(gr.converged) + " converged") +
         "\n";
    g += "plot " + band;
    // a zero error has no place on a log axis: skipped as missing
    if (range[k].first >= 0)
      g += ", \\\n     'campaign_displacement.dat' index " + std::to_string(range[k].first) + ":" +
           std::to_string(range[k].second) + " using 1:($3 > 0 ? $3 : NaN) with lines lw 1 lc rgb '" +
           controller_colour(gr.controller) + "' notitle";
    g += "\n";
  }
  g += "unset multiplot\n";
  g += "unset output\n";
  return f;
}

// Fig. 15: each campaign trial's convergence time, one column per controller.
Files campaign_convergence(const Scene& scene, const std::vector<CampaignGroup>& groups,
                           const sim::CampaignStats& cs) {
  Files f;
  f.stem = "campaign_convergence";
  double t_max = 0.0;  // the slowest converged trial
  int not_converged = 0, per_column = std::max(scene.campaign.trials_per_controller, 1);
  for (const auto& g : groups) {
    for (const auto& t : g.trials) {
      if (did_converge(*t.r)) t_max = std::max(t_max, *t.r->metrics.convergence_time);
      per_column = std::max(per_column, t.index + 1);
    }
    not_converged += static_cast<int>(g.trials.size()) - g.converged;
  }
  // round tics up to the slowest converged trial, then one step above: the row of
  // trials that did not converge, labelled as such on the y axis
  const double step = nice_step(t_max > 0 ? t_max : std::max(scene.duration, 1.0), 6);
  const double k_top = std::max(1.0, std::ceil(t_max / step - 1e-9));
  const double y_nc = (k_top + 1) * step;
  const double y_top = not_converged ? y_nc + 0.6 * step : k_top * step + 0.5 * step;

  std::string& d = f.dat;
  d += "# keyhole campaign convergence times, scene " + scene.name + ", tolerance " +
       short_num(scene.metrics.tolerance * 1e3) + " mm\n";
  d += std::string("# columns: i (campaign index), x (column k + offset by i), t_conv [s] (") +
       kMissingValue + ": did not\n";
  d += std::string("#          converge), converged (1/0), y_nc (the plot's not-converged row, else ") +
       kMissingValue + "),\n";
  d += "#          trial, status\n";
  d += "# one block per controller, two blank lines apart (gnuplot's `index K`):\n";
  for (size_t k = 0; k < groups.size(); ++k) {
    const auto& g = groups[k];
    d += "#   index " + std::to_string(k) + ": " + to_string(g.controller) + ", " +
         std::to_string(g.trials.size()) + " trials, " + std::to_string(g.converged) +
         " converged, " + median_text(g.median) + "\n";
  }
  for (size_t k = 0; k < groups.size(); ++k) {
    d += k ? "\n\n" : "\n";
    d += "# index " + std::to_string(k) + ": " + to_string(groups[k].controller) + "\n";
    d += "# i x t_conv converged y_nc trial status\n";
    for (const auto& t : groups[k].trials) {
      const bool ok = did_converge(*t.r);
      // spread across the column by campaign index, deterministically
      const double x = double(k + 1) + 0.6 * ((t.index + 0.5) / per_column - 0.5);
      d += std::to_string(t.index) + ' ';
      put(d, x);
      d += ' ';
      put(d, ok ? *t.r->metrics.convergence_time : NAN);
      d += ok ? " 1 " : " 0 ";
      put(d, ok ? NAN : y_nc);
      d += ' ' + t.r->name + ' ' + to_string(t.r->status) + '\n';
    }
  }

  // the title, and below it the tip/adaptive median ratio with its interval (as in
  // the summary)
  const std::string title = "scene " + scene.name + ": convergence time of each campaign trial";
  std::string ratio_text;
  if (const auto& ratio = cs.thresholds.front().tip_over_adaptive) {
    auto two = [](double v) { return short_num(std::round(v * 100) / 100); };
    if (ratio->value)
      ratio_text = "median tip/adaptive = " + two(*ratio->value);
    else if (ratio->lower_bound)
      ratio_text = "median tip/adaptive > " + two(*ratio->lower_bound);
    else
      ratio_text = "median tip/adaptive: n/a";
    // a one-sided interval as the bound it is (an undetermined end is not a number)
    if (const auto& ci = ratio->ci) {
      const std::string level = short_num(ratio->level * 100) + "% CI ";
      if (ci->two_sided())
        ratio_text += " (" + level + two(*ci->lo) + " - " + two(*ci->hi) + ")";
      else if (ci->lower_bound_only())
        ratio_text += " (" + level + ">= " + two(*ci->lo) + ")";
      else if (ci->upper_bound_only())
        ratio_text += " (" + level + "<= " + two(*ci->hi) + ")";
      else
        ratio_text += " (" + level + "undetermined)";
    }
  }

  std::string& g = f.gp;
  g += "# keyhole: convergence time of every campaign trial of scene " + scene.name +
       " (paper Fig. 15)\n";
  g += "# Re-render with: cd plots && gnuplot " + f.stem + ".gp  (data: " + f.stem + ".dat)\n";
  g += "# A trial that did not converge is drawn on the top row; medians count it as censored\n";
  g += "# (converging after the trial's duration), as the summary's campaign block does.\n";
  g += terminal_head(f.stem, 1000, 700);
  g += "set title " + quote(title) + " font ',13'\n";
  if (!ratio_text.empty())
    g += "set label 101 " + quote(ratio_text) + " at graph 0.5, graph 0.97 center front\n";
  g += "set grid ytics\n";
  // room right of the last column for its median's label
  g += "set xrange [0.35:" + num(double(std::max<size_t>(groups.size(), 1)) + 0.72) + "]\n";
  g += "set yrange [0:" + num(y_top) + "]\n";
  g += "set ylabel " +
       quote("convergence time to " + short_num(scene.metrics.tolerance * 1e3) + " mm [s]") +
       "\n";
  g += "set xtics scale 0 (";
  for (size_t k = 0; k < groups.size(); ++k)
    g += std::string(k ? ", " : "") + quote(controller_caption(groups[k].controller)) + " " +
         std::to_string(k + 1);
  g += ")\n";
  g += "set ytics 0, " + num(step) + ", " + num(k_top * step) + "\n";
  if (not_converged) {
    g += "set ytics add (" + quote("not conv.") + " " + num(y_nc) + ")\n";
    g += "set arrow 100 from graph 0, first " + num(y_nc - 0.5 * step) + " to graph 1, first " +
         num(y_nc - 0.5 * step) + " nohead dt 3 lc rgb '#808080' back\n";
  }
  g += "set key below box\n";
  std::string lines;
  for (size_t k = 0; k < groups.size(); ++k) {
    const auto& gr = groups[k];
    const std::string c = controller_colour(gr.controller);
    const int n = static_cast<int>(gr.trials.size());
    const double x = double(k + 1);
    if (gr.median.value) {
      const double m = *gr.median.value;
      g += "set arrow " + std::to_string(k + 1) + " from " + num(x - 0.34) + ", " + num(m) +
           " to " + num(x + 0.34) + ", " + num(m) + " nohead lw 3 lc rgb '" + c + "' front\n";
      g += "set label " + std::to_string(k + 1) + " " + quote(median_text(gr.median)) + " at " +
           num(x + 0.36) + ", " + num(m) + " left front\n";
    }
    std::string entry = std::string(to_string(gr.controller)) + ": " +
                        median_text(gr.median) + ", " + std::to_string(gr.converged) + "/" + std::to_string(n) +
                        " converged";
    const std::string data = quote(f.stem + ".dat") + " index " + std::to_string(k);
    lines += std::string(lines.empty() ? "" : ", \\\n     ") + data +
             " using 2:3 with points pt 7 ps 1.2 lc rgb '" + c + "' title " + quote(entry);
    if (gr.converged < n) {
      std::string nc = std::string(to_string(gr.controller)) + ": " +
                       std::to_string(n - gr.converged) + " did not converge";
      if (gr.diverged) nc += " (" + std::to_string(gr.diverged) + " diverged)";
      lines += ", \\\n     " + data + " using 2:5 with points pt 2 ps 1.6 lw 2 lc rgb '" + c +
               "' title " + quote(nc);
    }
  }
  if (lines.empty()) {
    g += "set label 100 'no campaign trials' at graph 0.5, graph 0.5 center\n";
    lines = "NaN notitle";
  }
  g += "plot " + lines + "\n";
  g += "unset output\n";
  return f;
}

}  // namespace keyhole::plot::detail
