#include "plot/plot.hpp"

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

extern char** environ;

namespace keyhole::plot {

namespace fs = std::filesystem;

namespace {

// ---- text helpers -------------------------------------------------------------------

// Shortest text that reads back to the same double (deterministic); the missing-data
// marker for non-finite values, which gnuplot skips.
void put(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += kMissingValue;
    return;
  }
  if (v == 0.0) v = 0.0;  // no "-0"
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::string num(double v) {
  std::string s;
  put(s, v);
  return s;
}

// A gnuplot single-quoted string: no escapes inside except '' for a quote.
std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "''";
    } else if (c == '\n' || c == '\r') {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out + "'";
}

// 6 significant digits, for labels (10 rather than 10.000000000000009)
std::string short_num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 6);
  return std::string(buf, r.ptr);
}

std::string trial_title(const sim::TrialResult& r) {
  return r.name + " (" + to_string(r.controller) + ")";
}

// ---- campaign trials ------------------------------------------------------------------

// The campaign index of a trial the generator made (its campaign slot, in a scene
// whose campaign is on), else nothing.
std::optional<int> campaign_index(const Scene& scene, const sim::TrialResult& r) {
  if (!scene.campaign.enabled || !r.campaign) return std::nullopt;
  return r.campaign->index;
}

// one colour per controller, the same in every plot
const char* controller_colour(ControllerType c) {
  switch (c) {
    case ControllerType::tip: return "#1f77b4";
    case ControllerType::adaptive: return "#d62728";
    case ControllerType::wrist: return "#2ca02c";
    default: break;  // a law added to control/laws.def
  }
  return "#404040";
}

std::string controller_caption(ControllerType c) {
  switch (c) {
    case ControllerType::tip: return "tip (fixed J_hat)";
    case ControllerType::adaptive: return "adaptive (Broyden)";
    case ControllerType::wrist: return "wrist (W impedance)";
    default: break;
  }
  return to_string(c);
}

// "14.2 s" with 3 significant digits
std::string seconds(double s) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, s, std::chars_format::general, 3);
  return std::string(buf, r.ptr) + " s";
}

struct CampaignTrial {
  int index = 0;
  const sim::TrialResult* r = nullptr;
};

struct CampaignGroup {
  ControllerType controller = ControllerType::tip;
  std::vector<CampaignTrial> trials;  // by campaign index
  int converged = 0, diverged = 0;
  sim::CensoredMedian median;  // at the trial tolerance, as in the summary
};

bool did_converge(const sim::TrialResult& r) {
  return r.status == sim::Status::converged && r.metrics.convergence_time.has_value() &&
         std::isfinite(*r.metrics.convergence_time);
}

// The campaign's trials among the results, one group per campaign controller, with
// the statistics of the summary (one module computes both).
std::vector<CampaignGroup> campaign_groups(const sim::CampaignStats& cs) {
  std::vector<CampaignGroup> groups;
  for (std::size_t k = 0; k < cs.groups.size(); ++k) {
    const auto& sg = cs.groups[k];
    CampaignGroup g;
    g.controller = sg.controller;
    for (const sim::TrialResult* r : sg.trials) g.trials.push_back({r->campaign->index, r});
    g.converged = sg.converged;
    g.diverged = sg.diverged;
    g.median = cs.thresholds.front().medians[k];
    groups.push_back(std::move(g));
  }
  return groups;
}

// "median 0.749 s", or "median > 40 s (censored)" when most trials did not converge
std::string median_text(const sim::CensoredMedian& m) {
  if (m.value) return "median " + seconds(*m.value);
  if (m.lower_bound) return "median > " + seconds(*m.lower_bound) + " (censored)";
  return "median none";
}

// A round tic step (1, 2 or 5 x 10^k) giving about `n` intervals over [0, span].
double nice_step(double span, int n) {
  if (!(span > 0) || !std::isfinite(span)) return 1.0;
  const double raw = span / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10.0 * p;
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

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

struct TipPlot {
  std::string dat, gp;
};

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

struct Files {
  std::string stem, dat, gp;
};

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
    truth = scene.orifice.jacobian;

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

// ---- child process --------------------------------------------------------------------

struct RunResult {
  bool not_found = false;
  std::string error;  // empty on success
};

RunResult run_program(const std::vector<std::string>& args, const fs::path* cwd) {
  RunResult res;
  int pipefd[2];
  if (pipe2(pipefd, O_CLOEXEC) != 0) {
    res.error = std::string("pipe: ") + std::strerror(errno);
    return res;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 2);
  std::string dir;
  if (cwd) {
    dir = cwd->string();
    posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  }
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);

  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(pipefd[1]);
  if (rc != 0) {
    close(pipefd[0]);
    res.not_found = rc == ENOENT || rc == EACCES || rc == ENOTDIR;
    res.error = args[0] + ": " + std::strerror(rc);
    return res;
  }
  std::string err;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(pipefd[0], buf, sizeof buf);
    if (n > 0) {
      if (err.size() < 4000) err.append(buf, static_cast<size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  close(pipefd[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      res.error = std::string("waitpid: ") + std::strerror(errno);
      return res;
    }
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return res;
  // exec failures inside the child (e.g. glibc fallbacks) surface as 127
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127 && err.empty()) res.not_found = true;
  // gnuplot's last line says what and where ("tip.gp" line 23: ...)
  while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
  if (const auto nl = err.find_last_of('\n'); nl != std::string::npos) err.erase(0, nl + 1);
  res.error = WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                : "killed by signal " + std::to_string(WTERMSIG(status));
  if (!err.empty()) res.error += ": " + err;
  return res;
}

// A plotter named by a path (not a bare name for PATH) is made absolute, since the
// child runs in the plots folder.
std::string resolve(const std::string& gnuplot) {
  if (gnuplot.find('/') == std::string::npos) return gnuplot;
  return fs::absolute(gnuplot).string();
}

// cairo stamps a PDF with the time it was made; the same run must give the same
// bytes, so the stamp becomes the epoch (same length: the file's offsets hold)
void fix_pdf_date_impl(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::string key = "/CreationDate (D:";
  const std::size_t at = text.find(key);
  if (at == std::string::npos) return;
  std::size_t i = at + key.size();
  const char epoch[] = "19700101000000";
  for (std::size_t k = 0; k < sizeof epoch - 1 && i < text.size() && text[i] >= '0' && text[i] <= '9'; ++k, ++i)
    text[i] = epoch[k];
  write_file(p, text);
}

const char* kMissing =
    "gnuplot not found: wrote plots/*.gp and *.dat; install gnuplot-nox to render them";

}  // namespace

std::string run_gnuplot(const std::string& gnuplot, const fs::path& cwd,
                        const std::string& script, const std::string& format) {
  // -d: default settings, no ~/.gnuplot or gnuplotrc, so a script renders the same
  // for everyone
  std::vector<std::string> args{resolve(gnuplot), "-d"};
  if (!format.empty()) args.insert(args.end(), {"-e", "format='" + format + "'"});
  args.push_back(script);
  const RunResult r = run_program(args, &cwd);
  if (r.error.empty()) return {};
  return (r.not_found ? "not found: " : "") + r.error;
}

std::string script_head(const std::string& stem, int width, int height) {
  return terminal_head(stem, width, height);
}

void fix_pdf_date(const fs::path& pdf) { fix_pdf_date_impl(pdf); }

bool render_formats(const std::string& gnuplot, const fs::path& plots, const std::string& stem,
                    const std::vector<std::string>& formats, PlotReport& report) {
  for (const std::string& format : formats) {
    const std::string out = stem + "." + format;
    const std::string err = run_gnuplot(gnuplot, plots, stem + ".gp", format);
    if (err.rfind("not found: ", 0) == 0) return false;
    if (!err.empty()) {
      report.warnings.push_back("gnuplot failed on plots/" + stem + ".gp as " + format + " (" + err +
                                "); its .gp and .dat are kept");
      std::error_code ec;
      fs::remove(plots / out, ec);
    } else {
      if (format == "pdf") fix_pdf_date(plots / out);
      report.written.push_back("plots/" + out);
    }
  }
  return true;
}

bool gnuplot_available(const std::string& gnuplot) {
  if (gnuplot.empty()) return false;
  return run_program({resolve(gnuplot), "--version"}, nullptr).error.empty();
}

PlotReport write_plots(const fs::path& dir, const Scene& scene,
                       const std::vector<sim::TrialResult>& results,
                       const std::string& gnuplot) {
  PlotReport report;
  const fs::path root = fs::absolute(dir).lexically_normal();
  const fs::path target = root / "plots";
  const fs::path staging = root / (".plots.tmp-" + std::to_string(getpid()));
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) throw std::runtime_error("cannot create " + root.string() + ": " + ec.message());
  fs::remove_all(staging, ec);

  struct Job {
    std::string stem;  // the script is stem.gp, its output stem.png
  };
  std::vector<Job> jobs;
  try {
    fs::create_directories(staging);
    const TipPlot tip = tip_plot(scene, results);
    write_file(staging / "tip.dat", tip.dat);
    write_file(staging / "tip.gp", tip.gp);
    jobs.push_back({"tip"});
    if (scene.orifice.type != OrificeType::jacobian) {
      const Files f = force_plot(scene, results);
      write_file(staging / (f.stem + ".dat"), f.dat);
      write_file(staging / (f.stem + ".gp"), f.gp);
      jobs.push_back({f.stem});
    }
    if (scene.campaign.enabled) {
      const sim::CampaignStats cs = sim::campaign_stats(scene, results);
      const auto groups = campaign_groups(cs);
      for (const Files& f : {campaign_displacement(scene, groups), campaign_error(scene, groups),
                             campaign_convergence(scene, groups, cs)}) {
        if (!f.dat.empty()) write_file(staging / (f.stem + ".dat"), f.dat);
        write_file(staging / (f.stem + ".gp"), f.gp);
        jobs.push_back({f.stem});
      }
    }
    for (const auto& r : results) {
      if (r.controller != ControllerType::adaptive) continue;
      const Files f = jhat_plot(scene, r);
      write_file(staging / (f.stem + ".dat"), f.dat);
      write_file(staging / (f.stem + ".gp"), f.gp);
      jobs.push_back({f.stem});
    }
    // sensors or a moving target: the target's true and measured path with the tip
    for (const auto& r : results) {
      if (!r.measured) continue;
      const PlotScript f = trial_tracking_plot(scene, r);
      write_file(staging / (f.stem + ".dat"), f.dat);
      write_file(staging / (f.stem + ".gp"), f.gp);
      jobs.push_back({f.stem});
    }
  } catch (const std::exception& e) {
    fs::remove_all(staging, ec);
    throw std::runtime_error("cannot write plots to " + target.string() + ": " + e.what());
  }

  // a trial no plot can draw is said, not dropped
  std::string undrawn;
  for (const auto& r : results)
    if (r.log.empty()) undrawn += (undrawn.empty() ? "'" : ", '") + r.name + "'";
  if (!undrawn.empty())
    report.warnings.push_back("plots: no samples logged for trial " + undrawn +
                              ": not drawn (each plot names it)");

  // render each script in each format; a missing or failing plotter is a warning,
  // never an error
  bool missing = gnuplot.empty();
  for (const auto& job : jobs) {
    for (const std::string& format : scene.plots.formats) {
      if (missing) break;
      const std::string out = job.stem + "." + format;
      const RunResult r = run_program(
          {resolve(gnuplot), "-d", "-e", "format='" + format + "'", job.stem + ".gp"}, &staging);
      if (r.not_found) {
        missing = true;
      } else if (!r.error.empty()) {
        report.warnings.push_back("gnuplot failed on plots/" + job.stem + ".gp as " + format + " (" +
                                  r.error + "); its .gp and .dat are kept");
        fs::remove(staging / out, ec);  // no half-drawn image
      } else if (!fs::exists(staging / out)) {
        report.warnings.push_back("gnuplot wrote no plots/" + out);
      } else if (format == "pdf") {
        fix_pdf_date_impl(staging / out);
      }
    }
  }
  if (missing) report.warnings.push_back(kMissing);

  try {
    // swap in: the old plots (if any) go aside first, then are removed
    const fs::path old = root / (".plots.old-" + std::to_string(getpid()));
    const bool had_old = fs::exists(target);
    if (had_old) {
      fs::remove_all(old, ec);
      fs::rename(target, old);
    }
    fs::rename(staging, target);
    if (had_old) fs::remove_all(old, ec);
  } catch (const std::exception& e) {
    fs::remove_all(staging, ec);
    throw std::runtime_error("cannot write plots to " + target.string() + ": " + e.what());
  }

  for (const auto& job : jobs) {
    std::vector<std::string> exts{".dat", ".gp"};
    for (const std::string& format : scene.plots.formats) exts.push_back("." + format);
    for (const std::string& ext : exts) {
      if (fs::exists(target / (job.stem + ext)))
        report.written.push_back("plots/" + job.stem + ext);
    }
  }
  return report;
}

}  // namespace keyhole::plot
