// Monte Carlo physics replay; see physics_trials.hpp.
#include "planner/physics_trials.hpp"
#include "planner/physics_internal.hpp"
#include "planner/physics_random.hpp"

#include "core/constants.hpp"
#include "core/io/atomic_write.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

namespace regrasp::planner {
namespace {


std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

struct Key {
  const char* name;
  double PerturbationRanges::*field;
  bool scale;  // a scale 1 + u: the range must stay below 1
};
constexpr Key kKeys[] = {{"friction", &PerturbationRanges::friction, true},
                         {"mass", &PerturbationRanges::mass, true},
                         {"inertia", &PerturbationRanges::inertia, true},
                         {"contact", &PerturbationRanges::contact, false},
                         {"start", &PerturbationRanges::start, false},
                         {"torque_noise", &PerturbationRanges::torque_noise, false}};

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("--perturb: " + what); }

// A trial's pose-error trace, and how bad it is for the ranking of the worst trials.
double badness(const TrialResult& t, const PhysicsReport& nominal) {
  const double pos = nominal.position_tolerance > 0.0 ? t.final_position_error / nominal.position_tolerance : 0.0;
  const double ang = nominal.angle_tolerance > 0.0 ? t.final_angle_error / nominal.angle_tolerance : 0.0;
  return std::max(pos, ang);
}

TrialResult run_trial(const Task& task, const Plan& plan, const PhysicsOptions& base, const TrialsOptions& to, int i,
                      int periods) {
  TrialResult t;
  t.index = i;
  t.seed = trial_seed(to.seed, i);
  t.drawn = draw_perturbation(to.ranges, t.seed, periods);
  PhysicsOptions o = base;
  o.perturbation = t.drawn;
  try {
    const PhysicsReport r = simulate_plan(task, plan, o);
    t.ok = r.ok();
    t.failures = r.failures;
    t.final_position_error = r.final_position_error;
    t.final_angle_error = r.final_angle_error;
    t.max_position_error = r.max_position_error;
    t.max_angle_error = r.max_angle_error;
    for (const PhysicsContact& c : r.contacts) t.max_slip = std::max(t.max_slip, c.max_slip);
    t.wall_seconds = r.wall_seconds;
    t.trace.reserve(r.trace.size());
    for (const PhysicsTraceSample& s : r.trace)
      t.trace.push_back({s.t, (s.pose.head<2>() - s.plan_pose.head<2>()).norm(), std::abs(s.pose.z() - s.plan_pose.z())});
  } catch (const std::exception& e) {
    t.ok = false;
    t.error = e.what();
    t.failures = {std::string("replay failed: ") + e.what()};
  }
  return t;
}

}  // namespace

PerturbationRanges parse_perturbation_ranges(const std::string& text) {
  PerturbationRanges r;
  std::vector<std::string> seen;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    item = trim(item);
    if (item.empty()) bad("empty item in '" + text + "' (expected key=value,key=value)");
    const auto eq = item.find('=');
    const std::string key = trim(item.substr(0, eq));
    const Key* k = nullptr;
    for (const Key& c : kKeys)
      if (key == c.name) k = &c;
    if (!k) bad("unknown key '" + key + "' (known: friction, mass, inertia, contact, start, torque_noise)");
    if (eq == std::string::npos) bad(key + ": no value (expected " + key + "=FRACTION)");
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) bad(key + ": given twice");
    seen.push_back(key);
    const std::string value = trim(item.substr(eq + 1));
    char* end = nullptr;
    const double v = value.empty() ? 0.0 : std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size()) bad(key + ": '" + value + "' is not a number");
    if (!std::isfinite(v)) bad(key + ": '" + value + "' is not a finite number");
    if (v < 0.0) bad(key + ": " + value + " must be >= 0 (a range +-value)");
    if (k->scale && v >= 1.0) bad(key + ": " + value + " must be < 1 (the scale 1 + u must stay > 0)");
    r.*(k->field) = v;
  }
  return r;
}

std::string format_perturbation_ranges(const PerturbationRanges& r) {
  std::string out;
  for (const Key& k : kKeys) out += (out.empty() ? "" : ",") + std::string(k.name) + "=" + fmt("%.6g", r.*(k.field));
  return out;
}

std::uint64_t trial_seed(std::uint64_t seed, int trial) {
  return splitmix64(seed + splitmix64(static_cast<std::uint64_t>(trial)));
}

PhysicsPerturbation draw_perturbation(const PerturbationRanges& ranges, std::uint64_t seed, int periods) {
  std::mt19937_64 rng(seed);
  const auto u = [&](double v) { return v * symmetric_unit(rng()); };
  PhysicsPerturbation p;
  p.friction = u(ranges.friction);
  p.mass = u(ranges.mass);
  p.inertia = u(ranges.inertia);
  const double x = u(ranges.start), y = u(ranges.start), phi = u(2.0 * ranges.start);
  p.start = Eigen::Vector3d(x, y, phi);
  p.torque_noise_seed = rng();
  p.torque_noise = ranges.torque_noise;
  for (int i = 0; i < periods; ++i) p.contact_offset.push_back(u(ranges.contact));
  return p;
}

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const double rank = q / 100.0 * static_cast<double>(v.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(std::floor(rank));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (rank - static_cast<double>(lo)) * (v[hi] - v[lo]);
  };
  p.p50 = at(50.0);
  p.p90 = at(90.0);
  p.p99 = at(99.0);
  p.max = v.back();
  return p;
}

TrialsReport run_physics_trials(const Plan& plan, const PhysicsOptions& base, const TrialsOptions& to) {
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  if (to.trials < 1) throw PhysicsError("physics trials: the number of trials must be >= 1");
  TrialsReport rep;
  rep.options = to;
  const Task task = detail::parse_plan_task(plan);  // once: every replay is of this task
  PhysicsOptions nominal = base;
  nominal.perturbation = PhysicsPerturbation{};
  rep.nominal = simulate_plan(task, plan, nominal);
  const int periods = static_cast<int>(rep.nominal.contacts.size());

  int threads = to.threads > 0 ? to.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, to.trials);
  rep.options.threads = threads;
  rep.trials.resize(static_cast<std::size_t>(to.trials));
  std::atomic<int> next{0};
  std::mutex progress_mutex;
  int done = 0;
  auto worker = [&] {
    for (int i; (i = next.fetch_add(1)) < to.trials;) {
      rep.trials[static_cast<std::size_t>(i)] = run_trial(task, plan, base, to, i, periods);
      if (to.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        to.progress(++done, to.trials);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(worker);
  worker();
  for (std::thread& th : pool) th.join();

  std::vector<double> pos, ang, slip;
  for (const TrialResult& t : rep.trials) {
    rep.passed += t.ok ? 1 : 0;
    if (!t.error.empty()) continue;  // no figures
    pos.push_back(t.final_position_error);
    ang.push_back(t.final_angle_error);
    slip.push_back(t.max_slip);
  }
  rep.success_rate = static_cast<double>(rep.passed) / to.trials;
  rep.final_position_error = percentiles(pos);
  rep.final_angle_error = percentiles(ang);
  rep.max_slip = percentiles(slip);

  std::vector<int> order(rep.trials.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const TrialResult &x = rep.trials[a], &y = rep.trials[b];
    if (x.failures.size() != y.failures.size()) return x.failures.size() > y.failures.size();
    return badness(x, rep.nominal) > badness(y, rep.nominal);
  });
  order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(std::max(to.worst_traces, 0))));
  rep.worst = order;
  for (TrialResult& t : rep.trials)
    if (std::find(order.begin(), order.end(), t.index) == order.end()) std::vector<TrialTracePoint>().swap(t.trace);
  rep.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  return rep;
}

nlohmann::json trials_report_to_json(const TrialsReport& r) {
  using nlohmann::json;
  const auto pct = [](const Percentiles& p, double scale) {
    return json{{"p50", p.p50 * scale}, {"p90", p.p90 * scale}, {"p99", p.p99 * scale}, {"max", p.max * scale}};
  };
  const double to_deg = 180.0 / kPi;
  const PerturbationRanges& g = r.options.ranges;
  json j;
  j["format"] = "regrasp-physics-trials/1";
  j["trials"] = r.options.trials;
  j["seed"] = r.options.seed;
  j["threads"] = r.options.threads;
  j["wall_seconds"] = r.wall_seconds;
  j["perturbation"] = {{"spec", format_perturbation_ranges(g)},
                       {"distribution", "uniform in [-value, value)"},
                       {"friction", g.friction},
                       {"mass", g.mass},
                       {"inertia", g.inertia},
                       {"contact", g.contact},
                       {"start", g.start},
                       {"torque_noise", g.torque_noise}};
  j["object_length"] = r.nominal.object_length;
  j["tolerances"] = {{"position", r.nominal.position_tolerance},
                     {"angle_deg", r.nominal.angle_tolerance * to_deg},
                     {"slip", r.nominal.slip_tolerance}};
  j["nominal"] = {{"ok", r.nominal.ok()},
                  {"failures", r.nominal.failures},
                  {"final_position_error", r.nominal.final_position_error},
                  {"final_angle_error_deg", r.nominal.final_angle_error * to_deg}};
  j["min_success"] = r.options.min_success;
  j["passed"] = r.passed;
  j["success_rate"] = r.success_rate;
  j["meets_min_success"] = r.passed_threshold();
  j["percentiles"] = {{"final_position_error", pct(r.final_position_error, 1.0)},
                      {"final_angle_error_deg", pct(r.final_angle_error, to_deg)},
                      {"max_slip", pct(r.max_slip, 1.0)}};
  json failed = json::array(), list = json::array(), worst = json::array();
  for (const TrialResult& t : r.trials) {
    if (!t.ok)
      failed.push_back({{"index", t.index}, {"seed", t.seed}, {"first_failure", t.failures.empty() ? "" : t.failures.front()}});
    const PhysicsPerturbation& p = t.drawn;
    list.push_back({{"index", t.index},
                    {"seed", t.seed},
                    {"ok", t.ok},
                    {"failures", t.failures},
                    {"final_position_error", t.final_position_error},
                    {"final_angle_error_deg", t.final_angle_error * to_deg},
                    {"max_position_error", t.max_position_error},
                    {"max_angle_error_deg", t.max_angle_error * to_deg},
                    {"max_slip", t.max_slip},
                    {"wall_seconds", t.wall_seconds},
                    {"drawn",
                     {{"friction", p.friction},
                      {"mass", p.mass},
                      {"inertia", p.inertia},
                      {"start", {p.start.x(), p.start.y(), p.start.z()}},
                      {"contact_offset", p.contact_offset},
                      {"torque_noise", p.torque_noise},
                      {"torque_noise_seed", p.torque_noise_seed}}}});
  }
  for (int i : r.worst) {
    const TrialResult& t = r.trials[static_cast<std::size_t>(i)];
    json trace = json::array();
    for (const TrialTracePoint& s : t.trace) trace.push_back({s.t, s.position_error, s.angle_error * to_deg});
    worst.push_back({{"index", t.index}, {"ok", t.ok}, {"trace", trace}});
  }
  j["failed"] = failed;
  j["trial_results"] = list;
  // The worst trials' pose error against the plan at the plan's samples: [t, position error (m),
  // angle error (deg)].
  j["worst"] = worst;
  io::check_finite(j);
  return j;
}

std::string format_trials_report(const TrialsReport& r) {
  std::ostringstream o;
  const double to_deg = 180.0 / kPi;
  o << "physics trials: " << r.options.trials << " trials, seed " << r.options.seed << ", perturb "
    << format_perturbation_ranges(r.options.ranges) << "\n";
  o << "  passed " << r.passed << " / " << r.options.trials << " = " << fmt("%.1f", 100.0 * r.success_rate)
    << " %  (min-success " << fmt("%.3g", 100.0 * r.options.min_success) << " %; nominal "
    << (r.nominal.ok() ? "passes" : "fails") << ")\n";
  const auto row = [&](const char* name, const Percentiles& p, double scale, const char* unit, double tol) {
    char line[200];
    std::snprintf(line, sizeof line, "  %-22s p50 %-9.3g p90 %-9.3g p99 %-9.3g max %-9.3g %s (tolerance %.3g)\n", name,
                  p.p50 * scale, p.p90 * scale, p.p99 * scale, p.max * scale, unit, tol * scale);
    o << line;
  };
  row("final position error", r.final_position_error, 1e3, "mm", r.nominal.position_tolerance);
  row("final angle error", r.final_angle_error, to_deg, "deg", r.nominal.angle_tolerance);
  row("max slip", r.max_slip, 1e3, "mm", r.nominal.slip_tolerance);
  int shown = 0;
  const int failed = r.options.trials - r.passed;
  for (const TrialResult& t : r.trials) {
    if (t.ok || shown >= 5) continue;
    o << "  failed trial " << t.index << " (seed " << t.seed << "): " << (t.failures.empty() ? "" : t.failures.front())
      << "\n";
    ++shown;
  }
  if (failed > shown) o << "  ... and " << failed - shown << " more failed trials\n";
  o << "  " << r.options.threads << " threads, " << fmt("%.3g", r.wall_seconds) << " s wall\n";
  return o.str();
}

}  // namespace regrasp::planner
