#include "core/io/json_reader.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace regrasp::io {

std::string child_path(const std::string& parent, const char* key) {
  return parent.empty() ? std::string(key) : parent + "." + key;
}
std::string child_path(const std::string& parent, std::size_t index) {
  return (parent.empty() ? std::string("(root)") : parent) + "[" + std::to_string(index) + "]";
}

std::string brief(const Json& value) {
  std::string s = value.dump(-1, ' ', true, Json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

namespace {
const char* type_name(const Json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_null()) return "null";
  if (v.is_number()) return "a number";
  return "an unknown value";
}

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}
}  // namespace

Json parse_strict(const std::string& text) {
  if (text.empty()) throw InputError("", "empty file: expected a JSON object");
  // Duplicate keys and depth are checked in the parser callback, which also tracks the path of
  // every open object and array (with the index of the current element in an array) for the
  // messages.
  struct Frame {
    bool array = false;
    std::size_t next_index = 0;  // arrays: index of the next element
    std::string path;
    std::set<std::string> keys;  // objects: keys seen so far
  };
  std::vector<Frame> open;
  std::string pending_key;
  auto child = [&]() {  // path of the value that starts now
    if (open.empty()) return std::string();
    const Frame& f = open.back();
    return f.array ? child_path(f.path, f.next_index) : child_path(f.path, pending_key.c_str());
  };
  auto element_done = [&]() {
    if (!open.empty() && open.back().array) ++open.back().next_index;
  };
  auto callback = [&](int depth, Json::parse_event_t event, Json& parsed) -> bool {
    if (depth > kMaxJsonDepth)
      throw InputError(open.empty() ? std::string() : open.back().path,
                       "nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    switch (event) {
      case Json::parse_event_t::object_start:
      case Json::parse_event_t::array_start: {
        Frame f;
        f.array = event == Json::parse_event_t::array_start;
        f.path = child();
        open.push_back(std::move(f));
        break;
      }
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!open.empty()) open.pop_back();
        element_done();
        break;
      case Json::parse_event_t::key: {
        pending_key = parsed.get<std::string>();
        if (!open.empty() && !open.back().keys.insert(pending_key).second)
          throw InputError(child(), "duplicate key \"" + pending_key + "\"");
        break;
      }
      case Json::parse_event_t::value:
        element_done();
        break;
    }
    return true;
  };
  try {
    return Json::parse(text, callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    std::string what = e.what();
    // "[json.exception.parse_error.101] parse error at line 1, column 5: ..." -> keep the tail.
    auto pos = what.find("parse error");
    throw InputError("", "malformed JSON: " + one_line(pos == std::string::npos ? what : what.substr(pos)));
  } catch (const Json::exception& e) {
    throw InputError("", std::string("malformed JSON: ") + one_line(e.what()));
  }
}

Json read_file_strict(const std::string& filename) {
  std::ifstream in(filename, std::ios::binary);
  if (!in) throw InputError("", "cannot read file '" + filename + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_strict(ss.str());
}

void Node::fail(const std::string& cause) const { throw InputError(path_, cause); }

void Node::expect_object() const {
  if (!value_->is_object()) fail(std::string("expected an object, found ") + type_name(*value_));
}

void Node::allow_only(std::initializer_list<const char*> allowed) const {
  expect_object();
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw InputError(child_path(path_, it.key().c_str()),
                       "unknown field \"" + it.key() + "\" (expected one of: " + list + ")");
    }
  }
}

bool Node::has(const char* key) const { return value_->is_object() && value_->contains(key); }

Node Node::get(const char* key) const {
  expect_object();
  auto it = value_->find(key);
  if (it == value_->end()) throw InputError(child_path(path_, key), "missing required field");
  return Node(*it, child_path(path_, key));
}

std::optional<Node> Node::find(const char* key) const {
  expect_object();
  auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return Node(*it, child_path(path_, key));
}

void Node::expect_array() const {
  if (!value_->is_array()) fail(std::string("expected an array, found ") + type_name(*value_));
}

std::size_t Node::size() const {
  expect_array();
  return value_->size();
}

Node Node::at(std::size_t i) const {
  expect_array();
  return Node((*value_)[i], child_path(path_, i));
}

void Node::expect_size(std::size_t n) const {
  if (size() != n)
    fail("expected an array of " + std::to_string(n) + " elements, found " + std::to_string(size()));
}

double Node::number() const {
  if (!value_->is_number()) fail(std::string("expected a number, found ") + type_name(*value_));
  const double v = value_->get<double>();
  if (!std::isfinite(v)) fail("expected a finite number, found " + brief(*value_));
  return v;
}

double Node::positive() const {
  const double v = number();
  if (!(v > 0.0)) fail("expected a number > 0, found " + brief(*value_));
  return v;
}

double Node::non_negative() const {
  const double v = number();
  if (!(v >= 0.0)) fail("expected a number >= 0, found " + brief(*value_));
  return v;
}

int Node::integer() const {
  if (value_->is_number_integer()) {
    if (value_->is_number_unsigned()) {
      const auto u = value_->get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
        fail("integer out of range: " + brief(*value_));
      return static_cast<int>(u);
    }
    const auto i = value_->get<std::int64_t>();
    if (i < std::numeric_limits<int>::min() || i > std::numeric_limits<int>::max())
      fail("integer out of range: " + brief(*value_));
    return static_cast<int>(i);
  }
  if (value_->is_number_float()) fail("expected an integer, found " + brief(*value_));
  fail(std::string("expected an integer, found ") + type_name(*value_));
}

unsigned Node::count() const {
  const int v = integer();
  if (v < 0) fail("expected a non-negative integer, found " + brief(*value_));
  return static_cast<unsigned>(v);
}

bool Node::boolean() const {
  if (!value_->is_boolean()) fail(std::string("expected a boolean, found ") + type_name(*value_));
  return value_->get<bool>();
}

std::string Node::string() const {
  if (!value_->is_string()) fail(std::string("expected a string, found ") + type_name(*value_));
  return value_->get<std::string>();
}

Eigen::VectorXd Node::vector() const {
  const std::size_t n = size();
  Eigen::VectorXd v(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) v[static_cast<Eigen::Index>(i)] = at(i).number();
  return v;
}

Eigen::VectorXd Node::vector(std::size_t n) const {
  expect_size(n);
  return vector();
}

Eigen::Matrix3d Node::matrix3() const {
  expect_size(3);
  Eigen::Matrix3d m;
  for (std::size_t r = 0; r < 3; ++r) m.row(static_cast<Eigen::Index>(r)) = at(r).vector(3).transpose();
  return m;
}

}  // namespace regrasp::io
