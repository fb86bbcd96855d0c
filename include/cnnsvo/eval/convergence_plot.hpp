#pragma once
// The depth-filter convergence figure (cnnsvo-convergence --plot), three panels:
// - speed: the share of seeds converged after k updates, per prior, as grouped bars;
// - outcome: per prior, every seed as converged within 2 % of its true depth, at 2-5 %, wrong
//   (over 5 %), or not converged, as one stacked bar (fast but wrong is not better);
// - the mean absolute relative depth error (solid) and relative sigma (dashed) after k updates,
//   per prior, on a log scale (sigma spans two decades between the priors), with the seeds
//   behind each step.
#include <string>
#include <vector>

namespace cnnsvo::eval {

struct ConvergencePlotSeries {
  std::string label;
  std::vector<double> converged_share;  // [k - 1]: share of the seeds converged after k updates
  std::vector<double> error, sigma;     // [k]: after k updates (k = 0: the prior), as fractions;
                                        // NaN where no seed reached k (not drawn)
  std::vector<int> seeds_at;            // [k]: seeds behind error[k] and sigma[k]
  // Shares of all seeds: converged within 2 %, converged at 2-5 %, converged wrong (over 5 %);
  // the rest did not converge.
  double accurate_share = 0, middle_share = 0, wrong_share = 0;
  int b = 0, g = 0, r = 0;              // colour (OpenCV BGR)
};

// The outcome panel's colours (OpenCV BGR), for tests and legends.
struct OutcomeColours {
  static constexpr unsigned char accurate[3] = {70, 160, 60};
  static constexpr unsigned char middle[3] = {40, 190, 235};
  static constexpr unsigned char wrong[3] = {60, 60, 210};
  static constexpr unsigned char unconverged[3] = {215, 215, 215};
};

// `title` is the first line, `subtitle` (may be empty) the second. Throws InputError if there is
// nothing to draw, a share is outside [0, 1] or the three outcome shares sum past 1, or the file
// cannot be written.
void plotConvergence(const std::string& path, const std::vector<ConvergencePlotSeries>& series,
                     const std::string& title, const std::string& subtitle = "");

}  // namespace cnnsvo::eval
