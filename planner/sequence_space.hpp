// The finger-switching sequence as an OMPL problem (paper section IV-B, Fig. 7).
//
// A state is one grasp of the sequence: the phase p it holds through, the contact assignment
// (grasp_size fingers, ascending) and their body-fixed contact points r_k. A special root state
// (phase -1, no contacts) stands for "before the motion", so that the initial grasp is part of
// the search. A motion a -> b is one regrasp: phase(b) = phase(a) + 1, exactly one finger of a is
// released and one free finger takes hold, and the kept fingers keep their contact points
// (contacts are fixed on the object while a grasp lasts, MODEL.md). From the root, a motion is
// the initial grasp.
//
// Contact points are not sampled at random: steering (StateSpace::interpolate) turns a sampled
// state into a concrete regrasp of the tree state being extended — which finger releases and
// which regrasps is read from the sample — and places the new contact with the contact
// optimiser (planner/contact_optimizer.hpp): maximise mu_T at the switch pose under the new
// phase's T, subject to feasibility at samples across the whole new phase (`also_feasible_at`).
// A state is valid when its grasp passes check_grasp (reachable, joint limits, holding within
// the cones with the object's acceleration, force closure, collision-free) at every one of those
// samples. Because the placement depends only on (phase, kept contacts, regrasping finger), the
// same grasp is reached from different histories, and the planner's choose-parent/rewire steps
// keep the best history for it.
//
// Objective (ompl::base::OptimizationObjective, costs minimised, every edge cost in [0, 1]):
//   "paper"   edge cost 1 - mu_T(b) at the start of b's phase under that phase's T (the measure
//             the paper maximises at each regrasp, and at the initial grasp); costs add, so the
//             search maximises the sum of mu_T over the initial grasp and every regrasp.
//   "min_mu"  edge cost 1 - min of mu_T over b's phase samples; costs combine by max, so the
//             search maximises the minimum of mu_T over the whole motion.
// Costs are >= 0 and 0 would need mu_T = 1 throughout, so no cost threshold is ever met:
// termination is by iteration count (repeatable) with a wall-clock cap.
//
// The OMPL classes (state space, sampler, validity checker, motion validator, objective, goal)
// are declared in planner/sequence_space_ompl.hpp, which needs OMPL's include path; this header
// (the model they share) does not, so that front ends and tests need only regrasp::planner.
#pragma once

#include "planner/task.hpp"
#include "core/constants.hpp"
#include "core/model.hpp"
#include "planner/byte_map.hpp"
#include "planner/contact_optimizer.hpp"
#include "planner/grasp_check.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <functional>
#include <map>
#include <set>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace regrasp {
class PlanarShape;  // core/shape.hpp
}  // namespace regrasp

namespace regrasp::planner {

// The contact placer: optimize_contacts by default; tests may pass another one so that search
// and enumeration can be compared with the same placer.
using PlaceContacts = std::function<OptimizeResult(const OptimizeRequest&)>;

// The task's objective (planner/task.hpp Objective).
using SequenceObjectiveKind = Objective;

class WorkerPool;  // planner/worker_pool_internal.hpp

// At most this many threads compute a batch of placements (SequenceOptions::threads).
inline constexpr int kMaxPlacementThreads = 8;

// The rejection cause of a regrasp whose finger cannot reach its new contact in time, or whose
// transit ends are out of reach (transit_in_time), as rejection_summary lists it; plan_task's
// "might widen it" looks for it.
inline constexpr const char* kRejectTransitTooShort = "transit too short";

struct SequenceOptions {
  SequenceObjectiveKind objective = SequenceObjectiveKind::Paper;
  // Spacing of the feasibility samples across a phase (rad): 5 deg resolves the baton's 30 to
  // 65 deg phases with 7 to 14 samples, each a full check_grasp.
  double check_step = 5.0 * kPi / 180.0;
  FeasibilityOptions feasibility;
  bool dynamic_holding = true;  // holding checked with the object's acceleration at each sample
  // Cone margin (N) the placement asks of the static holding force, so that the contact stays
  // inside the cones when the object accelerates (the validity check asks for margin >= 0 with
  // the acceleration): 2 N is 4 % of the baton's weight, above the largest dynamic load of the
  // baton task (I phi'' <= 1 * 2.0 N m at duration 3 s over lever arms of ~0.5 m).
  double placement_holding_margin = 2.0;
  // On the lattice, the cell placer skips the links' clearance of a grasp whose every contact and
  // pair of contacts the prefilter has passed (SequenceModel::clearance_known); off, it checks it
  // again, with the same answers (tests/planner/test_generality.cpp).
  bool skip_known_clearance = true;
  // Within a cell mu_T can vary sharply (the singular values cross): with its default 9 samples
  // of a cell the optimiser ended 30 % below a 400-point grid of the same cell on the small test
  // task; from the best of 16 it matches the grid (tests/planner/test_sequence_search.cpp).
  int optimizer_starts = 1;     // OptimizeRequest::starts
  int optimizer_samples = 16;   // OptimizeRequest::samples_per_variable (per free contact)
  // Each face is split into this many equal parts, each a separate placement candidate: the
  // paper's best contact at a switch can leave no feasible contact for the next phase, so the
  // search must be able to pick a contact that is optimal only within part of a face.
  int face_windows = 3;
  // A regrasp must raise the measure: mu_T of the new grasp at the switch (under the new phase's
  // T) above that of the grasp it replaces (under the old phase's T), the paper's reason for
  // regrasping (Fig. 8(b): mu_T jumps up at every switch).
  bool require_improvement = false;
  // Work budgets (repeatable, unlike wall-clock time): placements the model may make, and the
  // grasps per phase the analysis lists for the sampler.
  int max_placements = 400000;
  int max_listed = 4000;
  // Grid spacing (rad) of a movable switch's candidate angles, at most max_switch_choices of them.
  double switch_step = 5.0 * kPi / 180.0;
  int max_switch_choices = 7;
  // The lattice's placements are made ahead on `threads` threads (0: the machine's cores;
  // SequenceModel::place_successors_ahead) unless place_ahead is false. Neither changes the
  // result, its statistics or its budget.
  bool place_ahead = true;
  int threads = 0;
  // The continuation analysis does not place a grasp that has no successor candidate (its kept
  // contacts or every new cell fail the lattice prefilter in the next phase): continuable() would
  // find nothing to try from it. It changes no answer of the analysis, only the placements made
  // (plan_task turns it on for grasp size 3 and more, planner/plan_task.cpp says why).
  bool look_ahead = true;
};

// One grasp (the content of a state).
struct GraspNode {
  int phase = -1;  // -1: root (before the motion); -2: no state (failed steering)
  int count = 0;
  std::array<int, kMaxContacts> finger{};  // ascending
  std::array<Vec3, kMaxContacts> point{};  // body-fixed contact points
  // Cell of each contact (candidate index: part cell % face_windows of face cell / face_windows),
  // -1 when placed anywhere. Not part of the grasp's identity (same_as ignores it).
  std::array<int, kMaxContacts> cell{};
  // Switch angles that bound the phase: choice indices into SequenceModel::switch_angles() of the
  // switch that starts it (sw_in) and of the one that ends it (sw_out); 0 for a fixed switch.
  int sw_in = 0;
  int sw_out = 0;
  // The finger released at the switch into this grasp (-1 for an initial grasp) and the contact
  // it left: its transit must reach its next contact in time when it regrasps at the switch out
  // of this grasp (SequenceModel::regrasp_in_time). Part of the search state (same_as and
  // SequenceModel::state_key() compare it), not of the grasp (the caches of placements and
  // checks ignore it). None (-1) where it cannot matter (SequenceModel::remember_release): kept
  // only when the finger's time depends on it, or when a forbidden transit class of kind 'C'
  // for that finger and switch names it.
  int released = -1;
  Vec3 released_point = Vec3::Zero();
  std::vector<Contact> contacts() const;
  bool same_as(const GraspNode& o) const;
  bool holds(int f) const;
  void sort();  // contacts in ascending finger order
};

// The feasibility samples of one phase between given switch angles: poses, accelerations and
// the indices of the two switch poses. The samples extend beyond the switches by the handover
// windows (planner/handover.hpp): the grasp holds alone through them.
struct PhaseSamples {
  std::vector<Pose> poses;
  std::vector<Eigen::Vector3d> accels;
  int i_start = 0;  // the pose at the phase's own start (the switch into it)
  int i_end = 0;    // the pose at its end (the switch out of it)
  double from = 0.0, to = 0.0;  // the switch angles (unsigned, rad)
  double lead = 0.0, tail = 0.0;  // the angles of the first and the last sample (unsigned, rad)
  // Keys of the phase's content (SequenceModel::share): the bits of lead, from, to and tail, and
  // the phase's T followed by them.
  std::string angles_key, phase_key;
};

// Placements shared by sequence models of one scene, motion and options whose phases differ
// (SequenceModel::share; defined in sequence_space_internal.hpp).
struct SharedPlacements;
namespace sequence_internal {
class KeyBytes;  // a cache key under construction (sequence_space_internal.hpp)
}
std::shared_ptr<SharedPlacements> make_shared_placements();

// Everything known about the task that the OMPL pieces share: phases, switch angles, sample
// poses, the placer and the caches of placements and checks (each placement and each grasp is
// computed once).
//
// Candidates. A successor of a grasp of phase p is one release, one regrasping finger and one
// candidate c of phase p + 1: its cell is c % cell_count() and its exit switch choice (the angle
// at which phase p + 1 ends, for a movable switch) c / cell_count(). An initial candidate encodes
// one cell per finger (base cell_count(), the lowest finger the lowest digit) and then the exit
// choice of phase 0. On the lattice (place_at_cell_centres) candidates are prefiltered exactly:
// a cell whose centre the finger cannot reach, within its joint limits and clear of the object,
// at every sample of the phase, or a pair of cells whose fingers collide, is never placed, and
// neither is any successor whose kept contacts fail the same tests in the new phase; every grasp
// it would give fails check_grasp for the same reason (see successor_candidates()).
//
// Work budget: at most options.max_placements placements computed (each a full check across a
// phase; one taken from a shared store, share(), is not counted); beyond it every placement
// that would have to be computed fails and budget_exhausted() says so, so that a task too large
// for the budget is reported as such, never as infeasible.
class SequenceModel {
 public:
  SequenceModel(const Task& task, SequenceOptions options, PlaceContacts place);
  SequenceModel(const SequenceModel&) = delete;
  SequenceModel& operator=(const SequenceModel&) = delete;
  SequenceModel(SequenceModel&&) = delete;
  SequenceModel& operator=(SequenceModel&&) = delete;
  ~SequenceModel();

  const Task& task() const { return task_; }
  const SequenceOptions& options() const { return options_; }
  int phase_count() const { return static_cast<int>(task_.phases.size()); }
  int finger_count() const { return static_cast<int>(task_.scene.fingers.size()); }
  int grasp_size() const { return task_.grasp_size; }

  // Switch s (1 .. phase_count() - 1) may be taken at these angles (unsigned, rad): one for a
  // fixed switch, an even grid over [from_lo, from_hi] for a movable one. s = 0 is the start
  // (angle 0), s = phase_count() the end (|rotate|).
  const std::vector<double>& switch_angles(int s) const { return switch_angles_[static_cast<std::size_t>(s)]; }
  int switch_choices(int s) const { return static_cast<int>(switch_angles(s).size()); }
  // Handover half-width (s) at switch s (0 at the start and the end).
  double handover_half_width(int s) const { return half_[static_cast<std::size_t>(s)]; }

  // Angle interval of a node's phase (unsigned, from the start) and its samples.
  double node_from(const GraspNode& n) const { return switch_angles(n.phase)[static_cast<std::size_t>(n.sw_in)]; }
  double node_to(const GraspNode& n) const { return switch_angles(n.phase + 1)[static_cast<std::size_t>(n.sw_out)]; }
  const PhaseSamples& samples(int phase, int sw_in, int sw_out);
  const PhaseSamples& samples(const GraspNode& n) { return samples(n.phase, n.sw_in, n.sw_out); }
  // Fixed switches only (tests): phase p's interval and samples.
  double phase_from(int p) const { return switch_angles(p).front(); }
  double phase_to(int p) const { return switch_angles(p + 1).front(); }
  const std::vector<Pose>& phase_poses(int p) { return samples(p, 0, 0).poses; }

  int cell_count() const { return face_count_ * options_.face_windows; }
  // Successor candidates of phase `phase` (cells times exit choices) and initial candidates.
  int candidate_count(int phase) const { return cell_count() * exit_choices(phase); }
  int initial_candidate_count() const;
  // The candidates worth placing (every candidate off the lattice; the prefiltered ones on it),
  // ascending. The successors' list is the model's own (cached), valid while the model lives.
  std::vector<int> initial_candidates(const std::vector<int>& fingers);
  const std::vector<int>& successor_candidates(const GraspNode& from, int release, int regrasp);

  // The grasp reached from `from` by releasing `release` and regrasping `regrasp` at successor
  // candidate `candidate` (>= 0; -1: the optimiser places the contact anywhere, exit choice 0).
  // False when the placer finds no feasible contact, the result is not valid across the phase,
  // the switch does not clear, the regrasp is forbidden or (require_improvement) lowers mu_T.
  bool successor(const GraspNode& from, int release, int regrasp, GraspNode& out, int candidate = -1);
  // The initial grasp of `fingers` at initial candidate `candidate` (-1: anywhere, exit choice 0).
  bool initial(const std::vector<int>& fingers, GraspNode& out, int candidate = -1);
  // The initial candidate that places a grasp's fingers in its cells (-1 when a cell is unknown).
  int initial_candidate_of(const GraspNode& node) const;
  // The successor candidate of b's new finger (cell and exit choice), -1 when unknown.
  int successor_candidate_of(const GraspNode& b, int regrasp) const;

  // Continuation analysis (lattice search): whether `node` starts a complete sequence, i.e.
  // a chain of valid regrasps (any release, any free finger, any candidate) reaches the last
  // phase. Memoised depth-first search over successor(); forbid() invalidates it.
  bool continuable(const GraspNode& node);
  // Runs the analysis from every initial grasp (every finger subset, or the task's
  // initial_fingers, times every candidate) and lists, per phase, the grasps reached from the
  // start that continue to the end (at most options.max_listed per phase, in deterministic
  // order): the search's sampler draws from them.
  void analyse();
  bool analysed() const { return analysed_; }
  const std::vector<GraspNode>& continuable_nodes(int phase) const { return continuable_[static_cast<std::size_t>(phase)]; }
  // The initial finger sets the task allows (its initial_fingers, or every grasp_size subset).
  std::vector<std::vector<int>> initial_finger_sets() const;

  struct NodeInfo {
    bool valid = false;
    double mu_start = 0.0;  // mu_T at the phase's first pose under its T
    double mu_min = 0.0;    // min mu_T over the phase samples
    double mu_end = 0.0;    // mu_T at the phase's last pose (the next switch) under its T
    std::string why;        // first failure, when not valid
  };
  const NodeInfo& info(const GraspNode& node);

  // Structural part of a motion: consecutive phases, one swap, kept contacts identical, the
  // switch angle shared.
  bool is_transition(const GraspNode& a, const GraspNode& b) const;
  // Through the handover window both the releasing and the regrasping finger touch the object:
  // at its start, its switch and its end every finger of a and of b in contact must clear the
  // object and each other, and at the switch the fingers of b must clear the released finger by
  // feasibility.obstacle_clearance.
  bool switch_clear(const GraspNode& a, const GraspNode& b);
  // Whether b is what the model places from a (the motion validator's test).
  bool reaches(const GraspNode& a, const GraspNode& b);
  // require_improvement: mu_T after the regrasp a -> b exceeds mu_T before it (true otherwise).
  bool improves(const GraspNode& a, const GraspNode& b);
  // A finger that regrasps at the switch after its release (b's new finger is a.released) has
  // the time between the two handover windows for its transit: false when it cannot get from
  // its released contact to the new one at the transit's joint speed (transit_in_time,
  // planner/transit.hpp), whatever the collisions. True otherwise.
  bool regrasp_in_time(const GraspNode& a, const GraspNode& b);
  // Removes the regrasp a -> b from the search (lazy validation: a later stage, the transit
  // planner, found it unusable).
  void forbid(const GraspNode& a, const GraspNode& b);
  bool forbidden(const GraspNode& a, const GraspNode& b) const;
  // Generalised repair (a heuristic, never a proof; plan_task uses it). A failed transit rules out
  // its own regrasp (forbid above), but the search then offers the same regrasp a few centimetres
  // away, where the transit fails for the same reason: planar fingers cannot pass through each
  // other, so a finger boxed in by the holding fingers' links fails on every point of a face.
  // A transit class names the part of a transit that one regrasp a -> b determines, with contact
  // points coarsened to their region (the face; on a one-face shape, the window of the
  // perimeter): the finger, the switch, the regions of its ends and the holding fingers with
  // their regions. Kinds, with the regrasp's incoming finger r_in and outgoing r_out:
  //   'I' r_in comes from the start, or from a contact left before a's phase (holders: a's);
  //   'C' r_in was released at the switch into a (a.released; holders: a's), from its region;
  //   'O' r_out leaves its contact (holders: b's) and stays free to the end or for more than
  //       one phase;
  //   'R' the retreat of r_out is blocked (holders: b's);
  //   'A' the approach of r_in is blocked (holders: a's).
  // The search applies 'O' to every release of that class, wherever the finger goes next.
  // forbid_class() removes every regrasp of that class from the search.
  struct TransitClass {
    char kind = 'S';
    std::string key;
  };
  std::vector<TransitClass> transit_classes(const GraspNode& a, const GraspNode& b) const;
  // The class of `kind` for a regrasp a -> b whose contact-to-contact finger left `released`
  // (kind 'C' only; the other kinds read their ends from a and b). Empty when a -> b has none.
  std::string transit_class(char kind, const GraspNode& a, const GraspNode& b, const Vec3* released = nullptr) const;
  void forbid_class(const std::string& key);
  int forbidden_class_count() const { return static_cast<int>(forbidden_classes_.size()); }
  bool class_forbidden(const GraspNode& a, const GraspNode& b) const;
  // Edge cost of entering b (see the objective above); infinity when b is invalid.
  double edge_cost(const GraspNode& b);
  double combine(double a, double b) const;

  // Placements shared with the other models of `store` (lattice models only): plan_task's
  // attempts on one lattice, whose tasks differ only in the regrasps inserted inside phases (so
  // that most of their phases are the same) and in the elbows of "auto" fingers (a placement
  // reads only its own fingers' elbows, and its key names them). A shared placement is keyed by
  // its phase's content (the phase's T and the angles of its samples: what the placer and the
  // checks across the phase read) instead of the phase's index, and so is the prefilter's verdict
  // on a cell or a pair of cells (the angles only) and switch_clear's (its poses). One found there
  // enters this model's caches and rejections as if computed here (the search and its result are
  // those without sharing), but not placements(), checks() or the placement budget, since
  // nothing was computed again; shared_hits() counts the placements taken over. Throws
  // std::logic_error when the store was made for another scene (elbows aside), motion, lattice or
  // feasibility options, or the model is not a lattice model.
  void share(std::shared_ptr<SharedPlacements> store);
  int shared_hits() const { return shared_hits_; }

  // Statistics.
  int placements() const { return placements_; }
  int checks() const { return checks_; }
  bool budget_exhausted() const { return budget_exhausted_; }
  // A wall-clock safeguard over the placements (plan_sequence sets it for its call, then clears
  // it): a placement asked for after the deadline fails uncached, like one past the placement
  // budget, and time_capped() turns true, so that the caller reports the limit (an error) and
  // never a result the clock cut short.
  void set_deadline(std::optional<std::chrono::steady_clock::time_point> deadline) {
    deadline_ = deadline;
    time_capped_ = false;
  }
  bool time_capped() const { return time_capped_; }
  const std::string& last_failure() const { return last_failure_; }
  // Why candidates of `phase` were rejected, most common cause first ("812 not force closure,
  // 230 grasp not stiff enough under the joint servos, ..."; at most `causes` of them); empty
  // when none was.
  std::string rejection_summary(int phase, int causes = 8) const;
  // The deepest phase reached by a successful initial() or successor() (every check passed).
  int deepest_phase() const { return deepest_; }

 private:
  int exit_choices(int phase) const { return phase + 1 < phase_count() ? switch_choices(phase + 1) : 1; }
  int max_choices() const {
    int m = 1;
    for (const auto& a : switch_angles_) m = std::max(m, static_cast<int>(a.size()));
    return m;
  }
  // The cache keys (planner/byte_map.hpp), written into `key`.
  void node_key(const GraspNode& n, sequence_internal::KeyBytes& key) const;   // the grasp
  void state_key(const GraspNode& n, sequence_internal::KeyBytes& key) const;  // and its released contact
  void pair_key(const GraspNode& a, const GraspNode& b, sequence_internal::KeyBytes& key) const;  // a regrasp a -> b
  // The content of a phase that a placement depends on (share()): its T and its samples' angles
  // (samples_signature, all that the prefilter's cell_ok and pair_ok read); PhaseSamples keys.
  const std::string& phase_signature(int phase, int sw_in, int sw_out);
  const std::string& samples_signature(int phase, int sw_in, int sw_out);
  int elbow_of(int finger) const { return task_.scene.fingers[static_cast<std::size_t>(finger)].elbow; }
  std::string shared_context() const;  // what the models sharing a store must have in common
  // transit_in_time for `finger`, released from `left` at the window into `phase` (its switch
  // choices sw_in, sw_out) and regrasping at `next` at the window out of it.
  bool in_time(int finger, const Vec3& left, int phase, int sw_in, int sw_out, const Vec3& next);
  // Sets b.released (and its point) to `release`, or to none where it cannot matter.
  void remember_release(GraspNode& b, int release, const Vec3& point);
  bool place(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
             const std::vector<int>& fixed_cells, const std::vector<int>& free,
             const std::vector<int>& free_cells, GraspNode& out, const std::vector<Contact>& releasing);
  // place() in three parts, so that a batch of placements can be computed on several threads:
  // prepare (the cache, the budget and the clock, the prefilter; serial), compute (the placer's
  // request, the placer and the new grasp's checks across its phase; reads the model only, so
  // several run at once) and commit (statistics, rejections, caches; serial, when place() asks).
  struct Placement {
    std::string key;
    std::string shared_key;  // the key in shared_ (phase_signature() for the phase), when sharing
    int phase = 0, sw_in = 0, sw_out = 0;
    std::vector<Contact> fixed;
    std::vector<int> fixed_cells, free, free_cells;
    const PhaseSamples* samples = nullptr;
    std::vector<Contact> releasing;
    bool clearance_known = false;  // clearance_known(): the placer need not check clearance
    OptimizeRequest request;
    OptimizeResult result;
    GraspNode node;                 // when the placer succeeded
    std::optional<NodeInfo> info;   // node's, computed ahead (unless it was known)
    int checks = 0;
  };
  // True when the placement is settled without computing (`ok` and `out` set): cached,
  // prefiltered, or refused by the budget or the clock. `ahead`: for place_ahead(), which leaves
  // a refusal (and its flag) to place() itself.
  bool prepare_placement(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
                         const std::vector<int>& fixed_cells, const std::vector<int>& free,
                         const std::vector<int>& free_cells, const std::vector<Contact>& releasing, Placement& p,
                         GraspNode& out, bool& ok, bool ahead);
  void build_request(Placement& p) const;  // the placer's request (prepared p)
  // True when every contact of the placement is at a cell centre whose prefilter verdicts, alone
  // and in pairs, are known and positive for this phase's samples (the free cells' were just
  // asked; the kept ones' are looked up): the grasp's links then clear the object and each other
  // at every sample, and the placer skips that check (SequenceOptions::skip_known_clearance).
  bool clearance_known(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
                       const std::vector<int>& fixed_cells, const std::vector<int>& free_cells) const;
  // pair_ok()'s cache key: the two fingers (with their cells) in ascending finger order.
  static std::array<int, 7> prefilter_pair_key(int phase, int sw_in, int sw_out, int fa, int ca, int fb, int cb) {
    return fa <= fb ? std::array<int, 7>{phase, sw_in, sw_out, fa, ca, fb, cb}
                    : std::array<int, 7>{phase, sw_in, sw_out, fb, cb, fa, ca};
  }
  // `checker` (the calling thread's): also the new grasp's checks; null: left to info().
  void compute_placement(Placement& p, GraspChecker* checker = nullptr) const;
  bool commit_placement(Placement& p, GraspNode& out);
  // `placed`: node is what the cell placer (place_at_cell_centres) returned for a request over
  // ps's poses, so its force closure was checked there and its links' clearance either there or,
  // for every contact and pair, by the prefilter (clearance_known), with the same options; they
  // are not checked again. The verdict, the first failure and the mu_T values are those of the
  // full check (CellPlacer.PlacedGraspsHaveTheFullChecksInfo).
  NodeInfo evaluate_info(const GraspNode& node, const PhaseSamples& ps, GraspChecker& checker, int& checks,
                         bool placed = false) const;
  // info(), evaluated with evaluate_info's `placed` when not known yet.
  const NodeInfo& info(const GraspNode& node, bool placed);
  // The arguments of successor()'s placement; false when it has none.
  // (Refilled in place: successor() keeps one, successor_scratch_, so that the continuation
  // analysis's tens of millions of calls allocate nothing.)
  struct SuccessorPlacement {
    int phase = 0, sw_in = 0, choice = 0;
    std::vector<Contact> fixed, releasing;
    std::vector<int> fixed_cells, free, free_cells;  // free: the regrasping finger, at `cell`
    int cell = -1;
  };
  bool successor_placement(const GraspNode& from, int release, int regrasp, int candidate, SuccessorPlacement& a) const;
  // Makes, ahead and on options_.threads threads, the placements that every successor of `from`
  // needs (the continuation analysis asks for nearly all of them in the end). They are kept
  // apart (ahead_) and committed only when place() asks for them, so that the caches, the
  // statistics, the rejections and the budget are exactly those of placing one by one, whatever
  // the number of threads.
  void place_successors_ahead(const GraspNode& from);
  // Prepares one placement ahead and queues it in `batch` unless it is settled, kept already
  // or queued (`keys`); false when the budget leaves no room for more.
  bool queue_ahead(std::vector<Placement>& batch, std::unordered_set<std::string>& keys, int phase, int sw_in,
                   int sw_out, const std::vector<Contact>& fixed, const std::vector<int>& fixed_cells,
                   const std::vector<int>& free, const std::vector<int>& free_cells,
                   const std::vector<Contact>& releasing);
  // The same for initial grasps of `fingers` at these candidates (initial_candidates()).
  void place_initial_ahead(const std::vector<int>& fingers, const std::vector<int>& candidates);
  // Computes a prepared batch on the threads, then commits it in order.
  void run_ahead(std::vector<Placement>& batch);
  void stop_ahead_threads();
  // The arguments of initial()'s placement; false when the candidate has none.
  bool initial_placement(const std::vector<int>& fingers, int candidate, std::vector<int>& f, std::vector<int>& cells,
                         int& choice) const;
  Vec3 cell_point(int cell) const { return cell_points_.at(static_cast<std::size_t>(cell)); }
  void build_cell_points();  // cell_points_, once the faces are known
  int region_of(const Vec3& p) const;  // the face of a body point; on a one-face shape its window
  bool cell_ok(int phase, int sw_in, int sw_out, int finger, int cell);
  bool pair_ok(int phase, int sw_in, int sw_out, int fa, int ca, int fb, int cb);
  // The contacts of `from` other than `release`, alone and in pairs, through `phase` entered
  // from from.sw_out and left at `choice` (cell_ok, pair_ok).
  bool kept_ok(const GraspNode& from, int release, int phase, int choice);
  // Whether grasp b (its phase, sw_out, fingers and cells are read) has a successor candidate
  // at all; false only when continuable() would find none for it to try
  // (SequenceOptions::look_ahead). The same for the successor of `from` at `candidate`, and for
  // an initial grasp.
  bool may_continue(GraspNode b);
  bool successor_may_continue(const GraspNode& from, int release, int regrasp, int candidate);
  bool initial_may_continue(const std::vector<int>& fingers, int candidate);
  void reject(int phase, const std::string& cause, const std::string& detail);

  Task task_;
  SequenceOptions options_;
  PlaceContacts place_;
  bool lattice_ = false;  // the placer is place_at_cell_centres: candidates can be prefiltered
  std::vector<std::vector<double>> switch_angles_;
  std::vector<double> half_;
  std::map<std::array<int, 3>, PhaseSamples> samples_;
  detail::ByteMap<std::pair<bool, GraspNode>> placement_cache_;
  detail::ByteMap<NodeInfo> info_cache_;
  // The validity checks' workspace, built at the first check; it refers to task_.scene, hence the
  // model is neither copied nor moved.
  std::unique_ptr<GraspChecker> checker_;
  // The threads of the placements made ahead (started at the first batch) and one checker per
  // thread.
  std::unique_ptr<WorkerPool> pool_;
  std::vector<std::unique_ptr<GraspChecker>> ahead_checkers_;
  // Placements made ahead that place() has not asked for yet (by key): committed (counted,
  // cached, their rejections recorded) only when it does, so that the search, its statistics and
  // its budget are exactly those of placing one by one. Dropped after each analysis.
  std::unordered_map<std::string, Placement> ahead_;
  // The checks of the grasps placed ahead (by node key) and their count, for info() when a
  // placement that reaches the same grasp is committed; not read by info() itself.
  std::unordered_map<std::string, std::pair<NodeInfo, int>> ahead_info_;
  bool analysing_ = false;  // inside analyse(), the only place placements are made ahead
  // The successors' placements queued ahead in this analysis: place_successors_ahead's key of
  // the phase, entry, regrasping finger and kept contacts.
  detail::ByteMap<bool> ahead_asked_;
  detail::ByteMap<bool> switch_cache_;
  // switch_clear()'s parts at one pose (by its bits): a contacting finger's IK and the clearance
  // of its links from the object (contact_at_pose), and two such fingers' links from each other
  // (link_clearance, in the order given); the clearance of several fingers is the smallest.
  struct ContactAtPose {
    bool reachable = false;
    FingerState state;
    double object_clearance = 0.0;
  };
  const ContactAtPose& contact_at_pose(const Pose& pose, const Contact& c);
  double link_clearance(const Pose& pose, const Contact& a, const ContactAtPose& sa, const Contact& b,
                        const ContactAtPose& sb);
  detail::ByteMap<ContactAtPose> contact_pose_cache_;
  detail::ByteMap<double> link_pair_cache_;
  detail::ByteMap<bool> in_time_cache_;
  detail::ByteMap<bool> release_binds_cache_;
  std::map<std::array<int, 5>, bool> cell_cache_;
  std::map<std::array<int, 7>, bool> pair_cache_;
  detail::ByteMap<std::vector<int>> candidates_cache_;  // successor_candidates()
  detail::ByteMap<bool> continue_cache_;                // may_continue()
  detail::ByteMap<bool> forbidden_;  // the regrasps forbid() removed (by pair_key)
  std::unordered_set<std::string> forbidden_classes_;
  // (switch, finger) of the forbidden classes of kind 'C': a finger released at the switch before
  // keeps its released contact in the state (remember_release), so that class_forbidden sees it.
  std::set<std::pair<int, int>> release_kept_;
  detail::ByteMap<bool> continuation_;
  std::vector<std::vector<GraspNode>> continuable_;
  bool analysed_ = false;
  int face_count_ = 1;
  std::vector<Vec3> cell_points_;  // the centre of each cell (body frame)
  SuccessorPlacement successor_scratch_;  // successor()'s (not reentrant: nothing it calls calls it)
  // The object's planar shape, built with them: region_of() and the clearance of the prefilter
  // and of switch_clear() (CollisionOptions::planar_shape).
  std::shared_ptr<const PlanarShape> shape_;
  std::vector<std::string> face_names_;
  int placements_ = 0;
  int checks_ = 0;
  std::shared_ptr<SharedPlacements> shared_;
  int shared_hits_ = 0;
  bool budget_exhausted_ = false;
  std::optional<std::chrono::steady_clock::time_point> deadline_;
  bool time_capped_ = false;
  int deepest_ = -1;
  std::string last_failure_;
  std::map<int, std::map<std::string, int>> rejections_;  // phase -> cause -> count
};

// The lattice placer: every free contact at the centre of its cell (the request's single face
// and window; InvalidRequest without one), feasible when check_grasp passes at `pose` (with the
// request's obstacles) and at every `also_feasible_at` pose (without them); mu_T at `pose`. No
// optimisation: the search runs on it (cheap and exhaustive over cells), and the contact
// optimiser then places each contact within its cell (polish_sequence, sequence_planner.hpp).
[[nodiscard]] OptimizeResult place_at_cell_centres(const OptimizeRequest& request);

}  // namespace regrasp::planner
