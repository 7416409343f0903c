// `regrasp replay PLAN --html OUT` (tools/viewer_html.cpp, tools/viewer/viewer.html): the page is
// self-contained and embeds the plan exactly; headless Chromium plays it to the end without a
// console error, and a screenshot is saved for inspection.
//
// The browser is Debian's `chromium` (installed by tools/setup); REGRASP_CHROMIUM overrides the
// command. Screenshot: <build>/tests/viewer/peg_regrasp.png.
#include "cli_runner.hpp"
#include "core/io/plan_io.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;
using regrasp::io::Json;

namespace {

using regrasp::test::run_shell;
using TempDir = regrasp::test::ScratchDir;
const std::string& kRegrasp = regrasp::test::kRegraspExe;
const std::string kFixture = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json";

std::string quote(const std::string& s) { return "'" + s + "'"; }

std::string chromium() {
  if (const char* c = std::getenv("REGRASP_CHROMIUM")) return c;
  return "chromium";
}

// Headless Chromium on a local file; `action` is --dump-dom or --screenshot=FILE.
// Output (the DOM for --dump-dom) goes to `out`; Chromium's own log (D-Bus noise) is dropped.
int run_chromium(const std::string& url, const std::string& action, const std::string& out, const TempDir& dir) {
  const std::string profile = dir.file("profile");
  fs::create_directories(profile);
  const std::string cmd = "timeout 120 " + chromium() +
                          " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
                          " --disable-background-networking --disable-component-update --disable-sync"
                          " --disable-extensions --user-data-dir=" + quote(profile) +
                          " --window-size=1200,800 --virtual-time-budget=20000 " + action + " " +
                          quote(url) + " > " + quote(out) + " 2> " + quote(dir.file("chromium.log"));
  return run_shell(cmd);
}

// `extra`: further replay options (e.g. --no-verify for a drawing-only plan).
std::string render(const std::string& plan, const TempDir& dir, const std::string& name = "view.html",
                   const std::string& extra = "") {
  const std::string out = dir.file(name);
  EXPECT_EQ(run_shell(kRegrasp + " replay " + quote(plan) + " --html " + quote(out) + extra), 0);
  return out;
}

// The embedded plan: the text of <script id="plan-data" type="application/json">.
Json embedded_plan(const std::string& html) {
  const std::string open = "<script id=\"plan-data\" type=\"application/json\">";
  const auto a = html.find(open);
  if (a == std::string::npos) return Json();
  const auto b = html.find("</script>", a);
  return Json::parse(html.substr(a + open.size(), b - a - open.size()));
}

std::string attr(const std::string& dom, const std::string& name) {
  std::smatch m;
  const std::regex re("<div id=\"status\"[^>]*\\b" + name + "=\"([^\"]*)\"");
  return std::regex_search(dom, m, re) ? m[1].str() : std::string("<missing>");
}

std::string errors_box(const std::string& dom) {
  std::smatch m;
  const std::regex re("<pre id=\"errors\"[^>]*>([^<]*)</pre>");
  return std::regex_search(dom, m, re) ? m[1].str() : std::string("<no errors element>");
}

}  // namespace

TEST(Viewer, PageIsSelfContainedAndEmbedsThePlan) {
  TempDir dir;
  const std::string html = regrasp::test::read_text(render(kFixture, dir));
  for (const char* external : {"http://", "https://", "<script src", "<link", "@import", "url(", "@font-face"})
    EXPECT_EQ(html.find(external), std::string::npos) << "external reference: " << external;
  EXPECT_EQ(html.find("@REGRASP_PLAN_JSON@"), std::string::npos);
  const Json plan = regrasp::io::plan_to_json(regrasp::io::read_plan_file(kFixture));
  EXPECT_EQ(embedded_plan(html), plan);
}

TEST(Viewer, PlanTextCannotCloseTheScript) {
  TempDir dir;
  Json doc = regrasp::io::read_file_strict(kFixture);
  doc["summary"]["status"] = "</script><script>document.title='x'</script><!--";
  { std::ofstream(dir.file("evil.json")) << doc.dump(); }
  const std::string html = regrasp::test::read_text(render(dir.file("evil.json"), dir));
  EXPECT_EQ(html.find("</script><script>document.title"), std::string::npos);
  EXPECT_EQ(embedded_plan(html)["summary"]["status"], doc["summary"]["status"]);
}

TEST(Viewer, BadPlanWritesNoPage) {
  TempDir dir;
  Json doc = regrasp::io::read_file_strict(kFixture);
  doc["samples"][7]["t"] = doc["samples"][6]["t"];
  { std::ofstream(dir.file("bad.json")) << doc.dump(); }
  const std::string err = dir.file("err.txt");
  EXPECT_NE(run_shell(kRegrasp + " replay " + quote(dir.file("bad.json")) + " --html " + quote(dir.file("v.html")) +
               " 2> " + quote(err)),
            0);
  EXPECT_FALSE(fs::exists(dir.file("v.html")));
  EXPECT_NE(regrasp::test::read_text(err).find("samples[7].t"), std::string::npos) << regrasp::test::read_text(err);
}

TEST(Viewer, HeadlessChromiumPlaysToTheEndWithoutErrors) {
  TempDir dir;
  const std::string page = render(kFixture, dir);
  const regrasp::Plan plan = regrasp::io::read_plan_file(kFixture);

  // Real playback (requestAnimationFrame): the page marks the end itself. At 1000x two frames
  // cover the 2 s plan, so the end does not depend on how many frames a loaded machine delivers
  // before the DOM is dumped (at 20x it stopped at sample 66 of 100 under the sanitizer suite);
  // the frame-by-frame path is ?step below.
  // Under the full parallel suite about one run in seventy has failed here (not reproduced alone
  // or under a CPU load, and not recorded); a run that fails or whose dump has not ended is
  // retried twice, with each failed attempt printed, so the test fails on a page that does not
  // play to its end rather than on one Chromium start.
  const std::string dom = dir.file("autoplay.html");
  std::string a;
  int rc = -1;
  for (int attempt = 1; attempt <= 3; ++attempt) {
    rc = run_chromium("file://" + page + "?autoplay&speed=1000", "--dump-dom", dom, dir);
    a = regrasp::test::read_text(dom);
    if (rc == 0 && attr(a, "data-state") == "ended") break;
    std::cout << "autoplay attempt " << attempt << ": exit " << rc << ", data-state " << attr(a, "data-state")
              << ", data-index " << attr(a, "data-index") << "; chromium: " << regrasp::test::read_text(dir.file("chromium.log"))
              << "\n";
  }
  ASSERT_EQ(rc, 0) << regrasp::test::read_text(dir.file("chromium.log"));
  EXPECT_EQ(attr(a, "data-state"), "ended");
  EXPECT_EQ(attr(a, "data-index"), std::to_string(plan.samples.size() - 1));
  EXPECT_NEAR(std::stod(attr(a, "data-t") == "<missing>" ? "-1" : attr(a, "data-t")), plan.samples.back().t, 1e-9);
  EXPECT_EQ(errors_box(a), "");
  EXPECT_EQ(attr(a, "data-band-phases"), "0");  // the fixture has no mu_T band
  EXPECT_EQ(attr(a, "data-band"), "");

  // Every sample drawn in order (the test hook), still without an error.
  const std::string dom2 = dir.file("step.html");
  ASSERT_EQ(run_chromium("file://" + page + "?step", "--dump-dom", dom2, dir), 0);
  const std::string b = regrasp::test::read_text(dom2);
  EXPECT_EQ(attr(b, "data-state"), "ended");
  EXPECT_GE(std::stoi(attr(b, "data-frames") == "<missing>" ? "0" : attr(b, "data-frames")),
            static_cast<int>(plan.samples.size()));
  EXPECT_EQ(errors_box(b), "");

  // Screenshot mid-plan (f3 in transit, f1 and f2 holding), kept in the build tree.
  const fs::path shots = fs::path(REGRASP_BINARY_DIR) / "tests" / "viewer";
  fs::create_directories(shots);
  const std::string png = (shots / "peg_regrasp.png").string();
  fs::remove(png);
  ASSERT_EQ(run_chromium("file://" + page + "?t=0.8", "--screenshot=" + quote(png), dir.file("shot.log"), dir), 0);
  const std::string img = regrasp::test::read_text(png);
  ASSERT_GT(img.size(), 10000u) << "screenshot missing or blank";
  EXPECT_EQ(img.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
}

// The error capture works: a page with a thrown error and a console.error reports both, so the
// test above would see a real error.
TEST(Viewer, HeadlessChromiumReportsPageErrors) {
  TempDir dir;
  std::string html = regrasp::test::read_text(render(kFixture, dir));
  const auto end = html.rfind("</body>");
  ASSERT_NE(end, std::string::npos);
  html.insert(end, "<script>console.error('probe-console'); throw new Error('probe-throw');</script>");
  { std::ofstream(dir.file("broken.html")) << html; }
  const std::string dom = dir.file("dom.html");
  ASSERT_EQ(run_chromium("file://" + dir.file("broken.html") + "?step", "--dump-dom", dom, dir), 0);
  const std::string errors = errors_box(regrasp::test::read_text(dom));
  EXPECT_NE(errors.find("probe-console"), std::string::npos) << errors;
  EXPECT_NE(errors.find("probe-throw"), std::string::npos) << errors;
}

// A spatial plan (orthographic projection) goes through the same drawing code without an error.
// The numbers are arbitrary but valid: this checks the spatial drawing path, not physics.
TEST(Viewer, SpatialPlanDrawsWithoutErrors) {
  TempDir dir;
  Json finger = {{"name", "a"},
                 {"base", {{"position", {0.3, 0.0, 0.0}}, {"quaternion", {1.0, 0.0, 0.0, 0.0}}}},
                 {"joints", Json::array({{{"origin", {0, 0, 0.1}}, {"axis", {0, 0, 1}}},
                                         {{"origin", {0, 0, 0.1}}, {"axis", {0, 1, 0}}},
                                         {{"origin", {0.5, 0, 0}}, {"axis", {0, 1, 0}}}})},
                 {"tip", {0.5, 0.0, 0.0}}};
  Json other = finger;
  other["name"] = "b";
  other["base"]["position"] = {-0.3, 0.0, 0.0};
  Json task = {{"dimension", 3},
               {"hand", {{"fingers", {finger, other}}}},
               {"object", {{"mass", 1.0}, {"inertia", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
                           {"shape", {{"type", "box"}, {"size", {0.2, 0.3, 0.4}}}}, {"friction", 0.5}}}};
  const std::vector<std::string> joints = {"a/q1", "a/q2", "a/q3", "b/q1", "b/q2", "b/q3"};
  Json samples = Json::array();
  for (int k = 0; k <= 10; ++k) {
    const double t = 0.1 * k, half = 0.05 * k;
    Json s = {{"t", t},
              {"pose", {{"position", {0.0, 0.0, 0.8}}, {"quaternion", {std::cos(half), 0.0, 0.0, std::sin(half)}}}},
              {"q", {0.1 * k, -0.5, 1.0, 3.0, -0.5, 1.0}},
              {"qd", std::vector<double>(6, 0.0)},
              {"qdd", std::vector<double>(6, 0.0)},
              {"tau", std::vector<double>(6, 0.5)},
              {"contact_forces", {{{"finger", "a"}, {"force", {-1.0, 0.2, 2.0}}, {"normal", {-1.0, 0.0, 0.0}}},
                                  {{"finger", "b"}, {"force", {1.0, 0.0, 2.0}}}}},
              {"mu_T", 0.1 + 0.01 * k}};
    samples.push_back(s);
  }
  Json plan = {{"format", "regrasp-plan/1"},
               {"task", task},
               {"joint_names", joints},
               {"events", Json::array()},
               {"phases", {{{"t_start", 0.0}, {"t_end", 1.0}, {"fingers", {"a", "b"}},
                            {"contacts", {{0.1, 0.0, 0.0}, {-0.1, 0.0, 0.0}}},
                            {"weights", {1, 1, 1, 1, 1, 1}}}}},
               {"samples", samples},
               {"summary", {{"min_mu_T", 0.1}, {"mean_mu_T", 0.15}, {"planning_seconds", 0.0}}}};
  ASSERT_NO_THROW(regrasp::io::plan_from_json(plan));
  { std::ofstream(dir.file("spatial.json")) << plan.dump(); }
  // Its numbers only exercise the drawing code (not a verifiable plan), hence --no-verify.
  const std::string page = render(dir.file("spatial.json"), dir, "spatial.html", " --no-verify");
  for (const char* view : {"xz", "xy", "yz"}) {
    const std::string dom = dir.file(std::string("dom_") + view + ".html");
    ASSERT_EQ(run_chromium("file://" + page + "?step&view=" + view, "--dump-dom", dom, dir), 0);
    const std::string d = regrasp::test::read_text(dom);
    EXPECT_EQ(attr(d, "data-state"), "ended") << view;
    EXPECT_EQ(errors_box(d), "") << view;
  }
  const fs::path shots = fs::path(REGRASP_BINARY_DIR) / "tests" / "viewer";
  fs::create_directories(shots);
  const std::string png = (shots / "spatial_xz.png").string();
  ASSERT_EQ(run_chromium("file://" + page + "?t=0.5", "--screenshot=" + quote(png), dir.file("shot.log"), dir), 0);
  EXPECT_GT(regrasp::test::read_text(png).size(), 10000u);
}

// A plan with handover windows (the baton twirl as shipped): inside a window a sample has k + 1
// contact forces, and the page draws every one of them (the most it drew in one frame is the most
// a sample lists), without an error.
TEST(Viewer, HandoverWindowsDrawEveryContactForce) {
  TempDir dir;
  const std::string plan = dir.file("baton.plan.json");
  ASSERT_EQ(run_shell(kRegrasp + " plan " + quote(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json") + " -o " +
               quote(plan) + " > /dev/null"),
            0);
  const regrasp::Plan p = regrasp::io::read_plan_file(plan);
  std::size_t most = 0;
  for (const regrasp::PlanSample& s : p.samples) most = std::max(most, s.contact_forces.size());
  ASSERT_EQ(most, 3u);  // grasp_size 2, plus the regrasping or releasing finger
  const std::string page = render(plan, dir, "baton.html");
  const std::string dom = dir.file("dom.html");
  ASSERT_EQ(run_chromium("file://" + page + "?step", "--dump-dom", dom, dir), 0);
  const std::string d = regrasp::test::read_text(dom);
  EXPECT_EQ(attr(d, "data-state"), "ended");
  EXPECT_EQ(errors_box(d), "");
  EXPECT_EQ(attr(d, "data-max-forces"), std::to_string(most));
}

// The mu_T band (planner/mu_band.hpp, `regrasp replay --band`): the page draws one band polygon
// per phase, shows lo / hi in its readout and lists the phases' worst drops, without an error.
TEST(Viewer, DrawsTheMuTBand) {
  TempDir dir;
  const std::string page = render(kFixture, dir, "band.html", " --band --no-verify");
  const regrasp::Plan plan = regrasp::io::plan_from_json(embedded_plan(regrasp::test::read_text(page)));
  ASSERT_TRUE(plan.summary.mu_T_band);
  const std::string dom = dir.file("dom.html");
  ASSERT_EQ(run_chromium("file://" + page + "?t=0.5", "--dump-dom", dom, dir), 0);
  const std::string d = regrasp::test::read_text(dom);
  EXPECT_EQ(errors_box(d), "");
  EXPECT_EQ(attr(d, "data-band-phases"), std::to_string(plan.phases.size()));
  const std::string band = attr(d, "data-band");
  ASSERT_NE(band.find(','), std::string::npos) << band;
  const double lo = std::stod(band.substr(0, band.find(','))), hi = std::stod(band.substr(band.find(',') + 1));
  EXPECT_LE(lo, hi);
  EXPECT_NE(d.find("mu_T band per phase"), std::string::npos);
  EXPECT_NE(d.find(">mu_T band<"), std::string::npos);  // the readout row
  // (The fixture without a band draws none: HeadlessChromiumPlaysToTheEndWithoutErrors.)
}
