#include "plot/plot_detail.hpp"

#include "orifice/orifice.hpp"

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

// ---- tip response ---------------------------------------------------------------------

// The commanded displacement of a trial: the scene's delta_T for an adjust trial
// (free and locked trials hold T0), else what the log says (T_d - T0).
Vec3 commanded(const Scene& scene, const sim::TrialResult& r) {
  for (const auto& t : scene.trials) {
    if (t.name == r.name) return t.mode == Mode::adjust ? t.delta_T : Vec3::Zero();
  }
  if (!r.log.empty()) return r.log.front().T_d - r.log.front().T;
  return Vec3::Zero();
}

// The head of every script: the terminal and the output, PNG unless gnuplot is
// given another `format` (gnuplot -e "format='pdf'" STEM.gp), the same figure at the
// same size in each (PDF at 72 dpi, cairo's points), then the shared style.
std::string terminal_head(const std::string& stem, int width, int height) {
  const std::string px = std::to_string(width) + "," + std::to_string(height);
  char in[64];
  std::snprintf(in, sizeof in, "%.4gin,%.4gin", width / 72.0, height / 72.0);
  return "# format: png (default), pdf or svg: gnuplot -e \"format='svg'\" " + stem + ".gp\n"
         "if (!exists('format')) format = 'png'\n"
         "if (format eq 'pdf') {\n"
         "  set terminal pdfcairo size " + std::string(in) + " font ',11'\n"
         "} else {\n"
         "  if (format eq 'svg') {\n"
         "    set terminal svg size " + px + " dynamic font ',11'\n"
         "  } else {\n"
         "    set terminal pngcairo size " + px + " font ',11'\n"
         "  }\n"
         "}\n"
         "set termoption noenhanced\n"
         "set encoding utf8\n"
         "set datafile missing " + quote(kMissingValue) + "\n"
         "set output " + quote(stem + ".") + ".format\n";
}

// Trials a plot cannot draw (no samples logged), named in the data's header and on
// the figure, so that none goes missing unsaid.
std::string undrawn_label(const std::vector<std::string>& names) {
  if (names.empty()) return "";
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  return "set label 9 " + quote("not drawn (no samples): " + list) +
         " at screen 0.01, screen 0.015 left font ',9' tc rgb '#b00000'\n";
}


TipPlot tip_plot(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  TipPlot p;
  std::string& d = p.dat;
  d += "# keyhole tip response, scene " + scene.name + "\n";
  d += "# columns: t [s], disp [mm] = (T - T0).u with u = dT/|dT| (|T - T0| when dT = 0),\n";
  d += "#          e [mm] = |T_d - T|, dx dy dz [mm] = T - T0\n";
  d += "# one block per trial, two blank lines apart: gnuplot's `index N` selects trial N\n";

  std::string lines;   // plot clauses, top panel
  std::string elines;  // plot clauses, bottom panel
  std::map<std::string, double> targets;  // the distinct |dT| (label -> mm)
  std::map<ControllerType, int> campaign_count;  // campaign trials drawn, per controller
  int block = 0;
  std::vector<std::string> skipped;
  for (const auto& r : results) {
    if (r.log.empty()) {  // an empty block would shift the indexes
      skipped.push_back(r.name);
      continue;
    }
    const Vec3 dT = commanded(scene, r);
    const double mag = dT.norm();
    const Vec3 u = mag > 0 ? Vec3(dT / mag) : Vec3::Zero();
    const Vec3 T0 = r.log.front().T;
    if (block > 0) d += "\n\n";
    d += "# index " + std::to_string(block) + ": " + trial_title(r) + ", dT = [" +
         num(dT.x() * 1e3) + ", " + num(dT.y() * 1e3) + ", " + num(dT.z() * 1e3) + "] mm\n";
    d += "# t disp e dx dy dz\n";
    for (const auto& s : r.log) {
      const Vec3 dx = s.T - T0;
      const double disp = mag > 0 ? dx.dot(u) : dx.norm();
      put(d, s.t);
      d += ' ';
      put(d, disp * 1e3);
      d += ' ';
      put(d, s.e * 1e3);
      for (int i = 0; i < 3; ++i) {
        d += ' ';
        put(d, dx[i] * 1e3);
      }
      d += '\n';
    }
    const std::string idx = " index " + std::to_string(block);
    // a campaign trial: a thin line in its controller's colour, no legend of its own
    // (one entry per controller below); any other trial keeps its own colour and entry
    const bool in_campaign = campaign_index(scene, r).has_value();
    if (in_campaign) ++campaign_count[r.controller];
    const std::string style =
        in_campaign
            ? std::string(" with lines lw 1 lc rgb '") + controller_colour(r.controller) +
                  "' notitle"
            : " with lines lw 2 lc " + std::to_string(block + 1) + " title " +
                  quote(trial_title(r));
    lines += std::string(lines.empty() ? "" : ", \\\n     ") + "'tip.dat'" + idx +
             " using 1:2" + style;
    elines += std::string(elines.empty() ? "" : ", \\\n     ") + "'tip.dat'" + idx +
              " using 1:3" + style;
    targets.emplace(short_num(mag * 1e3), mag * 1e3);
    ++block;
  }
  for (const auto& [c, n] : campaign_count) {
    const std::string entry = std::string(", \\\n     NaN with lines lw 1 lc rgb '") +
                              controller_colour(c) + "' title " +
                              quote(std::string(to_string(c)) + " (" + std::to_string(n) +
                                    " trials)");
    lines += entry;
    elines += entry;
  }
  for (const auto& [label, mm] : targets) {
    const std::string title =
        mm > 0 ? "target |dT| = " + label + " mm" : std::string("target (hold T0)");
    lines += ", \\\n     " + num(mm) + " with lines dt 2 lw 1.5 lc rgb '#404040' title " +
             quote(title);
  }

  std::string& g = p.gp;
  g += "# keyhole: tip response of every trial of scene " + scene.name + "\n";
  g += "# Re-render with: cd plots && gnuplot tip.gp  (data: tip.dat, see its header)\n";
  g += terminal_head("tip", 1000, 700);
  g += undrawn_label(skipped);
  g += "set multiplot layout 2,1 title " + quote("scene " + scene.name) + " font ',13'\n";
  g += "set grid\n";
  g += "set autoscale xfix\n";
  g += "set offsets 0, 0, graph 0.05, graph 0.05\n";
  g += "set xlabel 'time [s]'\n";
  // the key beside the panels (never over a curve), fixed margins so they line up
  g += "set key outside right top box\n";
  g += "set lmargin at screen 0.08\n";
  g += "set rmargin at screen 0.75\n";
  if (block == 0) g += "set label 1 'no samples' at graph 0.5, graph 0.5 center\n";
  g += "set title 'tip displacement along the commanded direction dT'\n";
  g += "set ylabel 'displacement [mm]'\n";
  g += block ? "plot " + lines + "\n" : "plot [0:1][0:1] NaN notitle\n";
  g += "set title 'tip error'\n";
  g += "set ylabel 'error |T_d - T| [mm]'\n";
  g += "set yrange [0:*]\n";
  g += "set offsets 0, 0, graph 0.05, 0\n";  // an error is never below 0
  g += block ? "plot " + elines + "\n" : "plot [0:1][0:1] NaN notitle\n";
  g += "unset multiplot\n";
  g += "unset output\n";
  return p;
}

// ---- J_hat ----------------------------------------------------------------------------


Files jhat_plot(const Scene& scene, const sim::TrialResult& r) {
  Files f;
  f.stem = r.name + "_J_hat";
  const char* axes = "xyz";
  std::string label[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) label[3 * i + j] = std::string("J_") + axes[i] + axes[j];

  std::string& d = f.dat;
  d += "# keyhole J_hat estimate, scene " + scene.name + ", trial " + trial_title(r) + "\n";
  // a physical orifice probed during the trial: its J (the last probe) beside J_hat
  const bool probed = r.probed && r.orifice != OrificeType::jacobian;
  d += "# columns: t [s], then the entries of J_hat (row-major, dimensionless)";
  d += probed ? ",\n#          then those of the last probed J (output.probe_dt):\n" : ":\n";
  d += "# t";
  for (const auto& l : label) d += ' ' + l;
  if (probed)
    for (const auto& l : label) d += ' ' + l + "_probed";
  d += '\n';
  for (const auto& s : r.log) {
    put(d, s.t);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        d += ' ';
        put(d, s.J_hat(i, j));
      }
    if (probed)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          d += ' ';
          put(d, s.J_p(i, j));
        }
    d += '\n';
  }

  // the plant's true J, drawn dashed when the scene's orifice is the linear one
  std::optional<Mat3> truth;
  if (r.orifice == OrificeType::jacobian && scene.orifice.type == OrificeType::jacobian)
    truth = orifice::plant_jacobian(scene.orifice);

  // nine distinguishable colours; diagonal entries drawn heavier
  static const char* colours[9] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                   "#8c564b", "#e377c2", "#7f7f7f", "#17becf"};
  const std::string data = quote(f.stem + ".dat");
  std::string lines;
  for (int k = 0; k < 9; ++k) {
    const bool diag = k % 4 == 0;
    lines += std::string(k ? ", \\\n     " : "") + data + " using 1:" + std::to_string(k + 2) +
             " with lines lw " + (diag ? "2.5" : "1.5") + " lc rgb '" + colours[k] +
             "' title " + quote(label[k]);
  }
  if (truth) {
    for (int k = 0; k < 9; ++k) {
      lines += ", \\\n     " + num((*truth)(k / 3, k % 3)) + " with lines dt 2 lw 1 lc rgb '" +
               colours[k] + "' notitle";
    }
    lines += ", \\\n     NaN with lines dt 2 lw 1 lc rgb '#404040' title 'true J (dashed)'";
  }
  if (probed) {
    for (int k = 0; k < 9; ++k)
      lines += ", \\\n     " + data + " using 1:" + std::to_string(k + 11) +
               " with steps dt 2 lw 1 lc rgb '" + colours[k] + "' notitle";
    lines += ", \\\n     NaN with lines dt 2 lw 1 lc rgb '#404040' title 'probed J (dashed)'";
  }

  std::string& g = f.gp;
  g += "# keyhole: J_hat entries of trial " + r.name + " of scene " + scene.name + "\n";
  g += "# Re-render with: cd plots && gnuplot " + f.stem + ".gp  (data: " + f.stem + ".dat)\n";
  g += terminal_head(f.stem, 1000, 700);
  g += "set title " + quote("scene " + scene.name + ": J_hat of trial " + trial_title(r)) +
       " font ',13'\n";
  g += "set grid\n";
  g += "set autoscale xfix\n";
  g += "set offsets 0, 0, graph 0.05, graph 0.05\n";
  g += "set xlabel 'time [s]'\n";
  g += "set ylabel 'J_hat entry [-]'\n";
  g += "set key outside right top box\n";
  if (r.log.empty()) {
    g += "set label 1 'no samples' at graph 0.5, graph 0.5 center\n";
    g += "plot [0:1][0:1] NaN notitle\n";
  } else {
    g += "plot " + lines + "\n";
  }
  g += "unset output\n";
  return f;
}

// ---- orifice force ------------------------------------------------------------------

// The force of a physical orifice on the instrument against time: |F| of every trial
// on top, its components below.
Files force_plot(const Scene& scene, const std::vector<sim::TrialResult>& results) {
  Files f;
  f.stem = "force";
  std::string& d = f.dat;
  d += "# keyhole orifice force on the instrument, scene " + scene.name + "\n";
  d += "# columns: t [s], |F| [N], F_x F_y F_z [N] (robot frame)\n";
  d += "# one block per trial, two blank lines apart: gnuplot's `index N` selects trial N\n";
  std::string top, bottom;
  std::map<ControllerType, int> campaign_count;
  static const char* comp_colour[3] = {"#d62728", "#2ca02c", "#1f77b4"};
  int block = 0;
  std::vector<std::string> skipped;
  for (const auto& r : results) {
    if (r.log.empty()) {
      skipped.push_back(r.name);
      continue;
    }
    d += block ? "\n\n" : "";
    d += "# index " + std::to_string(block) + ": " + trial_title(r) + "\n# t F Fx Fy Fz\n";
    for (const auto& s : r.log) {
      put(d, s.t);
      d += ' ';
      put(d, s.F.norm());
      for (int i = 0; i < 3; ++i) {
        d += ' ';
        put(d, s.F[i]);
      }
      d += '\n';
    }
    const std::string src = "'force.dat' index " + std::to_string(block);
    const bool in_campaign = campaign_index(scene, r).has_value();
    if (in_campaign) ++campaign_count[r.controller];
    top += std::string(top.empty() ? "" : ", \\\n     ") + src + " using 1:2" +
           (in_campaign ? std::string(" with lines lw 1 lc rgb '") +
                              controller_colour(r.controller) + "' notitle"
                        : " with lines lw 2 lc " + std::to_string(block + 1) + " title " +
                              quote(trial_title(r)));
    // components: one colour per axis, one dash pattern per trial
    for (int i = 0; i < 3; ++i)
      bottom += std::string(bottom.empty() ? "" : ", \\\n     ") + src + " using 1:" +
                std::to_string(i + 3) + " with lines lw 1 dt " + std::to_string(block % 5 + 1) +
                " lc rgb '" + comp_colour[i] + "' notitle";
    ++block;
  }
  for (const auto& [c, n] : campaign_count)
    top += std::string(", \\\n     NaN with lines lw 1 lc rgb '") + controller_colour(c) +
           "' title " + quote(std::string(to_string(c)) + " (" + std::to_string(n) + " trials)");
  for (int i = 0; i < 3; ++i)
    bottom += std::string(", \\\n     NaN with lines lw 1 lc rgb '") + comp_colour[i] +
              "' title " + quote(std::string("F_") + "xyz"[i]);
  const std::optional<double> limit = force_limit(scene);
  if (limit) {
    const std::string line = ", \\\n     " + num(*limit) +
                             " with lines dt 2 lw 1.5 lc rgb '#000000' title " +
                             quote("force limit " + short_num(*limit) + " N");
    top += line;
  }

  std::string& g = f.gp;
  g += "# keyhole: orifice force on the instrument, every trial of scene " + scene.name + "\n";
  g += "# Re-render with: cd plots && gnuplot force.gp  (data: force.dat, see its header)\n";
  g += terminal_head("force", 1000, 700);
  g += undrawn_label(skipped);
  g += "set multiplot layout 2,1 title " + quote("scene " + scene.name + ": orifice force") +
       " font ',13'\n";
  g += "set grid\n";
  g += "set autoscale xfix\n";
  g += "set xlabel 'time [s]'\n";
  g += "set key outside right top box\n";
  g += "set lmargin at screen 0.08\n";
  g += "set rmargin at screen 0.75\n";
  if (block == 0) g += "set label 1 'no samples' at graph 0.5, graph 0.5 center\n";
  g += "set title 'magnitude'\n";
  g += "set ylabel '|F| [N]'\n";
  g += "set yrange [0:*]\n";
  g += "set offsets 0, 0, graph 0.05, 0\n";
  g += block ? "plot " + top + "\n" : "plot [0:1][0:1] NaN notitle\n";
  g += "set title 'components (robot frame)'\n";
  g += "set ylabel 'F [N]'\n";
  g += "set autoscale y\n";
  g += "set offsets 0, 0, graph 0.05, graph 0.05\n";
  g += block ? "plot " + bottom + "\n" : "plot [0:1][0:1] NaN notitle\n";
  g += "unset multiplot\n";
  g += "unset output\n";
  return f;
}

}  // namespace keyhole::plot::detail
