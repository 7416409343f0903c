// The sequence model's cache map (planner/byte_map.hpp) against a std::map of std::string keys:
// the same contents after the same operations, keys that differ in one byte or only in length
// kept apart, views of the caller's bytes not retained, keys beyond one storage block.
#include "planner/byte_map.hpp"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <string>

namespace {

using regrasp::planner::detail::ByteMap;

TEST(ByteMap, MatchesAStringMapUnderRandomInsertsLookupsAndErasures) {
  std::mt19937 rng(3);
  ByteMap<int> map;
  std::map<std::string, int> ref;
  std::uniform_int_distribution<int> length(0, 40), byte(0, 3), op(0, 9);
  for (int step = 0; step < 20000; ++step) {
    // Short keys over a 4-letter alphabet, so that collisions of whole keys and shared prefixes
    // are frequent; the bytes include '\0'.
    std::string key(static_cast<std::size_t>(length(rng) % 6), '\0');
    for (char& c : key) c = static_cast<char>(byte(rng));
    const int o = op(rng);
    if (o < 5) {
      const auto [value, inserted] = map.try_emplace(key, step);
      const auto [it, ref_inserted] = ref.try_emplace(key, step);
      ASSERT_EQ(inserted, ref_inserted);
      ASSERT_EQ(*value, it->second);
    } else if (o < 9) {
      const int* found = map.find(key);
      const auto it = ref.find(key);
      ASSERT_EQ(found != nullptr, it != ref.end());
      if (found) ASSERT_EQ(*found, it->second);
      ASSERT_EQ(map.contains(key), it != ref.end());
    } else {
      const int cut = step % 7;
      map.erase_values_if([cut](int v) { return v % 7 == cut; });
      for (auto it = ref.begin(); it != ref.end();) it = it->second % 7 == cut ? ref.erase(it) : std::next(it);
    }
    ASSERT_EQ(map.size(), ref.size());
  }
  for (const auto& [key, value] : ref) {
    const int* found = map.find(key);
    ASSERT_NE(found, nullptr);
    EXPECT_EQ(*found, value);
  }
}

TEST(ByteMap, KeepsItsOwnCopyOfEveryKey) {
  ByteMap<int> map;
  std::string key = "abc";
  map.try_emplace(key, 1);
  key[0] = 'x';  // the caller's bytes change; the stored key does not
  EXPECT_EQ(map.find("xbc"), nullptr);
  ASSERT_NE(map.find("abc"), nullptr);
  EXPECT_EQ(*map.find("abc"), 1);
  // Prefixes and extensions are other keys; the empty key is one key.
  EXPECT_EQ(map.find("ab"), nullptr);
  EXPECT_EQ(map.find("abcd"), nullptr);
  EXPECT_EQ(map.find(""), nullptr);
  map.try_emplace("", 2);
  ASSERT_NE(map.find(std::string_view()), nullptr);
  EXPECT_EQ(*map.find(std::string_view()), 2);
  EXPECT_FALSE(map.try_emplace("abc", 3).second);
  EXPECT_EQ(*map.find("abc"), 1);
}

TEST(ByteMap, KeysBeyondOneBlockAndManyBlocksStayReadable) {
  ByteMap<std::size_t> map;
  // One key larger than a storage block (64 KiB), then enough small keys to fill many blocks.
  const std::string big(200000, 'q');
  map.try_emplace(big, 0);
  for (std::size_t i = 1; i <= 30000; ++i) map.try_emplace("key " + std::to_string(i) + std::string(i % 50, '.'), i);
  ASSERT_NE(map.find(big), nullptr);
  EXPECT_EQ(*map.find(big), 0u);
  for (std::size_t i = 1; i <= 30000; ++i) {
    const std::size_t* v = map.find("key " + std::to_string(i) + std::string(i % 50, '.'));
    ASSERT_NE(v, nullptr) << i;
    EXPECT_EQ(*v, i);
  }
  EXPECT_EQ(map.size(), 30001u);
  map.clear();
  EXPECT_TRUE(map.empty());
  EXPECT_EQ(map.find(big), nullptr);
  map.try_emplace("after", 7);  // usable again after clear()
  EXPECT_EQ(*map.find("after"), 7u);
}

}  // namespace
