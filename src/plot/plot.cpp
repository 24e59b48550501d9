#include "plot/plot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <system_error>

extern char** environ;

namespace keyhole::plot {

namespace fs = std::filesystem;

namespace {

// ---- text helpers -------------------------------------------------------------------

// Shortest text that reads back to the same double (deterministic); NaN for
// non-finite values, which gnuplot skips as missing.
void put(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "NaN";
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

// style shared by every script
const char* kPreamble =
    "set terminal pngcairo size 1000,700 font ',11'\n"
    "set termoption noenhanced\n"
    "set encoding utf8\n"
    "set datafile missing 'NaN'\n";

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
  int block = 0;
  for (const auto& r : results) {
    if (r.log.empty()) continue;  // an empty block would shift the indexes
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
    const std::string style =
        " with lines lw 2 lc " + std::to_string(block + 1) + " title " + quote(trial_title(r));
    lines += std::string(lines.empty() ? "" : ", \\\n     ") + "'tip.dat'" + idx +
             " using 1:2" + style;
    elines += std::string(elines.empty() ? "" : ", \\\n     ") + "'tip.dat'" + idx +
              " using 1:3" + style;
    targets.emplace(short_num(mag * 1e3), mag * 1e3);
    ++block;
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
  g += kPreamble;
  g += "set output 'tip.png'\n";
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
  d += "# columns: t [s], then the entries of J_hat (row-major, dimensionless):\n";
  d += "# t";
  for (const auto& l : label) d += ' ' + l;
  d += '\n';
  for (const auto& s : r.log) {
    put(d, s.t);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        d += ' ';
        put(d, s.J_hat(i, j));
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

  std::string& g = f.gp;
  g += "# keyhole: J_hat entries of trial " + r.name + " of scene " + scene.name + "\n";
  g += "# Re-render with: cd plots && gnuplot " + f.stem + ".gp  (data: " + f.stem + ".dat)\n";
  g += kPreamble;
  g += "set output " + quote(f.stem + ".png") + "\n";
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

const char* kMissing =
    "gnuplot not found: wrote plots/*.gp and *.dat; install gnuplot-nox to render them";

}  // namespace

std::string run_gnuplot(const std::string& gnuplot, const fs::path& cwd,
                        const std::string& script) {
  // -d: default settings, no ~/.gnuplot or gnuplotrc, so a script renders the same
  // for everyone
  const RunResult r = run_program({resolve(gnuplot), "-d", script}, &cwd);
  if (r.error.empty()) return {};
  return (r.not_found ? "not found: " : "") + r.error;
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
    for (const auto& r : results) {
      if (r.controller != ControllerType::adaptive) continue;
      const Files f = jhat_plot(scene, r);
      write_file(staging / (f.stem + ".dat"), f.dat);
      write_file(staging / (f.stem + ".gp"), f.gp);
      jobs.push_back({f.stem});
    }
  } catch (const std::exception& e) {
    fs::remove_all(staging, ec);
    throw std::runtime_error("cannot write plots to " + target.string() + ": " + e.what());
  }

  // render; a missing or failing plotter is a warning, never an error
  bool missing = gnuplot.empty();
  for (const auto& job : jobs) {
    if (missing) break;
    const RunResult r = run_program({resolve(gnuplot), "-d", job.stem + ".gp"}, &staging);
    if (r.not_found) {
      missing = true;
    } else if (!r.error.empty()) {
      report.warnings.push_back("gnuplot failed on plots/" + job.stem + ".gp (" + r.error +
                                "); its .gp and .dat are kept");
      fs::remove(staging / (job.stem + ".png"), ec);  // no half-drawn image
    } else if (!fs::exists(staging / (job.stem + ".png"))) {
      report.warnings.push_back("gnuplot wrote no plots/" + job.stem + ".png");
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
    for (const char* ext : {".dat", ".gp", ".png"}) {
      if (fs::exists(target / (job.stem + ext)))
        report.written.push_back("plots/" + job.stem + ext);
    }
  }
  return report;
}

}  // namespace keyhole::plot
