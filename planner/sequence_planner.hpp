// The finger-switching search (paper section IV-B, Fig. 7): which finger releases and which
// regrasps at each switch angle, and the initial grasp, with every contact placed by the contact
// optimiser (planner/sequence_space.hpp describes the state space and the objective).
//
// Planner: ompl::geometric::RRTstar on SequenceStateSpace, with linear nearest neighbours.
// Why RRT*:
//   * it grows a tree from the start state, so every solution is a forward sequence of regrasps;
//     roadmap planners (PRM, PRM*, LazyPRM*) join states with undirected edges, and a regrasp
//     cannot be undone (a path could go back a phase);
//   * a motion is produced by steering (StateSpace::interpolate) from the nearest tree state, so
//     each contact is placed by the optimiser given the contacts that are actually kept — the
//     contact points cannot be sampled independently because kept contacts must match exactly;
//   * choose-parent and rewiring use the objective's combineCosts (a sum for "paper", a max for
//     "min_mu"): when the same grasp is reached through different histories (placements depend
//     only on the phase, the kept contacts and the regrasping finger), the best history is kept
//     and its cost propagates to the subtree;
//   * it is anytime and, run for a fixed iteration count with a fixed seed, repeatable.
// Sampling is uniform over (phase, assignment, contact points, hint); with the Voronoi bias of
// "extend the nearest state", every grasp of the finite sequence tree keeps a non-zero chance of
// being extended by every regrasp, so for enough iterations the search reaches the optimum of
// exhaustive enumeration (enumerate_sequences below, the reference used by tests and benchmarks).
//
// OMPL 1.5 pitfalls handled here: OMPL's seed is process-wide and taken by each RNG when it is
// constructed, so seed_ompl() re-seeds before every search (plan_task does); only
// PlannerStatus::EXACT_SOLUTION counts as success; termination is an
// iteration count (ompl::base::IterationTerminationCondition) or'ed with the wall-clock cap
// (time_limit, from the start of the call: it covers the continuation analysis too, whose
// placements after the deadline fail uncached, SequenceModel::set_deadline); a run stopped by
// the cap fails with status TimeLimit instead of returning the best sequence so far, so the
// result never depends on the machine's load; OMPL's console output is silenced.
#pragma once

#include "planner/task.hpp"
#include "planner/sequence_space.hpp"

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace regrasp::planner {

// Seeds OMPL's process-wide generator of seeds (0 counts as 1): every OMPL RNG constructed
// afterwards draws its seed from it, so a computation whose planners, samplers and state spaces
// are constructed after the call depends only on `seed`, not on what ran before in the process.
// plan_task calls it with the task's planner.seed. Not for concurrent planning: two threads
// re-seeding one generator interleave. Returns true (kept for callers that checked it).
bool seed_ompl(unsigned seed);
// Silences OMPL's console output (warnings and information).
void silence_ompl();

// Infeasible: the lattice has no sequence (proved by the exhaustive continuation analysis).
// BudgetExhausted: the work budget (placements) ran out first; TimeLimit: the wall-clock cap
// stopped the search before its iterations, so the result would depend on the machine's load:
// neither returns a sequence.
enum class SequenceStatus { Solved, Infeasible, BudgetExhausted, TimeLimit, InvalidTask };

struct SequenceResult {
  SequenceStatus status = SequenceStatus::InvalidTask;
  std::string message;            // one line when not Solved
  std::vector<GraspNode> grasps;  // one per phase, in order
  std::vector<double> mu_start;   // mu_T at each phase's start (under its T)
  std::vector<double> mu_min;     // min mu_T over each phase's samples
  double cost = 0.0;              // the objective's cost (lower is better)
  double score = 0.0;             // paper: sum of mu_T at the initial grasp and each regrasp;
                                  // min_mu: the minimum mu_T over the motion
  // Statistics.
  unsigned iterations = 0;
  unsigned tree_states = 0;
  int placements = 0;             // contact optimiser calls (distinct placements)
  int checks = 0;                 // check_grasp calls
  bool time_capped = false;       // stopped by time_limit before the iteration count (then
                                  // status TimeLimit: a capped search never returns a sequence)
  double seconds = 0.0;
  double analysis_seconds = 0.0;  // of which the continuation analysis
  bool ok() const { return status == SequenceStatus::Solved; }
};

struct SearchSettings {
  unsigned iterations = 0;   // 0: default_iterations(task), or 20 per grasp on a complete
                             // sequence when informed
  double time_limit = 60.0;  // s, wall-clock safeguard (reaching it is an error: TimeLimit)
  // When set, the safeguard's end instead of now + time_limit (a caller whose limit covers
  // several searches, as plan_task's covers the whole call); the error still names time_limit.
  std::optional<std::chrono::steady_clock::time_point> deadline;
  // Run the model's continuation analysis first (SequenceModel::analyse) and sample only grasps
  // that lie on complete sequences. Needs a placer that takes cells (place_at_cell_centres).
  bool informed = false;
};

// Iterations that let RRT* reach the enumeration optimum on small tasks: proportional to the
// size of the sequence tree up to the baton's (3 fingers, 4 phases: 45 grasps), capped for
// large tasks.
unsigned default_iterations(const Task& task);

// The one-line error of a run that planner.time_limit (`time_limit` s) stopped in `stopped`
// ("the search after ...").
std::string time_limit_message(double time_limit, const std::string& stopped);

// The search. `model` carries the task, the options and the placement caches.
[[nodiscard]] SequenceResult plan_sequence(const std::shared_ptr<SequenceModel>& model,
                                           const SearchSettings& settings);

// Exhaustive enumeration of every sequence with the same model (placer and caches): the
// reference optimum. `max_leaves` bounds the work (0: no bound); exceeding it sets
// status InvalidTask with a message.
[[nodiscard]] SequenceResult enumerate_sequences(const std::shared_ptr<SequenceModel>& model,
                                                 long max_leaves = 0);

// A given sequence: initial fingers, then at each switch (release, regrasp). Contacts are placed
// by the same model. Infeasible when any placement fails.
struct FixedSequence {
  std::vector<int> initial;
  std::vector<std::pair<int, int>> swaps;  // (release, regrasp) per switch
};
[[nodiscard]] SequenceResult evaluate_sequence(const std::shared_ptr<SequenceModel>& model,
                                               const FixedSequence& sequence);

// Contact placement within the cells of a lattice sequence (the search's result): in sequence
// order, `refine` (a model with the same task and options and the contact optimiser as placer)
// places the new contacts of each phase — the initial pair jointly, then each regrasping finger —
// within their cells: mu_T at the phase's first pose under its T is maximised subject to
// feasibility at the phase's samples, with the contacts kept from before as already placed. A
// placed contact replaces its cell centre only when the whole sequence stays valid (every grasp
// across its phase, every switch clear) and its cost does not increase; so the result is
// never worse than the lattice sequence, and it is valid. Grasps are re-validated with
// `lattice`'s checks.
struct PolishStats {
  int attempted = 0;  // optimiser calls
  int accepted = 0;   // contacts moved from their cell centre
};
[[nodiscard]] SequenceResult polish_sequence(const std::shared_ptr<SequenceModel>& lattice,
                                             const std::shared_ptr<SequenceModel>& refine,
                                             const SequenceResult& sequence, PolishStats* stats = nullptr);

// The number of sequences (leaves of the sequence tree) of a task, as a double (it overflows
// integers for large tasks).
double sequence_count(const Task& task);

}  // namespace regrasp::planner
