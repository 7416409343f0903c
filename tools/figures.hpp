// Static figures of a plan for papers (paper Fig. 8), drawn with gnuplot:
//
//   strobe.png / strobe.svg   Fig. 8(a)-style: hand and object drawn at several instants of the
//                             twirl (one instant per grasp phase and the switches), later instants
//                             darker; at each switch the regrasping finger is drawn dashed
//   mu_T.png / mu_T.svg       Fig. 8(b)-style: mu_T against the object angle phi (deg) with the
//                             switch angles marked by vertical lines, and the band of mu_T under
//                             contact errors shaded about the curve when the plan has one
//                             (samples[].mu_T_band, planner/mu_band.hpp)
//   schedule.png / .svg       Fig. 7-style: per finger, when it holds the object and when it is
//                             in transit, against phi, with the switches marked
//
// and of a Monte Carlo physics replay (planner/physics_trials.hpp, `regrasp replay --trials`):
//
//   trials.png / trials.svg   histograms of the trials' final position and angle errors with the
//                             tolerances marked, and the pose error against time of the worst
//                             trials next to the nominal replay's
//
// gnuplot is run as `gnuplot` (REGRASP_GNUPLOT overrides the command) on a generated script in a
// temporary directory; the outputs are then moved into DIR atomically (io::write_files_atomic),
// so a failure leaves DIR untouched.
#pragma once

#include "core/plan.hpp"
#include "planner/physics_trials.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace regrasp {

// gnuplot is missing or failed.
struct FigureError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Writes the six files into `dir` (created when missing); returns their paths.
std::vector<std::string> write_plan_figures(const Plan& plan, const std::string& dir);

// The trials figure: `out` ending in .png or .svg is that one file; otherwise a directory
// (created when missing) that gets trials.png and trials.svg. Returns the paths written.
std::vector<std::string> write_trials_figure(const planner::TrialsReport& report, const std::string& out);

}  // namespace regrasp
