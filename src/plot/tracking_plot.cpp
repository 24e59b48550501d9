#include "plot/tracking_plot.hpp"
#include "plot/plot_detail.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <stdexcept>

namespace keyhole::plot {

namespace fs = std::filesystem;

namespace {

// shortest round-trip text; gnuplot's missing-data marker for non-finite values
using detail::num;

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : (c == '\n' || c == '\r') ? std::string(" ") : std::string(1, c);
  return out + "'";
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

// one colour per controller group, as the campaign plots
const char* group_colour(ControllerType c) {
  switch (c) {
    case ControllerType::wrist: return "#2ca02c";
    case ControllerType::tip: return "#1f77b4";
    case ControllerType::adaptive: return "#d62728";
    default: return "#9467bd";
  }
}

}  // namespace

PlotScript trial_tracking_plot(const Scene& scene, const sim::TrialResult& r) {
  PlotScript f;
  f.stem = r.name + "_tracking";
  // the measured tip differs from the truth only with a tip tracker or quantized encoders
  const bool tip_measured = scene.sensors.tip.enabled || scene.sensors.encoders.enabled;
  const Vec3 ref = r.log.empty() ? Vec3::Zero() : r.log.front().X;
  std::string& d = f.dat;
  d += "# keyhole tracking, scene " + scene.name + ", trial " + r.name + " (" + to_string(r.controller) + ")\n";
  d += "# positions in mm from the true target at t = 0 (robot frame); errors in mm\n";
  d += "# t X_x X_y X_z Td_x Td_y Td_z T_x T_y T_z Tm_x Tm_y Tm_z |X-T| |Td-T|\n";
  for (const sim::Sample& s : r.log) {
    d += num(s.t);
    for (const Vec3* v : {&s.X, &s.T_d, &s.T, &s.T_m})
      for (int i = 0; i < 3; ++i) d += " " + num(1e3 * ((*v)[i] - ref[i]));
    d += " " + num(1e3 * (s.X - s.T).norm()) + " " + num(1e3 * (s.T_d - s.T).norm()) + "\n";
  }
  const std::string data = quote(f.stem + ".dat");
  std::string& g = f.gp;
  g += "# keyhole: the target and the tip of trial " + r.name + " of scene " + scene.name + "\n";
  g += "# Re-render with: cd plots && gnuplot " + f.stem + ".gp  (data: " + f.stem + ".dat)\n";
  g += script_head(f.stem, 1000, 1100);
  if (r.log.empty()) {
    g += "set title " + quote("scene " + scene.name + ", trial " + r.name + ": no samples") + "\n";
    g += "set label 1 'no samples' at graph 0.5, graph 0.5 center\nplot [0:1][0:1] NaN notitle\nunset output\n";
    return f;
  }
  g += "set multiplot layout 4,1 title " +
       quote("scene " + scene.name + ", trial " + r.name + " (" + to_string(r.controller) +
             "): target (true, measured) and tip") + " font ',13'\n";
  g += "set grid\nset autoscale xfix\nset offsets 0, 0, graph 0.05, graph 0.05\n";
  g += "set key outside right top\nset lmargin 12\nset rmargin 26\n";
  const char* axes = "xyz";
  for (int a = 0; a < 3; ++a) {
    const auto col = [&](int k) { return std::to_string(2 + 3 * k + a); };
    g += "unset xlabel\nset ylabel " + quote(std::string(1, axes[a]) + " [mm]") + "\n";
    g += "plot " + data + " using 1:" + col(0) + " with lines lw 2 lc rgb '#2ca02c' title 'target (true)', \\\n"
         "     " + data + " using 1:" + col(1) + " with points pt 7 ps 0.3 lc rgb '#2ca02c' title 'target (measured)', \\\n"
         "     " + data + " using 1:" + col(2) + " with lines lw 2 lc rgb '#d62728' title 'tip (true)'";
    if (tip_measured)
      g += ", \\\n     " + data + " using 1:" + col(3) + " with points pt 7 ps 0.3 lc rgb '#d62728' title 'tip (measured)'";
    g += "\n";
  }
  g += "set xlabel 'time [s]'\nset ylabel 'error [mm]'\nset yrange [0:*]\n";
  g += "plot " + data + " using 1:14 with lines lw 2 lc rgb '#000000' title '|target - T| (true)', \\\n"
       "     " + data + " using 1:15 with lines lw 1 lc rgb '#7f7f7f' title '|T_d - T| (seen)', \\\n"
       "     " + num(1e3 * scene.metrics.tolerance) + " with lines dt 2 lw 1 lc rgb '#404040' title 'tolerance'\n";
  g += "unset multiplot\nunset output\n";
  return f;
}

PlotReport write_sweep_tracking_plot(const fs::path& dir, const sim::SweepTable& t, const std::string& gnuplot,
                                     const std::vector<std::string>& formats) {
  PlotReport report;
  std::vector<std::size_t> groups;
  for (std::size_t k = 0; k < t.groups.size(); ++k)
    if (t.tracked[k]) groups.push_back(k);
  if (groups.empty() || t.rows.empty()) return report;
  const fs::path plots = dir / "plots";
  fs::create_directories(plots);
  const std::string stem = "sweep_tracking";
  // groups side by side at each variant; a trial's dot spread across its group's slot
  const double slot = 0.7 / static_cast<double>(groups.size());
  std::string dat = "# RMS tracking error (mm) of each variant, per controller group: two blocks per group,\n"
                    "# the mean with its bootstrap interval (x mean lo hi), then every trial (x rms)\n";
  std::size_t block = 0;
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const std::size_t k = groups[gi];
    const double off = (static_cast<double>(gi) - 0.5 * static_cast<double>(groups.size() - 1)) * slot;
    dat += (block++ ? "\n\n" : "") + std::string("# ") + to_string(t.groups[k]) + ": x mean lo hi\n";
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const auto& c = t.rows[r].groups[k].tracking;
      if (!c) continue;
      dat += num(static_cast<double>(r) + off) + " " + num(1e3 * c->rms_mean) + " " + num(1e3 * c->rms_lo) + " " +
             num(1e3 * c->rms_hi) + "\n";
    }
    dat += "\n\n# " + std::string(to_string(t.groups[k])) + ": x rms of each trial\n";
    ++block;
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const auto& c = t.rows[r].groups[k].tracking;
      if (!c) continue;
      const double n = static_cast<double>(c->rms.size());
      for (std::size_t i = 0; i < c->rms.size(); ++i) {
        const double x = static_cast<double>(r) + off + 0.6 * slot * ((static_cast<double>(i) + 0.5) / n - 0.5);
        dat += num(x) + " " + num(1e3 * c->rms[i]) + "\n";
      }
    }
  }
  // the variants' folder names, cut to fit under the axis (sweep.csv has them whole)
  std::string tics;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    std::string name = t.rows[r].dir;
    if (name.size() > 28) name = name.substr(0, 26) + "..";
    tics += (r ? ", " : "") + quote(name) + " " + std::to_string(r);
  }
  std::string gp = "# keyhole: RMS tracking error of each sweep variant (the sweep.csv numbers)\n"
                   "# Re-render with: cd plots && gnuplot " + stem + ".gp  (data: " + stem + ".dat)\n" +
                   script_head(stem, 1000, 700) +
                   "set title 'RMS tracking error after first convergence, per variant (dots: trials; bars: mean, 95 % bootstrap interval)'\n"
                   "set ylabel 'RMS tracking error [mm]'\nset grid ytics\nset key outside right top\n"
                   "set xrange [-0.5:" + num(static_cast<double>(t.rows.size()) - 0.5) + "]\nset yrange [0:*]\n"
                   "set bmargin 11\nset rmargin 16\nset xtics rotate by -40 left (" + tics + ")\nplot ";
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const std::string name = to_string(t.groups[groups[gi]]);
    const std::string colour = group_colour(t.groups[groups[gi]]);
    gp += (gi ? ", \\\n     " : "") + quote(stem + ".dat") + " index " + std::to_string(2 * gi + 1) +
          " using 1:2 with points pt 7 ps 0.6 lc rgb '" + colour + "' notitle, \\\n     " + quote(stem + ".dat") +
          " index " + std::to_string(2 * gi) + " using 1:2:3:4 with yerrorbars pt 5 ps 1.2 lw 2 lc rgb '" + colour +
          "' title " + quote(name);
  }
  gp += "\nunset output\n";
  write(plots / (stem + ".dat"), dat);
  write(plots / (stem + ".gp"), gp);
  report.written.push_back("plots/" + stem + ".dat");
  report.written.push_back("plots/" + stem + ".gp");
  const bool missing = gnuplot.empty() || !render_formats(gnuplot, plots, stem, formats, report);
  if (missing)
    report.warnings.push_back("gnuplot not found: wrote plots/" + stem + ".gp and .dat; install gnuplot-nox to render them");
  return report;
}

}  // namespace keyhole::plot
