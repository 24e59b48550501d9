// The plots' shared parts, internal to plot/: text for gnuplot scripts, the
// campaign's groups, the figure families' builders (plot_trials.cpp: a trial's tip,
// J_hat and force; plot_campaign.cpp: the paper's Figs. 13-15) and the plotter's
// process (plot_text.cpp). plot.cpp writes them out.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "plot/plot.hpp"
#include "sim/stats.hpp"

namespace keyhole::plot::detail {

namespace fs = std::filesystem;

// ---- text (plot_text.cpp)
// Shortest text that reads back to the same double (deterministic); the missing-data
// marker for non-finite values, which gnuplot skips.
void put(std::string& out, double v);
std::string num(double v);
// A gnuplot single-quoted string: no escapes inside except '' for a quote.
std::string quote(const std::string& s);
// 6 significant digits, for labels (10 rather than 10.000000000000009)
std::string short_num(double v);
std::string trial_title(const sim::TrialResult& r);
// The campaign index of a trial the generator made (its campaign slot, in a scene
// whose campaign is on), else nothing.
std::optional<int> campaign_index(const Scene& scene, const sim::TrialResult& r);
// one colour per controller, the same in every plot
const char* controller_colour(ControllerType c);
std::string controller_caption(ControllerType c);
// "14.2 s" with 3 significant digits
std::string seconds(double s);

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

bool did_converge(const sim::TrialResult& r);
// The campaign's trials among the results, one group per campaign controller, with
// the statistics of the summary (one module computes both).
std::vector<CampaignGroup> campaign_groups(const sim::CampaignStats& cs);
// "median 0.749 s", or "median > 40 s (censored)" when most trials did not converge
std::string median_text(const sim::CensoredMedian& m);
// A round tic step (1, 2 or 5 x 10^k) giving about `n` intervals over [0, span].
double nice_step(double span, int n);
void write_file(const fs::path& p, const std::string& text);

// ---- a trial's figures (plot_trials.cpp)
// The commanded displacement of a trial: the scene's delta_T for an adjust trial
// (free and locked trials hold T0), else what the log says (T_d - T0).
Vec3 commanded(const Scene& scene, const sim::TrialResult& r);
std::string terminal_head(const std::string& stem, int width, int height);
std::string undrawn_label(const std::vector<std::string>& names);

struct TipPlot {
  std::string dat, gp;
};
TipPlot tip_plot(const Scene& scene, const std::vector<sim::TrialResult>& results);

struct Files {
  std::string stem, dat, gp;
};
Files jhat_plot(const Scene& scene, const sim::TrialResult& r);
Files force_plot(const Scene& scene, const std::vector<sim::TrialResult>& results);

// ---- the campaign's figures, the paper's Figs. 13-15 (plot_campaign.cpp)
Files campaign_displacement(const Scene& scene, const std::vector<CampaignGroup>& groups);
Files campaign_error(const Scene& scene, const std::vector<CampaignGroup>& groups);
Files campaign_convergence(const Scene& scene, const std::vector<CampaignGroup>& groups,
                           const sim::CampaignStats& cs);

// ---- the plotter's process (plot_text.cpp)
struct RunResult {
  bool not_found = false;
  std::string error;  // empty on success
};
RunResult run_program(const std::vector<std::string>& args, const fs::path* cwd);
std::string resolve(const std::string& gnuplot);
void fix_pdf_date_impl(const fs::path& p);
extern const char* const kMissing;

}  // namespace keyhole::plot::detail
