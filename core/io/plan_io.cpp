// Plan file reader and writer (FORMATS.md "Plan file"; field list in core/plan.hpp).
#include "core/io/plan_io.hpp"

#include "core/io/atomic_write.hpp"
#include "core/io/json_numbers.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace regrasp::io {
namespace {

// A unit vector read from a file may be off by rounding; 1e-6 matches FORMATS.md's tolerance for
// points on the boundary.
constexpr double kUnitTolerance = 1e-6;

std::string quote_name(const std::string& s) { return "\"" + s + "\""; }

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

double unit_interval(const Node& n) {
  const double v = n.number();
  if (v < 0.0 || v > 1.0) n.fail("expected a number in [0, 1], found " + brief(n.value()));
  return v;
}

std::string finger_name(const Node& n, const std::vector<std::string>& fingers) {
  const std::string s = n.string();
  if (std::find(fingers.begin(), fingers.end(), s) == fingers.end())
    n.fail("expected a finger of joint_names (" + join(fingers) + "), found " + quote_name(s));
  return s;
}

// An array of distinct finger names.
std::vector<std::string> finger_list(const Node& n, const std::vector<std::string>& fingers) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const Node e = n.at(i);
    const std::string s = finger_name(e, fingers);
    if (std::find(out.begin(), out.end(), s) != out.end()) e.fail("finger " + quote_name(s) + " listed twice");
    out.push_back(s);
  }
  return out;
}

Eigen::VectorXd unit_vector(const Node& n, std::size_t size) {
  Eigen::VectorXd v = n.vector(size);
  if (std::abs(v.norm() - 1.0) > kUnitTolerance)
    n.fail("expected a unit vector (norm within 1e-6 of 1), found norm " + std::to_string(v.norm()));
  return v;
}

// band_issues / phases[].mu_T_band.issues: {off_face, unreachable, singular, joint_limit,
// not_holding}, each optional (0 when missing), a count.
PlanBandIssues read_band_issues(const Node& n) {
  n.allow_only({"off_face", "unreachable", "singular", "joint_limit", "not_holding"});
  PlanBandIssues b;
  const auto get = [&](const char* key, int& out) {
    if (auto v = n.find(key)) out = static_cast<int>(v->count());
  };
  get("off_face", b.off_face);
  get("unreachable", b.unreachable);
  get("singular", b.singular);
  get("joint_limit", b.joint_limit);
  get("not_holding", b.not_holding);
  return b;
}

PlanPhaseBand read_phase_band(const Node& n) {
  n.allow_only({"lo", "hi", "worst_ratio", "t_worst", "samples", "combinations", "refined", "min_holding_margin",
                "issues"});
  PlanPhaseBand b;
  b.lo = unit_interval(n.get("lo"));
  b.hi = unit_interval(n.get("hi"));
  if (b.hi < b.lo) n.get("hi").fail("expected a number >= lo (" + brief(n.get("lo").value()) + "), found " + brief(n.get("hi").value()));
  b.worst_ratio = unit_interval(n.get("worst_ratio"));
  b.t_worst = n.get("t_worst").non_negative();
  b.samples = static_cast<int>(n.get("samples").count());
  const Node comb = n.get("combinations");
  b.combinations = static_cast<int>(comb.count());
  if (b.combinations < 1) comb.fail("expected a count >= 1, found " + brief(comb.value()));
  if (auto v = n.find("refined")) b.refined = static_cast<int>(v->count());
  b.min_holding_margin = n.get("min_holding_margin").number();
  if (auto v = n.find("issues")) b.issues = read_band_issues(*v);
  return b;
}

PlanBandSettings read_band_settings(const Node& n) {
  n.allow_only({"delta", "friction_fraction", "grid", "every", "seconds", "refine"});
  PlanBandSettings b;
  b.delta = n.get("delta").non_negative();
  const Node ff = n.get("friction_fraction");
  b.friction_fraction = ff.non_negative();
  if (!(b.friction_fraction < 1.0)) ff.fail("expected a fraction in [0, 1), found " + brief(ff.value()));
  const Node grid = n.get("grid");
  b.grid = grid.integer();
  if (b.grid < 3 || b.grid % 2 == 0) grid.fail("expected an odd integer >= 3, found " + brief(grid.value()));
  const Node every = n.get("every");
  b.every = every.integer();
  if (b.every < 1) every.fail("expected an integer >= 1, found " + brief(every.value()));
  b.seconds = n.get("seconds").non_negative();
  if (auto v = n.find("refine")) b.refine = v->boolean();
  return b;
}

Json band_issues_json(const PlanBandIssues& b) {
  Json j = Json::object();
  if (b.off_face) j["off_face"] = b.off_face;
  if (b.unreachable) j["unreachable"] = b.unreachable;
  if (b.singular) j["singular"] = b.singular;
  if (b.joint_limit) j["joint_limit"] = b.joint_limit;
  if (b.not_holding) j["not_holding"] = b.not_holding;
  return j;
}

PlanPose read_pose(const Node& n, int dimension) {
  PlanPose pose;
  if (dimension == 2) {
    const Eigen::VectorXd x = n.vector(3);  // [x, y, phi]
    pose.position = Eigen::Vector3d(x[0], x[1], 0.0);
    pose.phi = x[2];
  } else {
    n.allow_only({"position", "quaternion"});
    pose.position = n.get("position").vector(3);
    pose.quaternion = unit_vector(n.get("quaternion"), 4);
  }
  return pose;
}

// task.dimension and the joint names implied by task.hand.fingers, where the task has them.
// The task itself is validated by the task reader (core/io/scene_io); here only what the plan's
// own checks depend on is read.
int task_dimension(const Node& task) {
  auto d = task.find("dimension");
  if (!d) return 2;
  const int v = d->integer();
  if (v != 2 && v != 3) d->fail("expected 2 or 3, found " + brief(d->value()));
  return v;
}

std::optional<std::vector<std::string>> task_joint_names(const Node& task, int dimension) {
  auto hand = task.find("hand");
  if (!hand || !hand->value().is_object()) return std::nullopt;
  auto fingers = hand->find("fingers");
  if (!fingers || !fingers->value().is_array()) return std::nullopt;
  std::vector<std::string> names;
  std::vector<int> dofs;
  for (std::size_t i = 0; i < fingers->size(); ++i) {
    const Node f = fingers->at(i);
    if (!f.value().is_object() || !f.has("name")) return std::nullopt;
    names.push_back(f.get("name").string());
    int n = dimension == 2 ? 2 : 3;  // FORMATS.md: planar fingers 2 links, spatial 3 joints
    if (dimension == 3 && f.has("joints") && f.get("joints").value().is_array())
      n = static_cast<int>(f.get("joints").size());
    dofs.push_back(n);
  }
  return plan_joint_names(names, dofs);
}

PlanEvent read_event(const Node& n, const Plan& p, const std::vector<std::string>& fingers) {
  n.allow_only({"t", "phi_deg", "release", "regrasp", "contact", "mu_T_before", "mu_T_after", "t_contact",
                "t_release", "inserted"});
  PlanEvent e;
  e.t = n.get("t").non_negative();
  e.phi_deg = n.get("phi_deg").number();
  e.release = finger_name(n.get("release"), fingers);
  e.regrasp = finger_name(n.get("regrasp"), fingers);
  if (e.release == e.regrasp)
    n.get("regrasp").fail("expected a finger other than the released one, found " + quote_name(e.regrasp));
  e.contact = n.get("contact").vector(static_cast<std::size_t>(p.dimension));
  e.mu_T_before = unit_interval(n.get("mu_T_before"));
  e.mu_T_after = unit_interval(n.get("mu_T_after"));
  // The handover window (core/plan.hpp): both or neither, around t.
  const auto tc = n.find("t_contact"), tr = n.find("t_release");
  if (tc && !tr) tc->fail("expected t_release with t_contact (a handover window has both ends), found none");
  if (tr && !tc) tr->fail("expected t_contact with t_release (a handover window has both ends), found none");
  if (tc) {
    e.t_contact = tc->non_negative();
    if (*e.t_contact > e.t)
      tc->fail("expected a time <= the event's t (" + brief(n.get("t").value()) + "), found " + brief(tc->value()));
    e.t_release = tr->number();
    if (*e.t_release < e.t)
      tr->fail("expected a time >= the event's t (" + brief(n.get("t").value()) + "), found " + brief(tr->value()));
  }
  if (auto ins = n.find("inserted")) e.inserted = ins->boolean();
  return e;
}

PlanPhase read_phase(const Node& n, const Plan& p, const std::vector<std::string>& fingers) {
  n.allow_only({"t_start", "t_end", "fingers", "contacts", "weights", "mu_T_band"});
  PlanPhase ph;
  ph.t_start = n.get("t_start").non_negative();
  const Node t_end = n.get("t_end");
  ph.t_end = t_end.number();
  if (!(ph.t_end > ph.t_start))
    t_end.fail("expected a time > t_start (" + brief(n.get("t_start").value()) + "), found " +
               brief(t_end.value()));
  const Node fl = n.get("fingers");
  ph.fingers = finger_list(fl, fingers);
  if (ph.fingers.empty()) fl.fail("expected at least one finger in contact, found none");
  const Node contacts = n.get("contacts");
  contacts.expect_size(ph.fingers.size());
  for (std::size_t i = 0; i < contacts.size(); ++i)
    ph.contacts.push_back(contacts.at(i).vector(static_cast<std::size_t>(p.dimension)));
  const Node w = n.get("weights");
  ph.weights = w.vector(static_cast<std::size_t>(p.pose_dim()));
  for (std::size_t i = 0; i < w.size(); ++i) w.at(i).positive();  // FORMATS.md: all > 0
  if (auto b = n.find("mu_T_band")) ph.mu_T_band = read_phase_band(*b);
  return ph;
}

PlanSample read_sample(const Node& n, const Plan& p, const std::vector<std::string>& fingers) {
  n.allow_only({"t", "pose", "q", "qd", "qdd", "tau", "contact_forces", "mu_T", "mu_T_normalised", "transit",
                "mu_T_band", "band_issues"});
  PlanSample s;
  const std::size_t nj = p.joint_names.size();
  const auto dim = static_cast<std::size_t>(p.dimension);
  s.t = n.get("t").non_negative();
  s.pose = read_pose(n.get("pose"), p.dimension);
  s.q = n.get("q").vector(nj);
  s.qd = n.get("qd").vector(nj);
  s.qdd = n.get("qdd").vector(nj);
  s.tau = n.get("tau").vector(nj);
  const Node cf = n.get("contact_forces");
  std::vector<std::string> in_contact;
  for (std::size_t i = 0; i < cf.size(); ++i) {
    const Node c = cf.at(i);
    c.allow_only({"finger", "force", "normal"});
    PlanContactForce f;
    const Node fn = c.get("finger");
    f.finger = finger_name(fn, fingers);
    if (std::find(in_contact.begin(), in_contact.end(), f.finger) != in_contact.end())
      fn.fail("finger " + quote_name(f.finger) + " listed twice");
    in_contact.push_back(f.finger);
    f.force = c.get("force").vector(dim);
    if (auto nrm = c.find("normal")) f.normal = unit_vector(*nrm, dim);
    s.contact_forces.push_back(std::move(f));
  }
  s.mu_T = unit_interval(n.get("mu_T"));
  if (auto m = n.find("mu_T_normalised")) s.mu_T_normalised = unit_interval(*m);
  if (auto tr = n.find("transit")) {
    s.transit = finger_list(*tr, fingers);
    for (std::size_t i = 0; i < s.transit->size(); ++i)
      if (std::find(in_contact.begin(), in_contact.end(), (*s.transit)[i]) != in_contact.end())
        tr->at(i).fail("finger " + quote_name((*s.transit)[i]) +
                       " is in contact_forces, so it cannot be in transit");
  }
  if (auto b = n.find("mu_T_band")) {
    // lo <= hi. That the band holds the sample's mu_T is the planner's promise, not checked here:
    // a plan whose mu_T was edited reads and fails the verifier's mu_T check instead.
    b->expect_size(2);
    const double lo = unit_interval(b->at(0)), hi = unit_interval(b->at(1));
    if (hi < lo) b->at(1).fail("expected a number >= lo (" + brief(b->at(0).value()) + "), found " + brief(b->at(1).value()));
    s.mu_T_band = Eigen::Vector2d(lo, hi);
  }
  if (auto bi = n.find("band_issues")) {
    if (!s.mu_T_band) bi->fail("expected mu_T_band with band_issues, found none");
    s.band_issues = read_band_issues(*bi);
  }
  return s;
}

PlanSummary read_summary(const Node& n) {
  n.allow_only({"min_mu_T", "mean_mu_T", "planning_seconds", "regrasps", "duration",
                "sample_rate", "status", "planner", "mu_T_band"});
  PlanSummary s;
  s.min_mu_T = unit_interval(n.get("min_mu_T"));
  s.mean_mu_T = unit_interval(n.get("mean_mu_T"));
  s.planning_seconds = n.get("planning_seconds").non_negative();
  if (auto v = n.find("regrasps")) s.regrasps = static_cast<int>(v->count());
  if (auto v = n.find("duration")) s.duration = v->positive();
  if (auto v = n.find("sample_rate")) s.sample_rate = v->positive();
  if (auto v = n.find("status")) s.status = v->string();
  if (auto v = n.find("planner")) {
    v->expect_object();
    s.planner = v->value();
  }
  if (auto v = n.find("mu_T_band")) s.mu_T_band = read_band_settings(*v);
  return s;
}

Json vec_json(const Eigen::VectorXd& v) { return numbers_json(v); }

Json pose_json(const PlanPose& pose, int dimension) {
  if (dimension == 2) return Json::array({pose.position.x(), pose.position.y(), pose.phi});
  return Json{{"position", vec_json(pose.position)}, {"quaternion", vec_json(pose.quaternion)}};
}

}  // namespace

Plan plan_from_json(const Json& doc, const std::string& root_path) {
  const Node n(doc, root_path);
  n.allow_only({"format", "task", "joint_names", "events", "phases", "samples", "summary"});
  Plan p;
  const Node fmt = n.get("format");
  p.format = fmt.string();
  if (p.format != kPlanFormat)
    fmt.fail(std::string("expected \"") + kPlanFormat + "\", found " + brief(fmt.value()));

  const Node task = n.get("task");
  task.expect_object();
  p.task = task.value();
  p.dimension = task_dimension(task);

  const Node jn = n.get("joint_names");
  if (jn.size() == 0) jn.fail("expected at least one joint name, found an empty array");
  for (std::size_t i = 0; i < jn.size(); ++i) {
    const Node e = jn.at(i);
    const std::string s = e.string();
    if (s.empty()) e.fail("expected a non-empty joint name");
    if (std::find(p.joint_names.begin(), p.joint_names.end(), s) != p.joint_names.end())
      e.fail("joint name " + quote_name(s) + " listed twice");
    p.joint_names.push_back(s);
  }
  if (auto expected = task_joint_names(task, p.dimension)) {
    if (*expected != p.joint_names)
      jn.fail("expected the hand's joints in hand order [" + join(*expected) + "], found [" +
              join(p.joint_names) + "]");
  }
  const std::vector<std::string> fingers = p.finger_names();

  const Node events = n.get("events");
  for (std::size_t i = 0; i < events.size(); ++i) {
    p.events.push_back(read_event(events.at(i), p, fingers));
    if (i > 0 && !(p.events[i].t > p.events[i - 1].t))
      events.at(i).get("t").fail("expected a time > the previous event's (" +
                                 brief(events.at(i - 1).get("t").value()) + "), found " +
                                 brief(events.at(i).get("t").value()));
    if (i > 0 && p.events[i].window_start() < p.events[i - 1].window_end()) {
      const Node ev = events.at(i);
      const Node where = ev.has("t_contact") ? ev.get("t_contact") : ev.get("t");
      where.fail("expected the handover window to start at or after the previous event's window ends (" +
                 brief(events.at(i - 1).get(events.at(i - 1).has("t_release") ? "t_release" : "t").value()) +
                 "), found " + brief(where.value()));
    }
  }

  const Node phases = n.get("phases");
  if (phases.size() == 0) phases.fail("expected at least one phase, found an empty array");
  for (std::size_t i = 0; i < phases.size(); ++i) {
    p.phases.push_back(read_phase(phases.at(i), p, fingers));
    if (i > 0 && p.phases[i].t_start < p.phases[i - 1].t_end)
      phases.at(i).get("t_start").fail("expected a time >= the previous phase's t_end (" +
                                       brief(phases.at(i - 1).get("t_end").value()) +
                                       "), found " + brief(phases.at(i).get("t_start").value()));
  }

  const Node samples = n.get("samples");
  if (samples.size() == 0) samples.fail("expected at least one sample, found an empty array");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    p.samples.push_back(read_sample(samples.at(i), p, fingers));
    if (i == 0) continue;
    const double t = p.samples[i].t, prev = p.samples[i - 1].t;
    const Node tn = samples.at(i).get("t");
    if (!(t > prev))
      tn.fail("expected a time > the previous sample's (" + brief(samples.at(i - 1).get("t").value()) +
              "), found " + brief(tn.value()));
    if (i >= 2) {
      // FORMATS.md: samples "at a fixed rate".
      const double dt0 = p.samples[1].t - p.samples[0].t;
      if (std::abs((t - prev) - dt0) > kSampleRateTolerance)
        tn.fail("expected a fixed sample rate (dt = " + std::to_string(dt0) + " s), found dt = " +
                std::to_string(t - prev) + " s");
    }
  }

  // During [t_start, t_end) a phase's fingers hold the object (the last phase is closed): a
  // sample no phase covers (within the sample-rate tolerance) has no holding fingers. Phases and
  // samples are both in time order here, so one pass suffices.
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.samples.size(); ++i) {
    const double t = p.samples[i].t;
    while (k + 1 < p.phases.size() && t >= p.phases[k].t_end) ++k;
    const PlanPhase& ph = p.phases[k];
    const bool last = k + 1 == p.phases.size();
    if (t >= ph.t_start - kSampleRateTolerance && (last ? t <= ph.t_end + kSampleRateTolerance : t < ph.t_end))
      continue;
    const Node tn = samples.at(i).get("t");
    const auto at = [&](std::size_t j, const char* key) { return brief(phases.at(j).get(key).value()); };
    const std::string label = "phases[" + std::to_string(k) + "]";
    std::string why;
    if (t < ph.t_start && k == 0) why = label + " starts at " + at(k, "t_start");
    else if (t < ph.t_start) why = "phases[" + std::to_string(k - 1) + "] ends at " + at(k - 1, "t_end") + ", " + label + " starts at " + at(k, "t_start");
    else why = "the last phase, " + label + ", ends at " + at(k, "t_end");
    tn.fail("no phase covers t = " + brief(tn.value()) + " (" + why + ")");
  }

  p.summary = read_summary(n.get("summary"));
  // A band means nothing without its delta: samples or phases that carry one need the settings.
  if (!p.summary.mu_T_band) {
    for (std::size_t i = 0; i < p.samples.size(); ++i)
      if (p.samples[i].mu_T_band)
        samples.at(i).get("mu_T_band").fail("expected summary.mu_T_band (the band's delta and friction) with a band, found none");
    for (std::size_t i = 0; i < p.phases.size(); ++i)
      if (p.phases[i].mu_T_band)
        phases.at(i).get("mu_T_band").fail("expected summary.mu_T_band (the band's delta and friction) with a band, found none");
  }
  return p;
}

Plan read_plan_file(const std::string& filename) { return plan_from_json(read_file_strict(filename)); }

Json plan_to_json(const Plan& p) {
  const int task_dim = p.task.is_object() && p.task.contains("dimension") &&
                               p.task["dimension"].is_number_integer()
                           ? p.task["dimension"].get<int>()
                           : 2;
  if (p.dimension != task_dim)
    throw OutputError("plan dimension " + std::to_string(p.dimension) +
                      " does not match the embedded task's dimension " + std::to_string(task_dim),
                      "task.dimension");
  Json doc;
  doc["format"] = p.format;
  doc["task"] = p.task;
  doc["joint_names"] = p.joint_names;
  Json events = Json::array();
  for (const auto& e : p.events) {
    Json ev = {{"t", e.t},
               {"phi_deg", e.phi_deg},
               {"release", e.release},
               {"regrasp", e.regrasp},
               {"contact", vec_json(e.contact)},
               {"mu_T_before", e.mu_T_before},
               {"mu_T_after", e.mu_T_after}};
    if (e.t_contact) ev["t_contact"] = *e.t_contact;
    if (e.t_release) ev["t_release"] = *e.t_release;
    if (e.inserted) ev["inserted"] = *e.inserted;
    events.push_back(std::move(ev));
  }
  doc["events"] = std::move(events);
  Json phases = Json::array();
  for (const auto& ph : p.phases) {
    Json contacts = Json::array();
    for (const auto& c : ph.contacts) contacts.push_back(vec_json(c));
    phases.push_back({{"t_start", ph.t_start},
                      {"t_end", ph.t_end},
                      {"fingers", ph.fingers},
                      {"contacts", std::move(contacts)},
                      {"weights", vec_json(ph.weights)}});
    if (ph.mu_T_band) {
      const PlanPhaseBand& b = *ph.mu_T_band;
      Json jb = {{"lo", b.lo},
                 {"hi", b.hi},
                 {"worst_ratio", b.worst_ratio},
                 {"t_worst", b.t_worst},
                 {"samples", b.samples},
                 {"combinations", b.combinations},
                 {"min_holding_margin", b.min_holding_margin}};
      if (b.refined) jb["refined"] = b.refined;
      if (b.issues.any()) jb["issues"] = band_issues_json(b.issues);
      phases.back()["mu_T_band"] = std::move(jb);
    }
  }
  doc["phases"] = std::move(phases);
  Json samples = Json::array();
  for (const auto& s : p.samples) {
    Json forces = Json::array();
    for (const auto& f : s.contact_forces) {
      Json c = {{"finger", f.finger}, {"force", vec_json(f.force)}};
      if (f.normal) c["normal"] = vec_json(*f.normal);
      forces.push_back(std::move(c));
    }
    Json js = {{"t", s.t},
               {"pose", pose_json(s.pose, p.dimension)},
               {"q", vec_json(s.q)},
               {"qd", vec_json(s.qd)},
               {"qdd", vec_json(s.qdd)},
               {"tau", vec_json(s.tau)},
               {"contact_forces", std::move(forces)},
               {"mu_T", s.mu_T}};
    if (s.mu_T_normalised) js["mu_T_normalised"] = *s.mu_T_normalised;
    if (s.transit) js["transit"] = *s.transit;
    if (s.mu_T_band) js["mu_T_band"] = Json::array({(*s.mu_T_band)[0], (*s.mu_T_band)[1]});
    if (s.band_issues && s.band_issues->any()) js["band_issues"] = band_issues_json(*s.band_issues);
    samples.push_back(std::move(js));
  }
  doc["samples"] = std::move(samples);
  Json summary = {{"min_mu_T", p.summary.min_mu_T},
                  {"mean_mu_T", p.summary.mean_mu_T},
                  {"planning_seconds", p.summary.planning_seconds}};
  if (p.summary.regrasps) summary["regrasps"] = *p.summary.regrasps;
  if (p.summary.duration) summary["duration"] = *p.summary.duration;
  if (p.summary.sample_rate) summary["sample_rate"] = *p.summary.sample_rate;
  if (p.summary.status) summary["status"] = *p.summary.status;
  if (p.summary.planner) summary["planner"] = *p.summary.planner;
  if (p.summary.mu_T_band) {
    const PlanBandSettings& b = *p.summary.mu_T_band;
    summary["mu_T_band"] = {{"delta", b.delta},
                            {"friction_fraction", b.friction_fraction},
                            {"grid", b.grid},
                            {"every", b.every},
                            {"seconds", b.seconds},
                            {"refine", b.refine}};
  }
  doc["summary"] = std::move(summary);
  check_finite(doc);  // FORMATS.md: no NaN or infinity anywhere; the writer refuses to write one
  return doc;
}

void validate_plan(const Plan& plan) { plan_from_json(plan_to_json(plan)); }

void write_plan_file(const Plan& plan, const std::string& filename) {
  const Json doc = plan_to_json(plan);
  plan_from_json(doc);  // the file must be one the reader accepts
  write_file_atomic(filename, dump_json_checked(doc, 1));
}

}  // namespace regrasp::io
