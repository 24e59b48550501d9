#include "plot/plot.hpp"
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

extern char** environ;


namespace keyhole::plot {

namespace fs = std::filesystem;
using namespace detail;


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
