// The fuzz targets' per-input functions (tests/fuzz/fuzz_entry.hpp) in the normal test suite:
// the inputs kept from fuzzing (tests/data/fuzz_regressions/<target>/), every JSON file the
// project ships, and hand-picked nasty inputs (deep nesting, extreme numbers, truncated files).
// Each input must end in a normal return or a reader rejection: a property violation, any
// exception other than the readers' io::InputError, or a crash fails the test.
#include "tests/fuzz/fuzz_entry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using regrasp::fuzz::Outcome;
using regrasp::io::Json;

namespace {

const std::string kSource = REGRASP_SOURCE_DIR;
const std::vector<std::string> kTargets = {"fuzz_grasp", "fuzz_task", "fuzz_plan", "fuzz_measure"};

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Regular files under `dir` (recursively), sorted; `json_only`: *.json only; `skip`: a
// subdirectory left out.
std::vector<fs::path> files_in(const fs::path& dir, bool json_only, const fs::path& skip = {}) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    if (!skip.empty() && it->is_directory() && it->path() == skip) {
      it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file() || (json_only && it->path().extension() != ".json")) continue;
    out.push_back(it->path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The seed files tools/fuzz starts from (the kept inputs run per target, below).
std::vector<fs::path> seed_files() {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(kSource + "/tasks"))
    if (e.is_regular_file() && e.path().extension() == ".json") out.push_back(e.path());
  for (const auto& f : files_in(kSource + "/tests/data", true, kSource + "/tests/data/fuzz_regressions"))
    out.push_back(f);
  for (const auto& f : files_in(kSource + "/tests/fuzz/seeds", false)) out.push_back(f);
  std::sort(out.begin(), out.end());
  return out;
}

std::string rel_name(const fs::path& f) { return fs::relative(f, kSource).string(); }

// Runs one input through a target; records a test failure for anything but a clean outcome.
std::optional<Outcome> run_clean(const std::string& target, const std::string& text, const std::string& label) {
  try {
    return regrasp::fuzz::run_target(target, text);
  } catch (const regrasp::fuzz::FuzzFailure& e) {
    ADD_FAILURE() << target << " on " << label << ": property violated: " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << target << " on " << label << ": unexpected exception " << typeid(e).name() << ": " << e.what();
  } catch (...) {
    ADD_FAILURE() << target << " on " << label << ": unexpected exception of unknown type";
  }
  return std::nullopt;
}

void run_kept_inputs(const std::string& target) {
  const auto files = files_in(kSource + "/tests/data/fuzz_regressions/" + target, false);
  EXPECT_FALSE(files.empty()) << "no kept inputs for " << target;
  for (const auto& f : files) run_clean(target, slurp(f), rel_name(f));
}

Json read_json(const std::string& relative_path) { return Json::parse(slurp(kSource + "/" + relative_path)); }

}  // namespace

// Inputs kept from fuzzing (crashes that were fixed, and hand-picked ones), each through the
// target that found it.
TEST(FuzzRegression, GraspKeptInputs) { run_kept_inputs("fuzz_grasp"); }
TEST(FuzzRegression, TaskKeptInputs) { run_kept_inputs("fuzz_task"); }
TEST(FuzzRegression, PlanKeptInputs) { run_kept_inputs("fuzz_plan"); }
TEST(FuzzRegression, MeasureKeptInputs) { run_kept_inputs("fuzz_measure"); }

// Every seed through every target; the shipped examples get through the whole harness.
TEST(FuzzRegression, SeedInputs) {
  const auto seeds = seed_files();
  ASSERT_GT(seeds.size(), 60u);
  for (const auto& f : seeds) {
    const std::string text = slurp(f);
    for (const auto& t : kTargets) run_clean(t, text, rel_name(f));
  }
  const auto outcome = [](const std::string& target, const std::string& file) {
    return run_clean(target, slurp(kSource + "/" + file), file);
  };
  EXPECT_EQ(outcome("fuzz_grasp", "tasks/peg_in_hole_grasp.json"), Outcome::Accepted);
  EXPECT_EQ(outcome("fuzz_measure", "tasks/peg_in_hole_grasp.json"), Outcome::Evaluated);
  EXPECT_EQ(outcome("fuzz_measure", "tasks/nda_box_grasp.json"), Outcome::Evaluated);
  EXPECT_EQ(outcome("fuzz_measure", "tests/fuzz/seeds/grasp/planar_hexagon_three_fingers.json"), Outcome::Evaluated);
  EXPECT_EQ(outcome("fuzz_measure", "tests/fuzz/seeds/grasp/spatial_sphere.json"), Outcome::Evaluated);
  EXPECT_EQ(outcome("fuzz_measure", "tests/data/bad/grasp/stretched_singularity.json"), Outcome::Accepted);
  EXPECT_EQ(outcome("fuzz_task", "tasks/baton_twirl.json"), Outcome::Accepted);
  EXPECT_EQ(outcome("fuzz_task", "tests/fuzz/seeds/task/spatial_box_task.json"), Outcome::Accepted);
  EXPECT_EQ(outcome("fuzz_task", "tests/data/bad/task/phases_out_of_order.json"), Outcome::Rejected);
  EXPECT_EQ(outcome("fuzz_plan", "tests/data/plans/peg_regrasp.plan.json"), Outcome::Evaluated);
  EXPECT_EQ(outcome("fuzz_plan", "tests/fuzz/seeds/plan/nda_box_spatial.plan.json"), Outcome::Evaluated);
}

// Nesting far beyond kMaxJsonDepth: rejected, no stack overflow.
TEST(FuzzRegression, DeepNesting) {
  const std::size_t depth = 100000;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"arrays", std::string(depth, '[') + std::string(depth, ']')},
      {"objects", [&] {
         std::string s;
         for (std::size_t i = 0; i < depth; ++i) s += "{\"a\":";
         return s + "1" + std::string(depth, '}');
       }()},
      {"unterminated", std::string(depth, '[')},
      {"in a grasp", [&] {
         std::string s = slurp(kSource + "/tasks/peg_in_hole_grasp.json");
         const auto pos = s.find("\"weights\"");
         return s.substr(0, pos) + "\"weights\": " + std::string(depth, '[') + std::string(depth, ']') + "," +
                s.substr(s.find('\n', pos) + 1);
       }()},
  };
  for (const auto& [name, text] : cases)
    for (const auto& t : kTargets) EXPECT_EQ(run_clean(t, text, "deep nesting: " + name), Outcome::Rejected);
  // Right at the limit: 64 levels read, 65 do not.
  const auto nested = [](int levels) { return std::string(levels, '[') + std::string(levels, ']'); };
  EXPECT_EQ(run_clean("fuzz_grasp", nested(regrasp::io::kMaxJsonDepth), "64 levels"), Outcome::Rejected);
  EXPECT_EQ(run_clean("fuzz_grasp", nested(regrasp::io::kMaxJsonDepth + 1), "65 levels"), Outcome::Rejected);
}

// Extreme numbers at every numeric field of the shipped grasps, tasks and plan: read or rejected,
// and what is read evaluates to a finite measure or a status.
TEST(FuzzRegression, ExtremeNumbers) {
  const std::vector<Json> values = {Json(1e308), Json(-1e308), Json(std::numeric_limits<double>::max()),
                                    Json(1e-320), Json(-1e-320), Json(std::numeric_limits<double>::denorm_min()),
                                    Json(0.0), Json(-0.0), Json(1e154), Json(1e-154), Json(-1.0),
                                    Json(2147483648LL), Json(-2147483649LL), Json(18446744073709551615ULL)};
  // Plans are verified sample by sample, so they get the shorter list.
  const std::vector<Json> few = {Json(1e308), Json(-1e308), Json(1e-320), Json(0.0), Json(1e154), Json(-1.0)};
  struct File {
    std::string path;
    std::vector<std::string> targets;
    bool few_values = false;
  };
  const std::vector<File> files = {
      {"tasks/peg_in_hole_grasp.json", {"fuzz_grasp", "fuzz_measure"}},
      {"tasks/nda_box_grasp.json", {"fuzz_grasp", "fuzz_measure"}},
      {"tests/fuzz/seeds/grasp/planar_hexagon_three_fingers.json", {"fuzz_grasp", "fuzz_measure"}},
      {"tests/fuzz/seeds/grasp/spatial_cylinder_limits.json", {"fuzz_grasp", "fuzz_measure"}},
      {"tasks/baton_twirl.json", {"fuzz_task"}},
      {"tests/fuzz/seeds/task/spatial_box_task.json", {"fuzz_task"}},
      {"tests/fuzz/seeds/plan/peg_regrasp_first3.plan.json", {"fuzz_plan"}, true},
      {"tests/fuzz/seeds/plan/nda_box_spatial.plan.json", {"fuzz_plan"}, true},
  };
  long runs = 0;
  for (const File& file : files) {
    const Json doc = read_json(file.path);
    const Json flat = doc.flatten();
    for (auto it = flat.begin(); it != flat.end(); ++it) {
      if (!it.value().is_number()) continue;
      for (const Json& v : file.few_values ? few : values) {
        Json mutated = doc;
        mutated[Json::json_pointer(it.key())] = v;
        const std::string label = file.path + " " + it.key() + " = " + v.dump();
        for (const auto& t : file.targets) {
          run_clean(t, mutated.dump(), label);
          ++runs;
        }
      }
    }
  }
  EXPECT_GT(runs, 1000);
}

// Every seed cut short at a spread of lengths, and with bytes the reader must refuse.
TEST(FuzzRegression, TruncatedAndGarbled) {
  for (const auto& f : seed_files()) {
    const std::string text = slurp(f);
    for (int k = 0; k <= 16; ++k) {
      const std::size_t len = text.size() * static_cast<std::size_t>(k) / 16;
      for (std::size_t cut : {len, len > 0 ? len - 1 : 0}) {
        const std::string part = text.substr(0, cut);
        for (const auto& t : kTargets) run_clean(t, part, rel_name(f) + " cut at " + std::to_string(cut));
      }
    }
  }
  const std::string peg = slurp(kSource + "/tasks/peg_in_hole_grasp.json");
  const std::vector<std::string> garbled = {
      "", " ", "\n", "null", "0", "[]", "{}", "\"\"", std::string("\0", 1), std::string("{\0}", 3),
      "\xef\xbb\xbf" + peg,              // byte order mark
      peg.substr(0, 20) + "\xff\xfe" + peg.substr(20),
      peg.substr(0, peg.size() / 2) + std::string(1, '\0') + peg.substr(peg.size() / 2),
      peg + peg, peg + "x", "[" + peg + "]", "{\"a\": \"\\ud800\"}", "{\"a\": 1e999999999}",
      "{\"dimension\": 2, \"dimension\": 3}", "/* comment */" + peg,
  };
  for (std::size_t i = 0; i < garbled.size(); ++i)
    for (const auto& t : kTargets) run_clean(t, garbled[i], "garbled input " + std::to_string(i));
}

// The fuzz targets abort (so that libFuzzer keeps the input) on a property violation and on an
// unexpected exception, and return normally on a reader rejection.
TEST(FuzzRegressionDeathTest, TargetsAbortOnFailures) {
  const std::uint8_t byte = '{';
  EXPECT_EQ(regrasp::fuzz::fuzz_one_or_abort("t", regrasp::fuzz::grasp_one, &byte, 1), 0);
  EXPECT_DEATH(regrasp::fuzz::fuzz_one_or_abort(
                   "t", [](const std::string&) -> Outcome { regrasp::fuzz::fail("injected"); }, &byte, 1),
               "property violated: injected");
  EXPECT_DEATH(regrasp::fuzz::fuzz_one_or_abort(
                   "t", [](const std::string&) -> Outcome { throw std::out_of_range("injected"); }, &byte, 1),
               "unexpected exception");
}
