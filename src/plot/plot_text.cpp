#include "plot/plot_detail.hpp"

#include "control/laws.hpp"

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
#include "core/text.hpp"

extern char** environ;


namespace keyhole::plot::detail {

// ---- text helpers -------------------------------------------------------------------

// Shortest text that reads back to the same double (deterministic); the missing-data
// marker for non-finite values, which gnuplot skips.
void put(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += kMissingValue;
    return;
  }
  if (v == 0.0) v = 0.0;  // no "-0"
  append_shortest(out, v);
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

// one colour per controller, the same in every plot (the law's table)
const char* controller_colour(ControllerType c) { return control::law(c).colour; }

std::string controller_caption(ControllerType c) { return control::law(c).caption; }

// "14.2 s" with 3 significant digits
std::string seconds(double s) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, s, std::chars_format::general, 3);
  return std::string(buf, r.ptr) + " s";
}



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

// ---- child process --------------------------------------------------------------------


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

const char* const kMissing =
    "gnuplot not found: wrote plots/*.gp and *.dat; install gnuplot-nox to render them";

}  // namespace keyhole::plot::detail
