// The mu_T band's command-line options (planner/mu_band.hpp), shared by `regrasp plan` and
// `regrasp replay --band`:
//   --band-delta M       contact error along the surface (m; default 0.5 % of the object length,
//                        the physics trials' default contact error)
//   --band-friction F    holding is checked at mu (1 - F) (default 0.2, the trials' friction range)
//   --band-grid N        offsets per contact over [-delta, delta], odd (default 3: -delta, 0, +delta)
//   --band-every N       every N-th sample of a phase (and its last) gets a band (default 1)
// A bad value is one line naming the option, exit 1, before anything runs.
#pragma once

#include "planner/mu_band.hpp"
#include "tools/cli.hpp"

#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>

namespace regrasp::cli {

struct BandCli {
  std::optional<double> delta;
  double friction = planner::kDefaultBandFriction;
  int grid = 3;
  int every = 1;

  // Declares the options; `needs` (may be null) is an option they require.
  void add(CLI::App& sub, CLI::Option* needs = nullptr) {
    CLI::Option* o[4] = {
        sub.add_option("--band-delta", delta,
                       "mu_T band: contact error along the surface (m; default 0.5 % of the object length)"),
        sub.add_option("--band-friction", friction, "mu_T band: holding is checked at mu (1 - F)")->capture_default_str(),
        sub.add_option("--band-grid", grid, "mu_T band: offsets per contact over [-delta, delta] (odd)")->capture_default_str(),
        sub.add_option("--band-every", every, "mu_T band: every N-th sample of each phase (and its last)")
            ->capture_default_str()};
    if (needs)
      for (CLI::Option* x : o) x->needs(needs);
  }

  // The options, validated: a bad one throws Failure naming it.
  planner::BandOptions options() const {
    planner::BandOptions b;
    if (delta) {
      if (!(*delta >= 0.0) || !std::isfinite(*delta))
      {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%g", *delta);
        throw Failure(std::string("--band-delta: expected a finite length >= 0 (m), found ") + buf);
      }
      b.delta = *delta;
    }
    b.friction_fraction = friction;
    b.grid = grid;
    b.every = every;
    try {
      planner::validate_band_options(b);
    } catch (const std::invalid_argument& e) {
      throw Failure("--band-" + std::string(e.what()));  // the message starts with the option's name
    }
    return b;
  }
};

}  // namespace regrasp::cli
