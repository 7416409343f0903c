// Turning loader exceptions and evaluation statuses into the one-line CLI errors.
#pragma once

#include "core/dynamics.hpp"
#include "core/io/json_reader.hpp"
#include "core/io/measure_io.hpp"
#include "tools/cli.hpp"

#include <string>

namespace regrasp::cli {

// Runs a loader; an io::InputError becomes a Failure with its "path: cause" message.
template <typename F>
auto load_or_fail(F&& load) -> decltype(load()) {
  try {
    return load();
  } catch (const io::InputError& e) {
    throw Failure(e.what());
  }
}

using io::eval_error_message;  // core/io/measure_io.hpp

}  // namespace regrasp::cli
