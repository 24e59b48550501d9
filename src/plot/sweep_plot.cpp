#include "plot/sweep_plot.hpp"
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

std::optional<double> number(const std::optional<std::string>& text) {
  if (!text || text->empty()) return std::nullopt;
  double v = 0;
  const char* b = text->data();
  const char* e = b + text->size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) return std::nullopt;
  return v;
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

const char* metric_label(const std::string& m) {
  if (m == "converged") return "trials converged";
  if (m == "median_final_error") return "median final error (mm)";
  if (m == "rms_tracking_error") return "mean RMS tracking error (mm)";
  return "median convergence time (s)";
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

}  // namespace

PlotReport write_sweep_plots(const fs::path& dir, const sim::SweepTable& t, const std::string& gnuplot,
                             const std::vector<std::string>& formats) {
  PlotReport report;
  const fs::path plots = dir / "plots";
  fs::create_directories(plots);
  bool missing = gnuplot.empty();
  for (std::size_t k = 0; k < t.paths.size(); ++k) {
    // only a path whose every value is a number has an axis
    std::vector<std::pair<double, std::size_t>> xs;  // value, row
    bool numeric = true;
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      if (!t.rows[r].values[k]) continue;
      const auto x = number(t.rows[r].values[k]);
      if (!x) numeric = false;
      else xs.emplace_back(*x, r);
    }
    if (!numeric || xs.empty()) continue;
    std::stable_sort(xs.begin(), xs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    const std::string stem = "sweep_" + std::to_string(k);
    std::string dat = "# " + t.paths[k] + " against " + t.metric + ", one block per controller group\n";
    for (std::size_t g = 0; g < t.groups.size(); ++g) {
      dat += (g ? "\n\n" : "") + std::string("# ") + to_string(t.groups[g]) + "\n";
      for (const auto& [x, r] : xs) {
        const auto y = sim::sweep_metric(t, t.rows[r].groups[g]);
        dat += num(x) + " " + (y ? num(*y) : std::string(kMissingValue)) + "\n";
      }
    }
    // the axes set, so that a plot with no value yet (every median censored) still draws
    bool any_y = false;
    for (std::size_t g = 0; g < t.groups.size(); ++g)
      for (const auto& [x, r] : xs) any_y = any_y || sim::sweep_metric(t, t.rows[r].groups[g]).has_value();
    const double lo = xs.front().first, hi = xs.back().first;
    const double pad = hi > lo ? 0.05 * (hi - lo) : (lo != 0.0 ? 0.05 * std::abs(lo) : 1.0);
    std::string ranges = "set xrange [" + num(lo - pad) + ":" + num(hi + pad) + "]\n";
    if (!any_y) ranges += "set yrange [0:1]\nset label 1 'no value: every median censored' at graph 0.5, 0.5 center\n";
    // several swept paths: the other paths vary along the line too, so points only
    const std::string style = t.paths.size() == 1 ? "linespoints" : "points";
    std::string gp =
        script_head(stem, 1000, 700) +
        "set title " + quote(std::string(metric_label(t.metric)) + " against " + t.paths[k] +
                             (t.paths.size() > 1 ? " (the other swept keys vary too)" : "")) + "\n" +
        "set xlabel " + quote(t.paths[k]) + "\n" + "set ylabel " + quote(metric_label(t.metric)) + "\n" +
        "set grid\nset key outside right top\n" + ranges + "plot ";
    for (std::size_t g = 0; g < t.groups.size(); ++g)
      gp += (g ? ", \\\n     " : "") + quote(stem + ".dat") + " index " + std::to_string(g) + " using 1:2 with " +
            style + " pt 7 lw 2 title " + quote(to_string(t.groups[g]));
    gp += "\nunset output\n";
    write(plots / (stem + ".dat"), dat);
    write(plots / (stem + ".gp"), gp);
    report.written.push_back("plots/" + stem + ".dat");
    report.written.push_back("plots/" + stem + ".gp");
    if (!missing && !render_formats(gnuplot, plots, stem, formats, report)) missing = true;
  }
  if (missing && !report.written.empty())
    report.warnings.push_back("gnuplot not found: wrote plots/sweep_*.gp and *.dat; install gnuplot-nox to render them");
  return report;
}

}  // namespace keyhole::plot
