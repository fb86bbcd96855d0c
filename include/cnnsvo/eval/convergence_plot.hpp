#pragma once
// The depth-filter convergence figure (cnnsvo-convergence --plot): on the left the share of
// seeds converged after k updates, per prior, as grouped bars; on the right the mean absolute
// relative depth error (solid) and relative sigma (dashed) after k updates, per prior.
#include <string>
#include <vector>

namespace cnnsvo::eval {

struct ConvergencePlotSeries {
  std::string label;
  std::vector<double> converged_share;  // [k - 1]: share of the seeds converged after k updates
  std::vector<double> error, sigma;     // [k]: after k updates (k = 0: the prior), as fractions;
                                        // NaN where no seed reached k (not drawn)
  int b = 0, g = 0, r = 0;              // colour (OpenCV BGR)
};

// Throws InputError if there is nothing to draw or the file cannot be written.
void plotConvergence(const std::string& path, const std::vector<ConvergencePlotSeries>& series,
                     const std::string& title);

}  // namespace cnnsvo::eval
