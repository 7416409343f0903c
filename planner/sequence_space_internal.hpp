// What the sources of the sequence model (planner/sequence_space.hpp) share: the byte keys of its
// caches. A key is the raw bytes of its ints and doubles in order (so equal keys mean bit-equal
// values, never merely close ones), with negative ints as separators between its parts. Not
// installed.
#pragma once

#include "planner/sequence_space.hpp"

#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace regrasp::planner {

// The store of SequenceModel::share: placements by phase content (phase_signature) and the rest
// of their cache key, each with its verdict, the rejection cause it recorded (empty when it
// passed) and the grasp's checks across the phase.
struct SharedPlacements {
  struct Entry {
    bool ok = false;
    GraspNode node;
    std::string why;
    std::optional<SequenceModel::NodeInfo> info;
  };
  std::string context;  // SequenceModel::shared_context() of the first model that shared it
  detail::ByteMap<Entry> placements;
  // The lattice prefilter's verdicts (cell_ok, pair_ok) by samples_signature and cells, each
  // with the cause it recorded (empty when it passed).
  detail::ByteMap<std::string> prefilter;
  // switch_clear's verdicts, by its three poses and both grasps' contacts with their elbows.
  detail::ByteMap<bool> switches;
};

}  // namespace regrasp::planner

namespace regrasp::planner::sequence_internal {

// A cache key under construction: its bytes on the stack, looked up as a view (view(), in the
// caches of planner/byte_map.hpp) or turned into one exactly sized string (appending to a
// std::string a few bytes at a time reallocated it several times per key, a fifth of the
// continuation analysis). The longest key (a placement with six fixed contacts, six free cells
// and six obstacles) is about 400 bytes.
class KeyBytes {
 public:
  void put(const void* p, std::size_t k) {
    if (n_ + k > sizeof b_) throw std::length_error("sequence model: cache key too long");
    std::memcpy(b_ + n_, p, k);
    n_ += k;
  }
  void put(std::string_view bytes) { put(bytes.data(), bytes.size()); }
  std::string str() const { return std::string(b_, n_); }
  std::string_view view() const { return {b_, n_}; }

 private:
  char b_[1024];
  std::size_t n_ = 0;
};

inline void append_bits(KeyBytes& key, double v) { key.put(&v, sizeof v); }
inline void append_int(KeyBytes& key, int v) { key.put(&v, sizeof v); }
inline void append_bits(std::string& key, double v) {
  char buf[sizeof(double)];
  std::memcpy(buf, &v, sizeof(double));
  key.append(buf, sizeof(double));
}
inline void append_int(std::string& key, int v) {
  char buf[sizeof(int)];
  std::memcpy(buf, &v, sizeof(int));
  key.append(buf, sizeof(int));
}
inline void append_contacts(KeyBytes& key, const std::vector<Contact>& cs) {
  for (const Contact& c : cs) {
    append_int(key, c.finger);
    for (int d = 0; d < 3; ++d) append_bits(key, c.p_OC[d]);
  }
}
// The grasp's identity (SequenceModel::node_key).
inline void append_node(KeyBytes& key, const GraspNode& n) {
  append_int(key, n.phase);
  append_int(key, n.sw_in);
  append_int(key, n.sw_out);
  for (int i = 0; i < n.count; ++i) {
    append_int(key, n.finger[i]);
    for (int d = 0; d < 3; ++d) append_bits(key, n.point[i][d]);
  }
}

}  // namespace regrasp::planner::sequence_internal
