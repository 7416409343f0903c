// Atomic file output: every command that writes a file goes through here, so that a reader never
// sees a partial file and a failure leaves no file behind.
//
// The contents go to a temporary file in the destination's directory (same file system), which is
// flushed to disk and then renamed over the destination. On any error the temporary file is
// removed, the destination is left as it was, and an OutputError is thrown.
#pragma once

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace regrasp::io {

// A file could not be written, or the data to write is invalid (e.g. a non-finite number).
// `path` is the JSON path of the offending value when there is one.
struct OutputError : std::runtime_error {
  std::string path;
  explicit OutputError(const std::string& what, std::string json_path = {})
      : std::runtime_error(what), path(std::move(json_path)) {}
};

// Writes `contents` to `filename` atomically (temp file + rename).
void write_file_atomic(const std::string& filename, const std::string& contents);

// Writes several files: every temporary file is written first and only then are they renamed, so
// a write failure (disk full, bad directory) leaves none of the destinations touched.
void write_files_atomic(const std::vector<std::pair<std::string, std::string>>& files);

// Throws OutputError naming the JSON path of the first NaN or infinity in `value`
// (nlohmann/json would silently write them as null).
void check_finite(const nlohmann::json& value, const std::string& path = {});

// check_finite(), then dump with `indent` (-1: compact) and a final newline.
std::string dump_json_checked(const nlohmann::json& value, int indent = 1);

}  // namespace regrasp::io
