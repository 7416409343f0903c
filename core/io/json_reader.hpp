// Strict JSON reading with path-precise errors.
//
// parse_strict() rejects what nlohmann/json would accept silently: duplicate keys (nlohmann keeps
// the last one), nesting deeper than kMaxJsonDepth, and it reports malformed text, invalid UTF-8
// and NaN/Infinity literals as one-line errors. Node walks a parsed document while tracking the
// path of every value, so each error names where it is, e.g.
//   hand.fingers[1].links[0].mass: expected a number > 0, found -1
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace regrasp::io {

using Json = nlohmann::json;

inline constexpr int kMaxJsonDepth = 64;

// Bad input: the message is "<path>: <cause>" (path "(root)" for the document itself).
struct InputError : std::runtime_error {
  std::string path;
  InputError(const std::string& json_path, const std::string& cause)
      : std::runtime_error((json_path.empty() ? std::string("(root)") : json_path) + ": " + cause),
        path(json_path) {}
};

Json parse_strict(const std::string& text);
// Reads and parses a file; a missing or unreadable file is an InputError on "(root)".
Json read_file_strict(const std::string& filename);

// Text of a value for error messages (truncated).
std::string brief(const Json& value);

class Node {
 public:
  Node(const Json& value, std::string path) : value_(&value), path_(std::move(path)) {}

  const Json& value() const { return *value_; }
  const std::string& path() const { return path_; }

  [[noreturn]] void fail(const std::string& cause) const;

  // Objects.
  void expect_object() const;
  // Every key must be one of `allowed` (else "unknown field").
  void allow_only(std::initializer_list<const char*> allowed) const;
  bool has(const char* key) const;
  Node get(const char* key) const;  // required field
  std::optional<Node> find(const char* key) const;

  // Arrays.
  void expect_array() const;
  std::size_t size() const;  // requires an array
  Node at(std::size_t i) const;
  void expect_size(std::size_t n) const;

  // Scalars.
  double number() const;              // finite
  double positive() const;            // finite, > 0
  double non_negative() const;        // finite, >= 0
  int integer() const;                // integral value in int range (rejects 2.5)
  unsigned count() const;             // integral, >= 0
  bool boolean() const;
  std::string string() const;

  // Vectors of numbers.
  Eigen::VectorXd vector() const;               // any length
  Eigen::VectorXd vector(std::size_t n) const;  // exactly n
  Eigen::Matrix3d matrix3() const;              // [[...],[...],[...]]

 private:
  const Json* value_;
  std::string path_;
};

std::string child_path(const std::string& parent, const char* key);
std::string child_path(const std::string& parent, std::size_t index);

}  // namespace regrasp::io
