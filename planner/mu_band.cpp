// The mu_T band under contact-placement errors (see mu_band.hpp).
#include "planner/mu_band.hpp"

#include "core/shape.hpp"
#include "planner/grasp_check.hpp"
#include "planner/schedule.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace regrasp::planner {
namespace {

std::string num(double v, const char* f = "%g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// The grid's moved contacts, computed once per plan phase: point j of contact i is
// offsets[j] along the boundary from contact i, or off its face.
struct MovedContacts {
  const PlanarShape* shape = nullptr;
  std::vector<double> s0;                    // arc length of each planned contact
  std::vector<double> offsets;               // d_j, the middle one exactly 0
  std::vector<std::vector<Vec3>> points;     // [contact][j]
  std::vector<std::vector<bool>> on_face;    // [contact][j]
};

MovedContacts move_contacts(const PlanarShape& shape, const std::vector<Contact>& contacts, double delta, int grid) {
  MovedContacts m;
  m.shape = &shape;
  const int mid = (grid - 1) / 2;
  for (int j = 0; j < grid; ++j) m.offsets.push_back(j == mid ? 0.0 : delta * (static_cast<double>(j - mid) / mid));
  for (const Contact& c : contacts) {
    const double s0 = shape.project(c.p_OC.head<2>());
    const int face = shape.face_index_at(s0);
    m.s0.push_back(s0);
    std::vector<Vec3> pts;
    std::vector<bool> ok;
    for (int j = 0; j < grid; ++j) {
      if (m.offsets[static_cast<std::size_t>(j)] == 0.0) {  // the planned point itself, not its projection
        pts.push_back(c.p_OC);
        ok.push_back(true);
        continue;
      }
      const double s = s0 + m.offsets[static_cast<std::size_t>(j)];
      const Vec2 p = shape.eval(s).p;
      pts.emplace_back(p.x(), p.y(), 0.0);
      ok.push_back(shape.face_index_at(s) == face);
    }
    m.points.push_back(std::move(pts));
    m.on_face.push_back(std::move(ok));
  }
  return m;
}

int combinations_of(int grid, int k) {
  long long n = 1;
  for (int i = 0; i < k; ++i) {
    n *= grid;
    if (n > kMaxBandCombinations)
      throw std::invalid_argument("grid: " + std::to_string(grid) + " offsets for each of " + std::to_string(k) +
                                  " contacts exceed " + std::to_string(kMaxBandCombinations) + " grasps per sample");
  }
  return static_cast<int>(n);
}

// The band of one grasp over the moved contacts `m`. Throws std::runtime_error when the unmoved
// grasp cannot be evaluated.
GraspBand band_of(GraspChecker& checker, const MovedContacts& m, const Pose& pose, const std::vector<Contact>& contacts,
                  const Eigen::VectorXd& weights, const Eigen::VectorXd& acceleration, const BandOptions& options) {
  const int k = static_cast<int>(contacts.size());
  const int grid = static_cast<int>(m.offsets.size());
  const int mid = (grid - 1) / 2;
  GraspBand b;
  b.combinations = combinations_of(grid, k);
  b.lo = std::numeric_limits<double>::infinity();
  b.hi = -std::numeric_limits<double>::infinity();
  b.min_holding_margin = std::numeric_limits<double>::infinity();
  FeasibilityOptions fo;
  fo.friction_margin = options.friction_fraction;
  fo.mass_margin = 0.0;
  fo.holding_margin = 0.0;
  fo.check_collisions = false;
  fo.check_force_closure = false;
  if (acceleration.size() == 3) fo.object_acceleration = acceleration;
  std::vector<Contact> moved = contacts;
  std::vector<int> digit(static_cast<std::size_t>(k), 0);
  std::vector<double> d(static_cast<std::size_t>(k), 0.0);  // the offsets of one combination
  std::vector<double> value(static_cast<std::size_t>(b.combinations), std::numeric_limits<double>::quiet_NaN());
  bool nominal_done = false;
  // One evaluated grasp: its issues, margin and mu_T into the band.
  const auto take = [&](const GraspCheck& r, const std::vector<double>& at) {
    if (r.failure == GraspFailure::JointLimit) ++b.issues.joint_limit;
    if (!(r.holding_margin >= 0.0)) ++b.issues.not_holding;
    b.min_holding_margin = std::min(b.min_holding_margin, r.holding_margin);
    if (r.mu_T < b.lo) {
      b.lo = r.mu_T;
      b.lo_offsets = at;
    }
    if (r.mu_T > b.hi) {
      b.hi = r.mu_T;
      b.hi_offsets = at;
    }
  };
  for (int idx = 0; idx < b.combinations; ++idx) {
    int rest = idx;
    bool on_face = true, nominal = true;
    for (int i = 0; i < k; ++i) {
      const auto si = static_cast<std::size_t>(i);
      digit[si] = rest % grid;
      rest /= grid;
      const auto j = static_cast<std::size_t>(digit[si]);
      moved[si].p_OC = m.points[si][j];
      on_face = on_face && m.on_face[si][j];
      nominal = nominal && digit[si] == mid;
    }
    if (!on_face) {
      ++b.issues.off_face;
      continue;
    }
    const GraspCheck r = checker.check(pose, moved, weights, fo);
    if (!r.evaluable || !std::isfinite(r.mu_T)) {
      if (nominal) throw std::runtime_error("the grasp cannot be evaluated: " + r.message());
      if (r.failure == GraspFailure::Unreachable) ++b.issues.unreachable;
      else ++b.issues.singular;
      continue;
    }
    for (int i = 0; i < k; ++i) d[static_cast<std::size_t>(i)] = m.offsets[static_cast<std::size_t>(digit[static_cast<std::size_t>(i)])];
    if (nominal) {
      b.nominal = r.mu_T;
      nominal_done = true;
    }
    value[static_cast<std::size_t>(idx)] = r.mu_T;
    take(r, d);
  }
  if (!nominal_done) throw std::runtime_error("the grasp cannot be evaluated: a contact is off the object's boundary");

  // Refinement (grid 3, up to 3 contacts, every grid grasp evaluated): mu_T need not take its
  // extremes at the grid's points, so the tensor-product quadratic through the 3^k values is
  // searched over the box (21 points per axis, 11 for 3 contacts: no mu_T evaluation) and mu_T
  // is evaluated at its minimum and its maximum when they lie between the grid's points. The band
  // stays the range of evaluated grasps; the interpolant only says where to look. With every
  // offset of a contact on its face, so is every offset in between (a face is an interval).
  const double delta = m.offsets.back();
  if (options.refine && grid == 3 && k <= 3 && delta > 0.0 && b.issues.lost() == 0) {
    const int R = k <= 2 ? 21 : 11;
    int points = 1;
    for (int i = 0; i < k; ++i) points *= R;
    double ilo = std::numeric_limits<double>::infinity(), ihi = -ilo;
    int rlo = -1, rhi = -1;
    std::vector<double> basis(static_cast<std::size_t>(3 * k));
    for (int r = 0; r < points; ++r) {
      int rest = r;
      for (int i = 0; i < k; ++i) {
        const double u = -1.0 + 2.0 * (rest % R) / (R - 1);
        rest /= R;
        basis[static_cast<std::size_t>(3 * i)] = 0.5 * u * (u - 1.0);
        basis[static_cast<std::size_t>(3 * i + 1)] = 1.0 - u * u;
        basis[static_cast<std::size_t>(3 * i + 2)] = 0.5 * u * (u + 1.0);
      }
      double v = 0.0;
      for (int idx = 0; idx < b.combinations; ++idx) {
        double w = value[static_cast<std::size_t>(idx)];
        int q = idx;
        for (int i = 0; i < k; ++i) {
          w *= basis[static_cast<std::size_t>(3 * i + q % 3)];
          q /= 3;
        }
        v += w;
      }
      if (v < ilo) {
        ilo = v;
        rlo = r;
      }
      if (v > ihi) {
        ihi = v;
        rhi = r;
      }
    }
    for (const int r : {rlo, rhi}) {
      if (r < 0) continue;
      bool node = true;
      int rest = r;
      for (int i = 0; i < k; ++i) {
        const int j = rest % R;
        rest /= R;
        node = node && (2 * j) % (R - 1) == 0;  // u in {-1, 0, 1}
        d[static_cast<std::size_t>(i)] = delta * (-1.0 + 2.0 * j / (R - 1));
      }
      if (node) continue;  // evaluated already
      for (int i = 0; i < k; ++i) {
        const auto si = static_cast<std::size_t>(i);
        const Vec2 p = m.shape->eval(m.s0[si] + d[si]).p;
        moved[si].p_OC = Vec3(p.x(), p.y(), 0.0);
      }
      const GraspCheck rc = checker.check(pose, moved, weights, fo);
      ++b.refined;
      if (!rc.evaluable || !std::isfinite(rc.mu_T)) {
        if (rc.failure == GraspFailure::Unreachable) ++b.issues.unreachable;
        else ++b.issues.singular;
        continue;
      }
      take(rc, d);
    }
  }
  if (!std::isfinite(b.min_holding_margin)) b.min_holding_margin = 0.0;
  return b;
}

}  // namespace

double object_length(const ShapeSpec& s) { return PlanarShape(s).extent(); }

void validate_band_options(const BandOptions& o) {
  if (!std::isfinite(o.delta))
    throw std::invalid_argument("delta: expected a finite length in metres, found " + num(o.delta));
  if (!(o.friction_fraction >= 0.0 && o.friction_fraction < 1.0))
    throw std::invalid_argument("friction: expected a fraction of mu in [0, 1), found " + num(o.friction_fraction));
  if (o.grid < 3 || o.grid > kMaxBandGrid || o.grid % 2 == 0)
    throw std::invalid_argument("grid: expected an odd number of offsets per contact from 3 to " +
                                std::to_string(kMaxBandGrid) + ", found " + std::to_string(o.grid));
  if (o.every < 1) throw std::invalid_argument("every: expected a sample stride >= 1, found " + std::to_string(o.every));
}

double band_delta(const Scene& scene, const BandOptions& o) {
  return o.delta >= 0.0 ? o.delta : kDefaultBandDeltaFraction * object_length(scene.object.shape);
}

GraspBand grasp_band(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts,
                     const Eigen::VectorXd& weights, const Eigen::VectorXd& acceleration, double delta,
                     const BandOptions& options) {
  if (scene.dimension != 2) throw std::invalid_argument("mu_T band: planar grasps only");
  validate_band_options(options);
  if (!(delta >= 0.0) || !std::isfinite(delta))
    throw std::invalid_argument("delta: expected a finite length >= 0 (m), found " + num(delta));
  const PlanarShape shape(scene.object.shape);
  GraspChecker checker(scene);
  const MovedContacts m = move_contacts(shape, contacts, delta, options.grid);
  try {
    return band_of(checker, m, pose, contacts, weights, acceleration, options);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());
  }
}

void add_plan_band(const Task& task, Plan& plan, const BandOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_band_options(options);
  const Scene& scene = task.scene;
  if (plan.dimension != 2 || scene.dimension != 2) throw std::invalid_argument("mu_T band: planar plans only");
  for (const Finger& f : scene.fingers)
    if (f.elbow_auto)
      throw std::invalid_argument("mu_T band: finger \"" + f.name + "\" has \"elbow\": \"auto\"; give the plan's task (with_elbows)");
  const double delta = band_delta(scene, options);
  const RotationProfile profile(task.motion);
  const PlanarShape shape(scene.object.shape);
  GraspChecker checker(scene);

  // Phase of each sample (core/plan.hpp: [t_start, t_end), the last phase closed).
  std::vector<std::vector<std::size_t>> members(plan.phases.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < plan.samples.size(); ++i) {
    while (k + 1 < plan.phases.size() && plan.samples[i].t >= plan.phases[k].t_end) ++k;
    members[k].push_back(i);
    plan.samples[i].mu_T_band.reset();
    plan.samples[i].band_issues.reset();
  }
  for (std::size_t p = 0; p < plan.phases.size(); ++p) {
    PlanPhase& ph = plan.phases[p];
    ph.mu_T_band.reset();
    if (members[p].empty()) continue;
    std::vector<Contact> contacts;
    for (std::size_t c = 0; c < ph.fingers.size(); ++c) {
      Contact ct;
      for (std::size_t f = 0; f < scene.fingers.size(); ++f)
        if (scene.fingers[f].name == ph.fingers[c]) ct.finger = static_cast<int>(f);
      if (ct.finger < 0)
        throw std::invalid_argument("phases[" + std::to_string(p) + "].fingers: \"" + ph.fingers[c] + "\" is not a finger of the task");
      ct.p_OC = Vec3(ph.contacts[c].x(), ph.contacts[c].y(), 0.0);
      contacts.push_back(ct);
    }
    const MovedContacts m = move_contacts(shape, contacts, delta, options.grid);
    PlanPhaseBand pb;
    pb.lo = std::numeric_limits<double>::infinity();
    pb.hi = -std::numeric_limits<double>::infinity();
    pb.min_holding_margin = std::numeric_limits<double>::infinity();
    const std::vector<std::size_t>& in = members[p];
    for (std::size_t j = 0; j < in.size(); ++j) {
      if (j % static_cast<std::size_t>(options.every) != 0 && j + 1 != in.size()) continue;
      PlanSample& s = plan.samples[in[j]];
      const Pose pose = Pose::planar(s.pose.position.x(), s.pose.position.y(), s.pose.phi);
      GraspBand b;
      try {
        b = band_of(checker, m, pose, contacts, ph.weights, profile.acceleration_vector(s.t), options);
      } catch (const std::runtime_error& e) {
        throw std::invalid_argument("phases[" + std::to_string(p) + "] at t = " + num(s.t) + " s: " + e.what());
      }
      // The band contains the sample's own mu_T (the same evaluation as the planner's: equal).
      const double lo = std::min(b.lo, s.mu_T), hi = std::max(b.hi, s.mu_T);
      s.mu_T_band = Eigen::Vector2d(lo, hi);
      if (b.issues.any()) s.band_issues = b.issues;
      const double ratio = s.mu_T > 0.0 ? std::clamp(lo / s.mu_T, 0.0, 1.0) : 1.0;
      if (pb.samples == 0 || ratio < pb.worst_ratio) {
        pb.worst_ratio = ratio;
        pb.t_worst = s.t;
      }
      pb.lo = std::min(pb.lo, lo);
      pb.hi = std::max(pb.hi, hi);
      pb.min_holding_margin = std::min(pb.min_holding_margin, b.min_holding_margin);
      pb.issues += b.issues;
      pb.combinations = b.combinations;
      pb.refined += b.refined;
      ++pb.samples;
    }
    ph.mu_T_band = pb;
  }
  PlanBandSettings st;
  st.delta = delta;
  st.friction_fraction = options.friction_fraction;
  st.grid = options.grid;
  st.every = options.every;
  st.refine = options.refine && options.grid == 3;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  plan.summary.mu_T_band = st;
}

std::vector<std::string> band_report(const Plan& plan) {
  std::vector<std::string> lines;
  if (!plan.summary.mu_T_band) return lines;
  const PlanBandSettings& st = *plan.summary.mu_T_band;
  double mu = 0.0;
  if (plan.task.contains("object") && plan.task["object"].contains("friction") &&
      plan.task["object"]["friction"].is_number())
    mu = plan.task["object"]["friction"].get<double>();
  std::size_t k = 0;
  std::vector<double> nom_lo(plan.phases.size(), std::numeric_limits<double>::infinity());
  std::vector<double> nom_hi(plan.phases.size(), -std::numeric_limits<double>::infinity());
  for (const PlanSample& s : plan.samples) {
    while (k + 1 < plan.phases.size() && s.t >= plan.phases[k].t_end) ++k;
    nom_lo[k] = std::min(nom_lo[k], s.mu_T);
    nom_hi[k] = std::max(nom_hi[k], s.mu_T);
  }
  for (std::size_t p = 0; p < plan.phases.size(); ++p) {
    const PlanPhase& ph = plan.phases[p];
    if (!ph.mu_T_band) continue;
    const PlanPhaseBand& b = *ph.mu_T_band;
    std::string fingers;
    for (const std::string& f : ph.fingers) fingers += (fingers.empty() ? "" : " + ") + f;
    std::string line = "phase " + std::to_string(p) + " (" + fingers + ", " + num(ph.t_start, "%.2f") + "-" +
                       num(ph.t_end, "%.2f") + " s): mu_T " + num(nom_lo[p], "%.4g") + "-" + num(nom_hi[p], "%.4g") +
                       ", band [" + num(b.lo, "%.4g") + ", " + num(b.hi, "%.4g") + "] at +-" +
                       num(st.delta * 1000.0, "%.3g") + " mm, worst " + num(100.0 * b.worst_ratio, "%.1f") +
                       " % of nominal at t = " + num(b.t_worst, "%.2f") + " s";
    const std::string at_mu = mu > 0.0 ? " at mu " + num(mu * (1.0 - st.friction_fraction), "%.3g") : "";
    const std::string of = " of " + std::to_string(b.samples * b.combinations + b.refined);
    if (b.issues.not_holding == 0)
      line += "; every moved grasp holds" + at_mu + " (min margin " + num(b.min_holding_margin, "%.3g") + " N)";
    else
      line += "; " + std::to_string(b.issues.not_holding) + of + " moved grasps do not hold" + at_mu;
    if (b.issues.off_face) line += "; " + std::to_string(b.issues.off_face) + of + " off their face";
    if (b.issues.unreachable) line += "; " + std::to_string(b.issues.unreachable) + " unreachable";
    if (b.issues.singular) line += "; " + std::to_string(b.issues.singular) + " singular";
    if (b.issues.joint_limit) line += "; " + std::to_string(b.issues.joint_limit) + " past a joint limit";
    if (b.worst_ratio < kFragileBandRatio) line += "  FRAGILE";
    lines.push_back(line);
  }
  return lines;
}

}  // namespace regrasp::planner
