// The function the contact optimiser works on (planner/optimizer_problem.hpp): the variables z
// (boundary parameters of the free contacts, core/shape.hpp, and free pose components) decoded
// into contacts and pose, the singular values of N_T (mu_T = sigma_n / sigma_1, eq. (19) of
// core/MODEL.md) and the feasibility constraints c(z) >= 0 (planner/contact_optimizer.hpp), with
// their central-difference Jacobian along the singular values' branches.
#include "planner/optimizer_problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace regrasp::planner {

namespace {
constexpr double kClearanceCap = 1.0;  // m
}

// ---------------------------------------------------------------------------------------------
// ContactProblem

ContactProblem::ContactProblem(const OptimizeRequest& request, const std::vector<int>& faces)
    : req_(request), later_(request.feasibility), scene_(*request.scene), faces_(faces) {
  later_.obstacles.clear();
  const Scene& sc = scene_;
  if (faces_.size() != req_.free.size()) throw std::invalid_argument("one face per free contact expected");
  if (sc.dimension == 2)
    planar_.emplace(sc.object.shape);
  else
    spatial_.emplace(sc.object.shape);
  checker_ = std::make_unique<GraspChecker>(sc);
  ns_ = sc.pose_dim();
  std::vector<double> lo, hi;
  for (std::size_t i = 0; i < faces_.size(); ++i) {
    offset_.push_back(static_cast<int>(lo.size()));
    const int f = faces_[i];
    if (planar_) {
      const auto& all = planar_->faces();
      if (f < 0 || f >= static_cast<int>(all.size())) throw std::invalid_argument("bad face index");
      const PlanarFace& pf = all[static_cast<std::size_t>(f)];
      const FreeContact& fc = req_.free[i];
      if (!(fc.window_lo >= 0.0 && fc.window_lo < fc.window_hi && fc.window_hi <= 1.0))
        throw std::invalid_argument("face window must satisfy 0 <= lo < hi <= 1");
      lo.push_back(pf.s_lo + fc.window_lo * (pf.s_hi - pf.s_lo));
      hi.push_back(pf.s_lo + fc.window_hi * (pf.s_hi - pf.s_lo));
      disk_.push_back(false);
    } else {
      const auto& all = spatial_->faces();
      if (f < 0 || f >= static_cast<int>(all.size())) throw std::invalid_argument("bad face index");
      const SpatialFace& sf = all[static_cast<std::size_t>(f)];
      if (sf.disk) {
        lo.insert(lo.end(), {-sf.disk_radius, -sf.disk_radius});
        hi.insert(hi.end(), {sf.disk_radius, sf.disk_radius});
      } else {
        lo.insert(lo.end(), {sf.u_lo, sf.v_lo});
        hi.insert(hi.end(), {sf.u_hi, sf.v_hi});
      }
      disk_.push_back(sf.disk);
    }
  }
  for (const FreePoseComponent& p : req_.free_pose) {
    if (p.index < 0 || p.index >= ns_) throw std::invalid_argument("free pose component index out of range");
    if (!(p.lo < p.hi)) throw std::invalid_argument("free pose component needs lo < hi");
    lo.push_back(p.lo);
    hi.push_back(p.hi);
  }
  nz_ = static_cast<int>(lo.size());
  lo_ = Eigen::Map<const Eigen::VectorXd>(lo.data(), nz_);
  hi_ = Eigen::Map<const Eigen::VectorXd>(hi.data(), nz_);
  force_scale_ = std::max(1.0, sc.object.mass * sc.gravity.head(sc.dimension).norm());
  const std::size_t k = req_.fixed.size() + req_.free.size();
  contacts_.resize(k);
  add_pose_constraints("pose");
  for (std::size_t p = 0; p < req_.also_feasible_at.size(); ++p)
    add_pose_constraints("also_feasible_at[" + std::to_string(p) + "]");
  for (std::size_t i = 0; i < disk_.size(); ++i)
    if (disk_[i]) names_.push_back("disk domain of free contact " + std::to_string(i));
  nc_ = static_cast<int>(names_.size());
}

void ContactProblem::add_pose_constraints(const std::string& where) {
  const FeasibilityOptions& fo = req_.feasibility;
  names_.push_back(where + ": holding margin");
  if (fo.check_force_closure) names_.push_back(where + ": force closure epsilon");
  if (fo.check_collisions) names_.push_back(where + ": link clearance");
  const std::size_t k = req_.fixed.size() + req_.free.size();
  for (std::size_t i = 0; i < k; ++i) {
    const int fi = i < req_.fixed.size() ? req_.fixed[i].finger : req_.free[i - req_.fixed.size()].finger;
    if (fi < 0 || fi >= static_cast<int>(scene_.fingers.size())) throw std::invalid_argument("bad finger index");
    const Finger& f = scene_.fingers[static_cast<std::size_t>(fi)];
    for (std::size_t j = 0; j < f.joint_limits.size(); ++j) {
      names_.push_back(where + ": " + f.name + " q" + std::to_string(j + 1) + " lower limit");
      names_.push_back(where + ": " + f.name + " q" + std::to_string(j + 1) + " upper limit");
    }
    for (std::size_t j = 0; j < f.torque_limits.size(); ++j) {
      names_.push_back(where + ": " + f.name + " tau" + std::to_string(j + 1) + " upper limit");
      names_.push_back(where + ": " + f.name + " tau" + std::to_string(j + 1) + " lower limit");
    }
    if (scene_.dimension == 2) {
      names_.push_back(where + ": " + f.name + " reach (outer)");
      names_.push_back(where + ": " + f.name + " reach (inner)");
    }
  }
}

void ContactProblem::decode(const Eigen::Ref<const Eigen::VectorXd>& z, std::vector<Contact>& contacts,
                            Pose& pose) const {
  const std::size_t nf = req_.fixed.size();
  contacts.resize(nf + req_.free.size());
  for (std::size_t i = 0; i < nf; ++i) contacts[i] = req_.fixed[i];
  for (std::size_t i = 0; i < req_.free.size(); ++i) {
    Contact& c = contacts[nf + i];
    c.finger = req_.free[i].finger;
    const int o = offset_[i];
    if (planar_) {
      const BoundaryPoint b = planar_->eval(z[o]);
      c.p_OC = Vec3(b.p.x(), b.p.y(), 0.0);
    } else {
      c.p_OC = spatial_->eval(faces_[i], z[o], z[o + 1]).p;
    }
  }
  pose = req_.pose;
  int o = nz_ - static_cast<int>(req_.free_pose.size());
  if (scene_.dimension == 2) {
    Eigen::Vector3d x(pose.position.x(), pose.position.y(), pose.phi);
    for (const FreePoseComponent& p : req_.free_pose) x[p.index] = z[o++];
    pose = Pose::planar(x[0], x[1], x[2]);
  } else {
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(6);
    for (const FreePoseComponent& p : req_.free_pose) {
      const double v = z[o++];
      if (p.index < 3)
        pose.position[p.index] = v;
      else
        dx[p.index] = v;  // rotation-vector offset from the request's orientation
    }
    if (dx.tail(3).squaredNorm() > 0.0) pose = pose.perturbed(dx, 3);
  }
}

bool ContactProblem::evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::VectorXd> sigma,
                              Eigen::Ref<Eigen::VectorXd> cons, Eigen::MatrixXd* U) {
  ++evaluations_;
  if (!z.allFinite()) return false;
  Pose pose;
  decode(z, contacts_, pose);
  const FeasibilityOptions& fo = req_.feasibility;
  static const Eigen::VectorXd kNoWeights;
  int ci = 0;
  for (std::size_t p = 0; p <= req_.also_feasible_at.size(); ++p) {
    const Pose& P = p == 0 ? pose : req_.also_feasible_at[p - 1];
    const GraspCheck r = checker_->check(P, contacts_, p == 0 ? req_.weights : kNoWeights, p == 0 ? fo : later_);
    if (!r.evaluable) return false;
    if (p == 0) {
      sigma = checker_->measure().sigma.head(ns_);
      if (U) *U = checker_->measure().U.topLeftCorner(ns_, ns_);
    }
    cons[ci++] = (r.holding_margin - fo.holding_margin) / force_scale_;
    if (fo.check_force_closure) cons[ci++] = r.epsilon - fo.min_epsilon;
    // Clearance far from any contact does not matter; capping keeps the value finite.
    if (fo.check_collisions) cons[ci++] = std::min(r.clearance, kClearanceCap) - fo.min_clearance;
    for (std::size_t i = 0; i < contacts_.size(); ++i) {
      const Finger& f = scene_.fingers[static_cast<std::size_t>(contacts_[i].finger)];
      const auto row = static_cast<Eigen::Index>(i);
      for (std::size_t j = 0; j < f.joint_limits.size(); ++j) {
        const double q = r.q(row, static_cast<Eigen::Index>(j));
        cons[ci++] = q - f.joint_limits[j].lo;
        cons[ci++] = f.joint_limits[j].hi - q;
      }
      for (std::size_t j = 0; j < f.torque_limits.size(); ++j) {
        const double tau = r.tau[static_cast<Eigen::Index>(scene_.dimension * i + j)];
        const double lim = f.torque_limits[j];
        cons[ci++] = (lim - tau) / lim;
        cons[ci++] = (lim + tau) / lim;
      }
      if (scene_.dimension == 2) {
        const Vec3 tip = P.position + contact_offset(scene_, P, contacts_[i].p_OC);
        const double d = (tip.head<2>() - f.base).norm();
        const double l1 = f.planar_links[0].length, l2 = f.planar_links[1].length;
        cons[ci++] = l1 + l2 - d - kReachMargin;
        cons[ci++] = d - std::abs(l1 - l2) - kReachMargin;
      }
    }
  }
  for (std::size_t i = 0; i < disk_.size(); ++i) {
    if (!disk_[i]) continue;
    const double r = hi_[offset_[i]];
    const double u = z[offset_[i]], v = z[offset_[i] + 1];
    cons[ci++] = (r * r - u * u - v * v) / (r * r);
  }
  if (!sigma.allFinite() || !cons.allFinite()) return false;
  if ((cons.array() >= 0.0).all() && sigma[0] > 0.0) {
    const double mu = sigma[ns_ - 1] / sigma[0];
    if (mu > best_mu_) {
      best_mu_ = mu;
      best_z_ = z;
    }
  }
  return true;
}

std::vector<int> branch_permutation(const Eigen::MatrixXd& U0, const Eigen::MatrixXd& V) {
  const Eigen::Index n = U0.cols();
  const Eigen::MatrixXd overlap = (U0.transpose() * V).cwiseAbs();
  std::vector<bool> row_done(static_cast<std::size_t>(n), false), col_done(static_cast<std::size_t>(n), false);
  std::vector<int> perm(static_cast<std::size_t>(n), 0);
  for (Eigen::Index step = 0; step < n; ++step) {
    double best = -1.0;
    Eigen::Index bi = 0, bj = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j)
        if (!row_done[static_cast<std::size_t>(i)] && !col_done[static_cast<std::size_t>(j)] && overlap(i, j) > best) {
          best = overlap(i, j);
          bi = i;
          bj = j;
        }
    row_done[static_cast<std::size_t>(bi)] = col_done[static_cast<std::size_t>(bj)] = true;
    perm[static_cast<std::size_t>(bi)] = static_cast<int>(bj);
  }
  return perm;
}

namespace {
void match_branches(const Eigen::MatrixXd& U0, const Eigen::MatrixXd& V, Eigen::VectorXd& s) {
  const std::vector<int> perm = branch_permutation(U0, V);
  const Eigen::VectorXd in = s;
  for (std::size_t i = 0; i < perm.size(); ++i) s[static_cast<Eigen::Index>(i)] = in[perm[i]];
}
}  // namespace

bool ContactProblem::jacobian(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::MatrixXd> d_sigma,
                              Eigen::Ref<Eigen::MatrixXd> d_cons, double step, Eigen::MatrixXd* U0_out) {
  Eigen::VectorXd zp = z, zm = z;
  Eigen::VectorXd sp(ns_), sm(ns_), cp(nc_), cm(nc_), s0(ns_), c0(nc_);
  Eigen::MatrixXd U0, Up, Um;
  if (!evaluate(z, s0, c0, &U0)) return false;
  if (U0_out) *U0_out = U0;
  for (int i = 0; i < nz_; ++i) {
    zp[i] = z[i] + step;
    zm[i] = z[i] - step;
    const bool okp = evaluate(zp, sp, cp, &Up);
    const bool okm = evaluate(zm, sm, cm, &Um);
    zp[i] = zm[i] = z[i];
    if (okp) match_branches(U0, Up, sp);
    if (okm) match_branches(U0, Um, sm);
    if (okp && okm) {
      d_sigma.col(i) = (sp - sm) / (2.0 * step);
      d_cons.col(i) = (cp - cm) / (2.0 * step);
    } else if (okp) {
      d_sigma.col(i) = (sp - s0) / step;
      d_cons.col(i) = (cp - c0) / step;
    } else if (okm) {
      d_sigma.col(i) = (s0 - sm) / step;
      d_cons.col(i) = (c0 - cm) / step;
    } else {
      return false;
    }
  }
  return d_sigma.allFinite() && d_cons.allFinite();
}

GraspCheck ContactProblem::check(const Eigen::Ref<const Eigen::VectorXd>& z) {
  Pose pose;
  decode(z, contacts_, pose);
  return checker_->check(pose, contacts_, req_.weights, req_.feasibility);
}

std::string ContactProblem::face_name(int i) const {
  const int f = faces_[static_cast<std::size_t>(i)];
  if (planar_) return planar_->faces()[static_cast<std::size_t>(f)].name;
  return spatial_->faces()[static_cast<std::size_t>(f)].name;
}

}  // namespace regrasp::planner
