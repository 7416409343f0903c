#include "core/contact.hpp"

#include "core/constants.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace regrasp {

namespace {

constexpr double kUnitNormalTolerance = 1e-9;

void check_params(const ConeParams& p) {
  if (!(p.mu >= 0.0) || !std::isfinite(p.mu))
    throw std::invalid_argument("friction cone: expected mu >= 0, found " + std::to_string(p.mu));
  if (!(p.f_min >= 0.0) || !std::isfinite(p.f_min))
    throw std::invalid_argument("friction cone: expected f_min >= 0, found " + std::to_string(p.f_min));
  if (p.model == ConeModel::Pyramid && p.pyramid_sides < 3)
    throw std::invalid_argument("friction pyramid: expected at least 3 sides, found " +
                                std::to_string(p.pyramid_sides));
}

// One linear margin term w.f - o of a contact.
struct Row {
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  double o = 0.0;
};

// Linear terms of the exact planar cone, of the inscribed pyramid, or (spatial second-order) the
// normal term plus the facets for the tangent directions `dirs`.
void linear_rows(const Eigen::VectorXd& n, const ConeParams& p, const std::vector<Vec3>& dirs,
                 std::vector<Row>& rows) {
  const int c = static_cast<int>(n.size());
  Row normal;
  normal.w.head(c) = n;
  normal.o = p.f_min;
  rows.push_back(normal);
  if (c == 2) {
    const Vec2 tau(-n.y(), n.x());
    const double s = std::sqrt(1.0 + p.mu * p.mu);
    for (double sign : {-1.0, 1.0}) {
      Row r;
      r.w.head(2) = (p.mu * n + sign * tau) / s;
      rows.push_back(r);
    }
    return;
  }
  const Vec3 n3 = n;
  if (p.model == ConeModel::Pyramid) {
    Vec3 t1, t2;
    tangent_basis(n3, t1, t2);
    const int m = p.pyramid_sides;
    const double mc = p.mu * std::cos(kPi / m);
    const double s = std::sqrt(1.0 + mc * mc);
    for (int j = 0; j < m; ++j) {
      const double a = (2 * j + 1) * kPi / m;
      const Vec3 d = std::cos(a) * t1 + std::sin(a) * t2;
      Row r;
      r.w = (mc * n3 - d) / s;
      rows.push_back(r);
    }
    return;
  }
  const double s = std::sqrt(1.0 + p.mu * p.mu);
  for (const Vec3& u : dirs) {
    Row r;
    r.w = (p.mu * n3 - u) / s;
    rows.push_back(r);
  }
}

}  // namespace

void check_unit_normal(const Eigen::Ref<const Eigen::VectorXd>& n) {
  if (n.size() != 2 && n.size() != 3)
    throw std::invalid_argument("contact normal: expected 2 or 3 components, found " +
                                std::to_string(n.size()));
  if (!n.allFinite() || std::abs(n.norm() - 1.0) > kUnitNormalTolerance)
    throw std::invalid_argument("contact normal: expected a unit vector");
}

void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2) {
  int axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  t1 = Vec3::Unit(axis).cross(n).normalized();
  t2 = n.cross(t1);
}

double cone_margin(const Eigen::Ref<const Eigen::VectorXd>& f, const Eigen::Ref<const Eigen::VectorXd>& n,
                   const ConeParams& params, Eigen::Ref<Eigen::VectorXd> grad) {
  check_params(params);
  check_unit_normal(n);
  if (f.size() != n.size() || grad.size() != n.size())
    throw std::invalid_argument("cone_margin: force, normal and gradient sizes differ");
  if (!f.allFinite()) throw std::invalid_argument("cone_margin: force is not finite");
  const double fn = f.dot(n);
  // Normal term f.n - f_min.
  double best = fn - params.f_min;
  grad = n;
  if (n.size() == 3 && params.model == ConeModel::Pyramid) {
    thread_local std::vector<Row> rows;  // scratch reused on the thread (no allocation per call)
    rows.clear();
    linear_rows(n, params, {}, rows);
    for (std::size_t i = 1; i < rows.size(); ++i) {
      const double v = rows[i].w.dot(f) - rows[i].o;
      if (v < best) {
        best = v;
        grad = rows[i].w;
      }
    }
    return best;
  }
  // Lateral term (mu f_n - |f_t|) / sqrt(1 + mu^2) (planar: |f_t| = |f.tau|, the smaller of the
  // two linear inequalities).
  thread_local Eigen::VectorXd ft;  // scratch: reallocated only when the contact dimension changes
  ft = f - fn * n;
  const double ftn = ft.norm();
  const double s = std::sqrt(1.0 + params.mu * params.mu);
  const double lateral = (params.mu * fn - ftn) / s;
  if (lateral < best) {
    best = lateral;
    if (ftn > 0.0) {
      grad = (params.mu * n - ft / ftn) / s;
    } else {
      grad = params.mu * n / s;
    }
  }
  return best;
}

double cone_margin(const Eigen::Ref<const Eigen::VectorXd>& f, const Eigen::Ref<const Eigen::VectorXd>& n,
                   const ConeParams& params) {
  thread_local Eigen::VectorXd g;
  g.resize(n.size());
  return cone_margin(f, n, params, g);
}

namespace {

// The smallest cone margin of stacked forces f_C and the first contact that attains it (0 and -1
// without contacts): grasp_margin without the gradient. `g` is scratch of the contact dimension.
struct MarginAt {
  double margin = 0.0;
  int contact = -1;
};
MarginAt smallest_cone_margin(const Eigen::Ref<const Eigen::VectorXd>& f_C,
                              const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& params,
                              Eigen::Ref<Eigen::VectorXd> g) {
  const int c = static_cast<int>(normals.rows()), K = static_cast<int>(normals.cols());
  if (f_C.size() != c * K)
    throw std::invalid_argument("grasp_margin: expected " + std::to_string(c * K) +
                                " force components, found " + std::to_string(f_C.size()));
  MarginAt at{std::numeric_limits<double>::infinity(), -1};
  for (int k = 0; k < K; ++k) {
    const double m = cone_margin(f_C.segment(k * c, c), normals.col(k), params, g);
    if (m < at.margin) {
      at.margin = m;
      at.contact = k;
    }
  }
  if (K == 0) at.margin = 0.0;
  return at;
}

}  // namespace

GraspMargin grasp_margin(const Eigen::Ref<const Eigen::VectorXd>& f_C,
                         const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& params) {
  const int c = static_cast<int>(normals.rows());
  Eigen::VectorXd g(c);
  const MarginAt at = smallest_cone_margin(f_C, normals, params, g);
  GraspMargin out;
  out.margin = at.margin;
  out.contact = at.contact;
  out.gradient = Eigen::VectorXd::Zero(f_C.size());
  if (at.contact >= 0) {  // the active contact's gradient (the margin is the same call's)
    (void)cone_margin(f_C.segment(at.contact * c, c), normals.col(at.contact), params, g);
    out.gradient.segment(at.contact * c, c) = g;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Dense simplex (Bland's rule).

bool solve_lp_nonneg(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                     const Eigen::Ref<const Eigen::VectorXd>& c, Eigen::VectorXd& x, double& value) {
  const int m = static_cast<int>(A.rows()), n = static_cast<int>(A.cols());
  if (b.size() != m || c.size() != n) throw std::invalid_argument("solve_lp_nonneg: size mismatch");
  if (!A.allFinite() || !b.allFinite() || !c.allFinite())
    throw std::invalid_argument("solve_lp_nonneg: non-finite data");
  if ((b.array() < 0.0).any()) throw std::invalid_argument("solve_lp_nonneg: expected b >= 0");
  // Tableau [A I b; -c 0 0]; reduced costs in the last row. Row-major: every pivot is a row
  // operation, contiguous in memory. The tableau's storage is reused across calls on a thread
  // (the grasp checks solve many small LPs of the same size).
  using Tableau = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  thread_local Tableau T;
  T.setZero(m + 1, n + m + 1);
  T.topLeftCorner(m, n) = A;
  for (int i = 0; i < m; ++i) T(i, n + i) = 1.0;  // the slacks' identity (the rest is zero)
  T.topRightCorner(m, 1) = b;
  T.bottomLeftCorner(1, n) = -c.transpose();
  thread_local std::vector<int> basis;
  basis.resize(static_cast<std::size_t>(m));
  for (int i = 0; i < m; ++i) basis[i] = n + i;
  // Pivot tolerance: data here are O(1) after the caller's scaling; 1e-11 is far above round-off
  // of a few hundred pivots and far below any coefficient of interest.
  const double eps = 1e-11 * std::max(1.0, A.cwiseAbs().maxCoeff());
  const int max_pivots = 100000;  // Bland's rule terminates; this only guards invariants
  for (int it = 0; it < max_pivots; ++it) {
    int enter = -1;
    for (int j = 0; j < n + m; ++j)
      if (T(m, j) < -eps) {
        enter = j;
        break;
      }
    if (enter < 0) {
      x.setZero(n);
      for (int i = 0; i < m; ++i)
        if (basis[i] < n) x[basis[i]] = T(i, n + m);
      value = T(m, n + m);
      return true;
    }
    int leave = -1;
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i) {
      if (T(i, enter) <= eps) continue;
      const double ratio = T(i, n + m) / T(i, enter);
      if (leave < 0) {
        best = ratio;
        leave = i;
        continue;
      }
      const double tie = 1e-14 * std::max(1.0, std::abs(best));
      if (ratio < best - tie || (ratio <= best + tie && basis[i] < basis[leave])) {
        best = std::min(best, ratio);
        leave = i;
      }
    }
    if (leave < 0) return false;  // unbounded
    // The pivot row's nonzero columns: the structural ones, the slacks that have left the basis
    // and the right-hand side (a basic slack's column is a unit vector, zero in this row). Only
    // those change in the other rows; skipping the zeros changes no bit of any result (x - f 0
    // is x, and a zero's sign never reaches the right-hand side or a pivot choice).
    const double pivot = T(leave, enter);
    thread_local std::vector<int> cols;
    cols.clear();
    for (int j = 0; j <= n + m; ++j)
      if (T(leave, j) != 0.0 || j == n + m) {
        T(leave, j) /= pivot;
        cols.push_back(j);
      }
    for (int i = 0; i <= m; ++i) {
      const double f = T(i, enter);
      if (i == leave || f == 0.0) continue;
      for (const int j : cols) T(i, j) -= f * T(leave, j);
    }
    basis[leave] = enter;
  }
  throw std::runtime_error("solve_lp_nonneg: pivot limit reached (internal error)");
}

// ---------------------------------------------------------------------------------------------
// Holding.

namespace {

// The smallest grasp margin over the loads (columns of F) with the internal force lambda, and
// its contact (smallest_cone_margin of each load). The holding LPs call it hundreds of thousands
// of times per task: its vectors are scratch reused on the thread, and E lambda is formed in
// place (the same products and sums as a fresh vector, so the same bits).
MarginAt worst_margin(const Eigen::Ref<const Eigen::MatrixXd>& F, const Eigen::Ref<const Eigen::MatrixXd>& E,
                      const Eigen::VectorXd& lambda, const Eigen::Ref<const Eigen::MatrixXd>& normals,
                      const ConeParams& p) {
  thread_local Eigen::VectorXd f, g;
  g.resize(normals.rows());
  MarginAt worst;
  for (Eigen::Index v = 0; v < F.cols(); ++v) {
    if (lambda.size() > 0) {
      f.noalias() = E * lambda;
      f += F.col(v);
    } else {
      f = F.col(v);
    }
    const MarginAt at = smallest_cone_margin(f, normals, p, g);
    if (v == 0 || at.margin < worst.margin) worst = at;
  }
  return worst;
}

}  // namespace

HoldingResult solve_holding(const Eigen::Ref<const Eigen::VectorXd>& f_m, const Eigen::Ref<const Eigen::MatrixXd>& E,
                            const Eigen::Ref<const Eigen::MatrixXd>& normals, const HoldingOptions& options) {
  return solve_holding_robust(Eigen::MatrixXd(f_m), E, normals, options);
}

HoldingResult solve_holding_robust(const Eigen::Ref<const Eigen::MatrixXd>& F_m, const Eigen::Ref<const Eigen::MatrixXd>& E,
                                   const Eigen::Ref<const Eigen::MatrixXd>& normals, const HoldingOptions& options) {
  if (F_m.cols() < 1) throw std::invalid_argument("solve_holding: expected at least one load");
  const Eigen::VectorXd f_m = F_m.col(0);
  const ConeParams& p = options.cone;
  check_params(p);
  const int c = static_cast<int>(normals.rows()), K = static_cast<int>(normals.cols());
  if (c != 2 && c != 3) throw std::invalid_argument("solve_holding: normals must have 2 or 3 rows");
  if (f_m.size() != c * K || E.rows() != c * K)
    throw std::invalid_argument("solve_holding: expected f_m and E with " + std::to_string(c * K) +
                                " rows, found " + std::to_string(f_m.size()) + " and " +
                                std::to_string(E.rows()));
  if (F_m.rows() != f_m.size()) throw std::invalid_argument("solve_holding: loads of different sizes");
  if (!F_m.allFinite() || !E.allFinite()) throw std::invalid_argument("solve_holding: non-finite input");
  for (int k = 0; k < K; ++k) check_unit_normal(normals.col(k));
  const int r = static_cast<int>(E.cols());

  HoldingResult res;
  double load = 0.0;
  for (Eigen::Index v = 0; v < F_m.cols(); ++v) load = std::max(load, F_m.col(v).norm());
  const double scale = std::max({load, p.f_min, 1.0});
  res.lambda_bound = options.lambda_bound > 0.0 ? options.lambda_bound : kLambdaBoundFactor * scale;
  const double L = res.lambda_bound;
  res.tolerance = options.tolerance > 0.0 ? options.tolerance
                                          : kHoldingRelTolerance * std::max(scale, L);
  const double tol = res.tolerance;

  auto finish = [&](const Eigen::VectorXd& lambda, double upper) {
    res.lambda = lambda;
    res.f_C = lambda.size() > 0 ? Eigen::VectorXd(f_m + E * lambda) : f_m;
    const MarginAt gm = worst_margin(F_m, E, lambda, normals, p);
    res.margin = gm.margin;
    res.limiting_contact = gm.contact;
    res.upper_bound = std::max(upper, res.margin);
    res.holding = res.margin >= -tol;
    res.at_bound = r > 0 && lambda.cwiseAbs().maxCoeff() >= L * (1.0 - 1e-9);
  };
  if (r == 0) {
    finish(Eigen::VectorXd::Zero(0), -std::numeric_limits<double>::infinity());
    return res;
  }

  const bool second_order = c == 3 && p.model == ConeModel::SecondOrder;
  std::vector<std::vector<Vec3>> dirs(K);
  if (second_order) {
    for (int k = 0; k < K; ++k) {
      Vec3 t1, t2;
      tangent_basis(normals.col(k), t1, t2);
      dirs[k] = {t1, -t1, t2, -t2};
    }
  }
  const double s_mu = std::sqrt(1.0 + p.mu * p.mu);
  Eigen::VectorXd best_lambda = Eigen::VectorXd::Zero(r);
  double best_margin = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  res.converged = false;
  for (int round = 0; round < std::max(1, options.max_rounds); ++round) {
    // Linear terms g_i(lambda) = a_i.lambda + c_i,  a_i = E_k^T w_i,  c_i = w_i.f_m,k - o_i.
    // The vectors are scratch reused on the thread: a grasp check solves many LPs of one size.
    thread_local std::vector<Eigen::VectorXd> a;
    thread_local std::vector<double> cc;
    thread_local std::vector<Row> rows;
    std::size_t na = 0;
    cc.clear();
    for (int k = 0; k < K; ++k) {
      rows.clear();
      linear_rows(normals.col(k), p, dirs[k], rows);
      for (const Row& row : rows)
        for (Eigen::Index v = 0; v < F_m.cols(); ++v) {
          if (na == a.size()) a.emplace_back();
          a[na].resize(r);
          a[na++].noalias() = E.middleRows(k * c, c).transpose() * row.w.head(c);
          cc.push_back(row.w.head(c).dot(F_m.col(v).segment(k * c, c)) - row.o);
        }
    }
    // Shift lambda = mu - L 1 (mu in [0, 2L]) and t = tau - B with B chosen so that mu = 0,
    // tau = 0 is feasible (b >= 1): rows  tau - a_i.mu <= c_i - L a_i.1 + B,  mu_j <= 2L.
    const int mr = static_cast<int>(na);
    double B = 1.0;
    for (int i = 0; i < mr; ++i) B = std::max(B, L * a[i].lpNorm<1>() - cc[i] + 1.0);
    thread_local Eigen::MatrixXd A;
    thread_local Eigen::VectorXd b, obj, x;
    A.setZero(mr + r, r + 1);
    b.resize(mr + r);
    obj.setZero(r + 1);
    for (int i = 0; i < mr; ++i) {
      A.row(i).head(r) = -a[i].transpose();
      A(i, r) = 1.0;
      b[i] = cc[i] - L * a[i].sum() + B;
    }
    for (int j = 0; j < r; ++j) {
      A(mr + j, j) = 1.0;
      b[mr + j] = 2.0 * L;
    }
    obj[r] = 1.0;
    double value = 0.0;
    if (!solve_lp_nonneg(A, b, obj, x, value))
      throw std::runtime_error("solve_holding: bounded LP reported unbounded (internal error)");
    ++res.rounds;
    const Eigen::VectorXd lambda = x.head(r).array() - L;
    const double t_lp = x[r] - B;
    upper = std::min(upper, t_lp);
    const double m = worst_margin(F_m, E, lambda, normals, p).margin;
    if (m > best_margin) {
      best_margin = m;
      best_lambda = lambda;
    }
    if (!second_order || upper - best_margin <= tol) {
      res.converged = true;
      break;
    }
    // Cutting planes at u = f_t / |f_t| for the contacts whose lateral margin is short of t_lp.
    bool added = false;
    for (Eigen::Index v = 0; v < F_m.cols(); ++v) {
      const Eigen::VectorXd f = F_m.col(v) + E * lambda;
      for (int k = 0; k < K; ++k) {
        const Vec3 fk = f.segment(k * c, c);
        const Vec3 nk = normals.col(k);
        const Vec3 ft = fk - fk.dot(nk) * nk;
        const double lateral = (p.mu * fk.dot(nk) - ft.norm()) / s_mu;
        if (lateral < t_lp - 0.5 * tol && ft.norm() > 0.0) {
          dirs[k].push_back(ft.normalized());
          added = true;
        }
      }
    }
    if (!added) {
      res.converged = true;  // no cone is short of the LP value: the gap is round-off
      break;
    }
  }
  finish(best_lambda, upper);
  return res;
}

double smallest_squeeze(const Eigen::Ref<const Eigen::VectorXd>& f_m,
                        const Eigen::Ref<const Eigen::MatrixXd>& E,
                        const Eigen::Ref<const Eigen::VectorXd>& lambda,
                        const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& cone,
                        double target) {
  return smallest_squeeze_robust(Eigen::MatrixXd(f_m), E, lambda, normals, cone, target);
}

double smallest_squeeze_robust(const Eigen::Ref<const Eigen::MatrixXd>& F_m,
                               const Eigen::Ref<const Eigen::MatrixXd>& E,
                               const Eigen::Ref<const Eigen::VectorXd>& lambda,
                               const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& cone,
                               double target) {
  if (lambda.size() == 0) return 0.0;
  auto margin_at = [&](double sc) {
    return worst_margin(F_m, E, Eigen::VectorXd(sc * lambda), normals, cone).margin;
  };
  if (normals.rows() == 2) {
    // Planar: every margin term is linear in s, a_r + b_r s (the normal term and the two sides of
    // the cone, at every load and contact), so the answer is exact: the largest s at which a
    // rising term reaches the target (falling terms hold at s = 1, hence at every smaller s).
    target = std::min(target, margin_at(1.0));
    const Eigen::VectorXd d = E * lambda;
    const double sq = std::sqrt(1.0 + cone.mu * cone.mu);
    double s_min = 0.0;
    for (Eigen::Index v = 0; v < F_m.cols(); ++v)
      for (Eigen::Index k = 0; k < normals.cols(); ++k) {
        const Eigen::Vector2d n = normals.col(k), t(-n.y(), n.x());
        const Eigen::Vector2d f = F_m.col(v).segment<2>(2 * k), g = d.segment<2>(2 * k);
        const double rows[3][2] = {{f.dot(n) - cone.f_min, g.dot(n)},
                                   {(cone.mu * f.dot(n) - f.dot(t)) / sq, (cone.mu * g.dot(n) - g.dot(t)) / sq},
                                   {(cone.mu * f.dot(n) + f.dot(t)) / sq, (cone.mu * g.dot(n) + g.dot(t)) / sq}};
        for (const auto& r : rows)
          if (r[1] > 0.0 && r[0] < target) s_min = std::max(s_min, (target - r[0]) / r[1]);
      }
    return std::min(s_min, 1.0);
  }
  target = std::min(target, margin_at(1.0));
  if (margin_at(0.0) >= target) return 0.0;
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (margin_at(mid) >= target ? hi : lo) = mid;
  }
  return hi;
}

Eigen::MatrixXd load_vertices(const Eigen::Ref<const Eigen::MatrixXd>& W_pinv, const Eigen::Ref<const Eigen::VectorXd>& wrench,
                              double mass_margin) {
  if (wrench.size() != 3 && wrench.size() != 6)
    throw std::invalid_argument("load_vertices: expected a planar (3) or spatial (6) wrench, found " +
                                std::to_string(wrench.size()));
  if (W_pinv.cols() != wrench.size()) throw std::invalid_argument("load_vertices: W# and the wrench differ in size");
  if (!(mass_margin >= 0.0 && mass_margin < 1.0))
    throw std::invalid_argument("load_vertices: expected a mass margin in [0, 1), found " + std::to_string(mass_margin));
  const int nt = wrench.size() == 3 ? 2 : 3;  // translational rows
  const int corners = mass_margin > 0.0 ? 4 : 0;
  Eigen::MatrixXd out(W_pinv.rows(), 1 + corners);
  out.col(0) = W_pinv * wrench;
  for (int v = 0; v < corners; ++v) {
    Eigen::VectorXd w = wrench;
    w.head(nt) *= (v & 1) ? 1.0 + mass_margin : 1.0 - mass_margin;
    w.tail(wrench.size() - nt) *= (v & 2) ? 1.0 + mass_margin : 1.0 - mass_margin;
    out.col(1 + v) = W_pinv * w;
  }
  return out;
}

}  // namespace regrasp
