// A hash map keyed by byte strings that looks a key up without allocating: the caches of the
// sequence model (planner/sequence_space.hpp), whose keys are the raw bytes of ints and doubles
// built on the stack (sequence_internal::KeyBytes). A std::unordered_map<std::string, V> made a
// heap string of every key it was asked for; the continuation analysis asks tens of millions of
// times, and the allocations were a third of its time. Here a key is looked up as a view of the
// caller's bytes, and only an inserted key is copied, into storage the map owns (blocks that
// never move, so the views it keeps stay valid until clear()). Equal keys are equal bytes: the
// lookup compares the bytes, as the string map did; the hash only finds the bucket.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <iterator>
#include <memory>
#include <string_view>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

namespace regrasp::planner::detail {

template <class V>
class ByteMap {
 public:
  ByteMap() = default;
  ByteMap(const ByteMap&) = delete;
  ByteMap& operator=(const ByteMap&) = delete;
  ByteMap(ByteMap&&) noexcept = default;
  ByteMap& operator=(ByteMap&&) noexcept = default;

  // The value stored under `key`, or null. A stored value stays where it is until it is erased
  // or the map is cleared (the map is node-based): callers may hold the pointer, or a reference
  // returned through it, across later insertions (SequenceModel::switch_clear does).
  V* find(std::string_view key) {
    auto it = map_.find(key);
    return it == map_.end() ? nullptr : &it->second;
  }
  const V* find(std::string_view key) const {
    auto it = map_.find(key);
    return it == map_.end() ? nullptr : &it->second;
  }
  bool contains(std::string_view key) const { return map_.find(key) != map_.end(); }
  // Stores V(args...) under `key` unless a value is stored there already; returns the stored
  // value and whether it is new (std::unordered_map::try_emplace).
  template <class... Args>
  std::pair<V*, bool> try_emplace(std::string_view key, Args&&... args) {
    auto it = map_.find(key);
    if (it != map_.end()) return {&it->second, false};
    auto res = map_.emplace(std::piecewise_construct, std::forward_as_tuple(copy(key)),
                            std::forward_as_tuple(std::forward<Args>(args)...));
    return {&res.first->second, true};
  }
  // Removes the entries whose value satisfies `pred`; their key bytes stay stored until clear().
  template <class Pred>
  void erase_values_if(Pred pred) {
    for (auto it = map_.begin(); it != map_.end();) it = pred(it->second) ? map_.erase(it) : std::next(it);
  }
  void clear() {
    map_.clear();
    blocks_.clear();
    used_ = capacity_ = 0;
  }
  std::size_t size() const { return map_.size(); }
  bool empty() const { return map_.empty(); }

 private:
  std::string_view copy(std::string_view key) {
    if (key.empty()) return {};
    if (key.size() > capacity_ - used_) {
      const std::size_t n = std::max<std::size_t>(kBlock, key.size());
      blocks_.push_back(std::make_unique<char[]>(n));
      used_ = 0;
      capacity_ = n;
    }
    char* dst = blocks_.back().get() + used_;
    std::memcpy(dst, key.data(), key.size());
    used_ += key.size();
    return {dst, key.size()};
  }

  static constexpr std::size_t kBlock = 1 << 16;
  std::unordered_map<std::string_view, V> map_;
  std::vector<std::unique_ptr<char[]>> blocks_;
  std::size_t used_ = 0, capacity_ = 0;
};

}  // namespace regrasp::planner::detail
