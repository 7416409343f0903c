// The continuation analysis of the sequence model (planner/sequence_space.hpp): the memoised
// depth-first search for grasps that start a complete sequence and the forward listing, per
// phase, of those reached from the start (the search's sampler draws from them); and the lazy
// repair: regrasps forbidden after a failed transit and the transit classes of the generalised
// repair (kinds I, C, O, R and A), whose contact points are coarsened to their region (the
// face; on a one-face shape, the window of the perimeter).
#include "planner/sequence_space.hpp"
#include "planner/sequence_space_internal.hpp"

#include "core/shape.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <iterator>
#include <stdexcept>

namespace regrasp::planner {

using sequence_internal::KeyBytes;
using sequence_internal::append_int;

void SequenceModel::forbid(const GraspNode& a, const GraspNode& b) {
  KeyBytes key;
  pair_key(a, b, key);
  forbidden_.try_emplace(key.view(), true);
  // Forbidding only removes regrasps: a grasp that no chain continued from still has none, so
  // only the positive answers of the analysis can change.
  continuation_.erase_values_if([](bool continues) { return continues; });
  analysed_ = false;
}

bool SequenceModel::forbidden(const GraspNode& a, const GraspNode& b) const {
  if (forbidden_.empty()) return false;
  KeyBytes key;
  pair_key(a, b, key);
  return forbidden_.contains(key.view());
}

int SequenceModel::region_of(const Vec3& p) const {
  if (!shape_) throw std::logic_error("SequenceModel::region_of: transit classes need a planar object");
  const PlanarShape& shape = *shape_;
  const double s = shape.project(p.head<2>());
  if (face_count_ > 1) return shape.face_index_at(s);
  const double u = s / shape.perimeter();
  return std::clamp(static_cast<int>(std::floor((u - std::floor(u)) * options_.face_windows)), 0,
                    options_.face_windows - 1);
}

std::string SequenceModel::transit_class(char kind, const GraspNode& a, const GraspNode& b, const Vec3* released) const {
  if (a.phase < 0 || b.phase != a.phase + 1) return {};
  int r_in = -1, r_out = -1;
  for (int i = 0; i < b.count; ++i)
    if (!a.holds(b.finger[i])) r_in = b.finger[i];
  for (int i = 0; i < a.count; ++i)
    if (!b.holds(a.finger[i])) r_out = a.finger[i];
  if (r_in < 0 || r_out < 0) return {};
  const auto point_of = [](const GraspNode& n, int f) {
    for (int i = 0; i < n.count; ++i)
      if (n.finger[i] == f) return n.point[i];
    return Vec3(Vec3::Zero());
  };
  std::string key(1, kind);
  const auto holders = [&](const GraspNode& n) {
    for (int i = 0; i < n.count; ++i) {
      append_int(key, n.finger[i]);
      append_int(key, region_of(n.point[i]));
    }
  };
  append_int(key, b.phase);
  append_int(key, b.sw_in);
  switch (kind) {
    case 'I':  // the finger came from the start, or from a contact left before a's phase
      if (a.released == r_in) return {};
      append_int(key, r_in);
      append_int(key, region_of(point_of(b, r_in)));
      holders(a);
      break;
    case 'C': {
      const Vec3* left = released ? released : (a.released == r_in ? &a.released_point : nullptr);
      if (!left) return {};
      append_int(key, a.sw_in);
      append_int(key, r_in);
      append_int(key, region_of(*left));
      append_int(key, region_of(point_of(b, r_in)));
      holders(a);
      break;
    }
    case 'O':
    case 'R':
      append_int(key, r_out);
      append_int(key, region_of(point_of(a, r_out)));
      holders(b);
      break;
    case 'A':
      append_int(key, r_in);
      append_int(key, region_of(point_of(b, r_in)));
      holders(a);
      break;
    default:
      return {};
  }
  return key;
}

std::vector<SequenceModel::TransitClass> SequenceModel::transit_classes(const GraspNode& a, const GraspNode& b) const {
  std::vector<TransitClass> out;
  for (const char kind : {'I', 'C', 'O', 'R', 'A'}) {
    std::string key = transit_class(kind, a, b);
    if (!key.empty()) out.push_back({kind, std::move(key)});
  }
  return out;
}

bool SequenceModel::class_forbidden(const GraspNode& a, const GraspNode& b) const {
  if (forbidden_classes_.empty()) return false;
  for (const TransitClass& c : transit_classes(a, b))
    if (forbidden_classes_.count(c.key) > 0) return true;
  return false;
}

void SequenceModel::forbid_class(const std::string& key) {
  if (key.empty() || !forbidden_classes_.insert(key).second) return;
  if (key[0] == 'C') {
    // transit_class's layout: the kind, then b.phase, b.sw_in, a.sw_in, r_in. Without the
    // released contact in a's state the search cannot tell the class (remember_release).
    const auto int_at = [&key](std::size_t i) {
      int v = 0;
      std::memcpy(&v, key.data() + 1 + i * sizeof(int), sizeof(int));
      return v;
    };
    release_kept_.emplace(int_at(0), int_at(3));
  }
  continuation_.erase_values_if([](bool continues) { return continues; });
  analysed_ = false;
}

bool SequenceModel::continuable(const GraspNode& node) {
  if (node.phase < 0 || node.phase >= phase_count() || !info(node).valid) return false;
  if (node.phase == phase_count() - 1) return true;
  KeyBytes key;
  state_key(node, key);
  if (const bool* known = continuation_.find(key.view())) return *known;
  place_successors_ahead(node);
  bool ok = false;
  for (int i = 0; i < node.count && !ok; ++i)
    for (int g = 0; g < finger_count() && !ok; ++g) {
      if (node.holds(g)) continue;
      for (int cand : successor_candidates(node, node.finger[i], g)) {
        GraspNode next;
        ok = successor_may_continue(node, node.finger[i], g, cand) && successor(node, node.finger[i], g, next, cand) &&
             continuable(next);
        if (ok) break;
      }
    }
  // A negative answer that the clock cut short is not cached: it is not known. One that the
  // budget cut short is: once the budget is spent no placement is computed any more (only those
  // already made, placed ahead or in the shared store are found), so asking again gives the same
  // answer, and without the entry every later path to this grasp would search its whole subtree
  // again. The analysis then reports the budget spent, never infeasibility.
  if (!ok && time_capped_) return false;
  return *continuation_.try_emplace(key.view(), ok).first;
}

std::vector<std::vector<int>> SequenceModel::initial_finger_sets() const {
  std::vector<std::vector<int>> sets;
  if (!task_.initial_fingers.empty()) {
    std::vector<int> f = task_.initial_fingers;
    std::sort(f.begin(), f.end());
    sets.push_back(f);
    return sets;
  }
  std::vector<int> pick(static_cast<std::size_t>(grasp_size()));
  std::function<void(int, int)> rec = [&](int start, int depth) {
    if (depth == grasp_size()) {
      sets.push_back(pick);
      return;
    }
    for (int f = start; f < finger_count(); ++f) {
      pick[static_cast<std::size_t>(depth)] = f;
      rec(f + 1, depth + 1);
    }
  };
  rec(0, 0);
  return sets;
}

void SequenceModel::analyse() {
  // Placements are made ahead during the analysis only, and its threads stop with it: a model
  // kept after planning (a result's) holds none.
  struct Ahead {
    SequenceModel& m;
    explicit Ahead(SequenceModel& model) : m(model) { m.analysing_ = true; }
    ~Ahead() {
      m.analysing_ = false;
      m.stop_ahead_threads();
    }
  } ahead{*this};
  continuable_.assign(static_cast<std::size_t>(phase_count()), {});
  // The states listed so far.
  detail::ByteMap<bool> seen;
  const auto first_time = [&](const GraspNode& n) {
    KeyBytes key;
    state_key(n, key);
    return seen.try_emplace(key.view(), true).second;
  };
  std::vector<GraspNode> frontier;
  // Only the first max_listed grasps of a phase are listed, in this order, so the listing stops
  // once it has them: the ones after them would be dropped (the search asks for any other grasp
  // itself, and gets the same answer, since every answer is memoised and none depends on when
  // it was asked).
  const std::size_t listed = static_cast<std::size_t>(std::max(0, options_.max_listed));
  for (const auto& fingers : initial_finger_sets()) {
    if (frontier.size() >= listed) break;
    const std::vector<int> candidates = initial_candidates(fingers);
    // Placed ahead in chunks, each chunk's continuations searched before the next is placed.
    constexpr std::size_t kChunk = 64;
    for (std::size_t c0 = 0; c0 < candidates.size() && frontier.size() < listed; c0 += kChunk) {
      const std::size_t c1 = std::min(candidates.size(), c0 + kChunk);
      place_initial_ahead(fingers, std::vector<int>(candidates.begin() + static_cast<std::ptrdiff_t>(c0),
                                                    candidates.begin() + static_cast<std::ptrdiff_t>(c1)));
      for (std::size_t ci = c0; ci < c1 && frontier.size() < listed; ++ci) {
        GraspNode first;
        if (initial_may_continue(fingers, candidates[ci]) && initial(fingers, first, candidates[ci]) &&
            continuable(first) && first_time(first))
          frontier.push_back(first);
      }
    }
  }
  // Forward from the start: every continuable successor of a listed grasp (the first max_listed
  // of each phase).
  for (int p = 0; p < phase_count(); ++p) {
    if (static_cast<int>(frontier.size()) > options_.max_listed) frontier.resize(static_cast<std::size_t>(options_.max_listed));
    continuable_[static_cast<std::size_t>(p)] = frontier;
    std::vector<GraspNode> next_frontier;
    if (p + 1 < phase_count())
      for (const GraspNode& n : frontier)
        for (int i = 0; i < n.count && next_frontier.size() < listed; ++i)
          for (int g = 0; g < finger_count() && next_frontier.size() < listed; ++g) {
            if (n.holds(g)) continue;
            for (int cand : successor_candidates(n, n.finger[i], g)) {
              if (next_frontier.size() >= listed) break;
              GraspNode next;
              if (successor_may_continue(n, n.finger[i], g, cand) && successor(n, n.finger[i], g, next, cand) &&
                  continuable(next) && first_time(next))
                next_frontier.push_back(next);
            }
          }
    frontier.swap(next_frontier);
    if (time_capped_) return;  // incomplete: not analysed
  }
  analysed_ = true;
}

}  // namespace regrasp::planner
