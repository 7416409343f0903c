// A structure-aware mutator for the JSON inputs of the fuzz targets (LLVMFuzzerCustomMutator).
//
// Byte-level mutations of a JSON file are mostly rejected as malformed text, and the readers are
// strict enough (points on the boundary within 1e-6, unit quaternions, fixed sample rates) that
// random bytes rarely reach the code behind them. Half of the mutations here therefore parse the
// input, change its tree (a number to an extreme or a nearby value, an element or a key removed
// or duplicated, a subtree copied over another, a value's type changed) and write it back; the
// other half are libFuzzer's own byte mutations (which also use the -dict tokens). Input that does
// not parse gets only the byte mutations.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

extern "C" size_t LLVMFuzzerMutate(std::uint8_t* data, size_t size, size_t max_size);

namespace regrasp::fuzz {

class JsonMutator {
 public:
  using Json = nlohmann::json;
  explicit JsonMutator(unsigned seed) : rng_(seed) {}

  // Mutates `doc` in place (1 to 3 tree edits).
  void mutate(Json& doc) {
    const int edits = 1 + pick(3);
    for (int i = 0; i < edits; ++i) edit(doc);
  }

  size_t mutate_bytes(std::uint8_t* data, size_t size, size_t max_size) {
    if (pick(2) == 0) return LLVMFuzzerMutate(data, size, max_size);
    Json doc = Json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
    if (doc.is_discarded()) return LLVMFuzzerMutate(data, size, max_size);
    mutate(doc);
    std::string out;
    try {
      out = pick(4) == 0 ? doc.dump(1) : doc.dump();
    } catch (const Json::exception&) {  // a mutated string that is not UTF-8
      return LLVMFuzzerMutate(data, size, max_size);
    }
    if (out.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
    std::memcpy(data, out.data(), out.size());
    return out.size();
  }

 private:
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }

  static void collect(const Json& j, const Json::json_pointer& at, std::vector<Json::json_pointer>& out) {
    out.push_back(at);
    if (j.is_object())
      for (auto it = j.begin(); it != j.end(); ++it) collect(*it, at / it.key(), out);
    else if (j.is_array())
      for (std::size_t i = 0; i < j.size(); ++i) collect(j[i], at / i, out);
  }

  static bool finite_number(const Json& j) { return !j.is_number_float() || std::isfinite(j.get<double>()); }

  Json number(const Json& v) {
    static const double extremes[] = {0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 3.0, 1e-320, 5e-324, -5e-324, 1e-300,
                                      1e-12, 1e-9, 1e-7, 1e-6, 1e-3, 1e3, 1e6, 1e154, 1e300,
                                      std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                                      3.141592653589793, 1.5707963267948966, 6.283185307179586, 180.0, 360.0};
    const double x = v.is_number() ? v.get<double>() : 1.0;
    switch (pick(14)) {
      case 0: return extremes[pick(static_cast<int>(sizeof extremes / sizeof extremes[0]))];
      case 1: return x * (1.0 + 1e-6 * (pick(2) ? 1 : -1));
      case 2: return x * (1.0 + 1e-12 * (pick(2) ? 1 : -1));
      case 3: return std::nextafter(x, (pick(2) ? 1.0 : -1.0) * std::numeric_limits<double>::infinity());
      case 4: return x + (pick(2) ? 1.0 : -1.0);
      case 5: return -x;
      case 6: return x * 2.0;
      case 7: return x / 2.0;
      case 8: return x * (pick(2) ? 1e100 : 1e-100);
      case 9: return std::uniform_real_distribution<double>(-10.0, 10.0)(rng_);
      case 10: {
        static const long long ints[] = {0, 1, -1, 2, 3, 4, 6, 7, 64, 65, 2147483647LL, 2147483648LL, -2147483648LL,
                                         -2147483649LL, 4294967295LL, 9223372036854775807LL};
        return ints[pick(static_cast<int>(sizeof ints / sizeof ints[0]))];
      }
      case 11: return static_cast<std::uint64_t>(18446744073709551615ULL);
      case 12: {  // the neighbouring integer, without wrapping around
        if (v.is_number_unsigned()) {
          const std::uint64_t u = v.get<std::uint64_t>();
          return u == std::numeric_limits<std::uint64_t>::max() ? u - 1 : u + 1;
        }
        if (v.is_number_integer()) {
          const long long i = v.get<long long>();
          if (i == std::numeric_limits<long long>::max()) return i - 1;
          if (i == std::numeric_limits<long long>::min()) return i + 1;
          return i + (pick(2) ? 1 : -1);
        }
        return std::round(x);
      }
      default: return x + std::uniform_real_distribution<double>(-1e-6, 1e-6)(rng_);
    }
  }

  Json scalar() {
    switch (pick(9)) {
      case 0: return nullptr;
      case 1: return true;
      case 2: return false;
      case 3: return "";
      case 4: return Json::array();
      case 5: return Json::object();
      case 6: return "box";
      case 7: return 0;
      default: return 1.0;
    }
  }

  std::string key() {
    static const char* const keys[] = {
        "dimension", "gravity", "hand", "fingers", "name", "base", "base_angle", "links", "elbow",
        "joint_limits", "torque_limits", "link_radius", "length", "mass", "inertia", "com", "position",
        "quaternion", "rpy", "joints", "origin", "axis", "tip", "q_seed", "object", "shape", "type", "size",
        "radius", "height", "vertices", "friction", "weights", "output_point", "pose", "contacts", "finger",
        "point", "motion", "start", "rotate_deg", "duration", "phases", "from_deg", "grasp_size",
        "initial_fingers", "planner", "seed", "time_limit", "iterations", "sample_rate", "objective",
        "transit", "normal", "summary", "regrasps", "status", "events", "description", "x"};
    return keys[pick(static_cast<int>(sizeof keys / sizeof keys[0]))];
  }

  void edit(Json& doc) {
    std::vector<Json::json_pointer> nodes;
    collect(doc, Json::json_pointer(), nodes);
    const Json::json_pointer at = nodes[static_cast<std::size_t>(pick(static_cast<int>(nodes.size())))];
    Json& node = doc[at];
    const Json::json_pointer other = nodes[static_cast<std::size_t>(pick(static_cast<int>(nodes.size())))];
    switch (pick(8)) {
      case 0:
      case 1: {  // numbers: extremes and near values, most often
        if (!node.is_number()) break;
        Json v = number(node);
        if (finite_number(v)) node = v;
        break;
      }
      case 2:  // remove an element or a key
        if (node.is_array() && !node.empty()) node.erase(static_cast<std::size_t>(pick(static_cast<int>(node.size()))));
        else if (node.is_object() && !node.empty()) {
          auto it = node.begin();
          std::advance(it, pick(static_cast<int>(node.size())));
          node.erase(it);
        }
        break;
      case 3:  // duplicate an element, or add a key
        if (node.is_array() && !node.empty()) {
          const std::size_t i = static_cast<std::size_t>(pick(static_cast<int>(node.size())));
          const Json copy = node[i];
          node.insert(node.begin() + static_cast<std::ptrdiff_t>(pick(static_cast<int>(node.size()) + 1)), copy);
        } else if (node.is_object()) {
          const Json copy = doc[other];
          node[key()] = copy;
        }
        break;
      case 4: {  // a subtree copied over another
        const Json copy = doc[other];
        doc[at] = copy;
        break;
      }
      case 5:  // type change
        node = scalar();
        break;
      case 6:  // strings: another string of the document, or a key name
        if (node.is_string()) {
          const Json& o = doc[other];
          node = o.is_string() ? o : Json(key());
        } else if (node.is_number()) {
          Json v = number(node);
          if (finite_number(v)) node = v;
        }
        break;
      default:  // wrap in an array, or unwrap a one-element array
        if (node.is_array() && node.size() == 1) {
          const Json inner = node[0];
          doc[at] = inner;
        } else {
          doc[at] = Json::array({node});
        }
        break;
    }
  }

  std::mt19937 rng_;
};

}  // namespace regrasp::fuzz
