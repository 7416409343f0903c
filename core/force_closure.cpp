// Force closure (core/contact.hpp): the friction cones' edge wrenches and the Ferrari-Canny
// epsilon of their convex hull (Qhull), core/MODEL.md "Feasibility".
#include "core/contact.hpp"

#include "core/constants.hpp"
#include "core/shape.hpp"

#include <Eigen/Dense>

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <vector>

namespace regrasp {

Eigen::MatrixXd cone_edge_wrenches(const Eigen::Ref<const Eigen::MatrixXd>& points,
                                   const Eigen::Ref<const Eigen::MatrixXd>& normals,
                                   const ForceClosureOptions& o) {
  const int c = static_cast<int>(normals.rows()), K = static_cast<int>(normals.cols());
  if ((c != 2 && c != 3) || points.rows() != c || points.cols() != K)
    throw std::invalid_argument("cone_edge_wrenches: expected points and normals of equal size c x K, c = 2 or 3");
  if (!(o.mu >= 0.0) || !std::isfinite(o.mu)) throw std::invalid_argument("force closure: expected mu >= 0");
  if (!(o.characteristic_length > 0.0) || !std::isfinite(o.characteristic_length))
    throw std::invalid_argument("force closure: expected a characteristic length > 0");
  if (c == 3 && o.cone_edges < 3) throw std::invalid_argument("force closure: expected cone_edges >= 3");
  if (!points.allFinite()) throw std::invalid_argument("force closure: contact points are not finite");
  for (int k = 0; k < K; ++k) check_unit_normal(normals.col(k));
  const double rho = o.characteristic_length;
  if (c == 2) {
    Eigen::MatrixXd w(3, 2 * K);
    for (int k = 0; k < K; ++k) {
      const Vec2 n = normals.col(k), a = points.col(k);
      const Vec2 tau(-n.y(), n.x());
      for (int e = 0; e < 2; ++e) {
        const Vec2 f = n + (e == 0 ? 1.0 : -1.0) * o.mu * tau;
        w.col(2 * k + e) << f, (a.x() * f.y() - a.y() * f.x()) / rho;
      }
    }
    return w;
  }
  const int m = o.cone_edges;
  Eigen::MatrixXd w(6, m * K);
  for (int k = 0; k < K; ++k) {
    const Vec3 n = normals.col(k), a = points.col(k);
    Vec3 t1, t2;
    tangent_basis(n, t1, t2);
    for (int j = 0; j < m; ++j) {
      const double ang = 2.0 * kPi * j / m;
      const Vec3 f = n + o.mu * (std::cos(ang) * t1 + std::sin(ang) * t2);
      w.col(m * k + j) << f, a.cross(f) / rho;
    }
  }
  return w;
}

namespace {

// Qhull writes its diagnostics to errfile (stderr when null): to /dev/null, opened once per
// thread and closed when the thread ends. Opened per hull, the open and close cost a fifth of
// the hull's own time.
struct DiagnosticsSink {
  FILE* file = nullptr;
  DiagnosticsSink() : file(std::fopen("/dev/null", "w")) {
    if (!file) file = std::tmpfile();
  }
  ~DiagnosticsSink() {
    if (file) std::fclose(file);
  }
  DiagnosticsSink(const DiagnosticsSink&) = delete;
  DiagnosticsSink& operator=(const DiagnosticsSink&) = delete;
};

FILE* diagnostics_sink() {
  thread_local DiagnosticsSink sink;
  return sink.file;
}

}  // namespace

ForceClosureResult hull_epsilon(const Eigen::Ref<const Eigen::MatrixXd>& points) {
  ForceClosureResult res;
  const int dim = static_cast<int>(points.rows()), count = static_cast<int>(points.cols());
  res.wrenches = count;
  if (!points.allFinite()) throw std::invalid_argument("hull_epsilon: points are not finite");
  if (dim < 2 || count < dim + 1) return res;  // Degenerate
  std::vector<coordT> coords(static_cast<std::size_t>(dim) * count);
  for (int j = 0; j < count; ++j)
    for (int i = 0; i < dim; ++i) coords[static_cast<std::size_t>(j) * dim + i] = points(i, j);
  FILE* sink = diagnostics_sink();
  qhT qh_storage;
  qhT* qh = &qh_storage;
  qh_zero(qh, sink);
  char flags[] = "qhull Qt";
  const int exitcode = qh_new_qhull(qh, dim, count, coords.data(), False, flags, nullptr, sink);
  if (exitcode == 0) {
    double eps = std::numeric_limits<double>::infinity();
    int facets = 0;
    facetT* facet;
    FORALLfacets {
      // Outward unit normal: normal.x + offset <= 0 inside, so -offset is the origin's distance.
      eps = std::min(eps, -static_cast<double>(facet->offset));
      ++facets;
    }
    res.facets = facets;
    if (facets > 0 && std::isfinite(eps)) {
      res.epsilon = eps;
      // Strictly inside: a positive distance above round-off of the hull (Qhull's own
      // distance-round-off estimate, qh->DISTround).
      res.code = eps > std::max(static_cast<double>(qh->DISTround), 1e-12) ? ClosureCode::Closure
                                                                          : ClosureCode::NotClosure;
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  return res;
}

ForceClosureResult force_closure(const Eigen::Ref<const Eigen::MatrixXd>& points,
                                 const Eigen::Ref<const Eigen::MatrixXd>& normals,
                                 const ForceClosureOptions& options) {
  return hull_epsilon(cone_edge_wrenches(points, normals, options));
}

double characteristic_length(const ShapeSpec& shape, int dimension) {
  if (dimension == 2) return PlanarShape(shape).bounding_radius();
  if (dimension == 3) return SpatialShape(shape).bounding_radius();
  throw std::invalid_argument("characteristic_length: expected dimension 2 or 3");
}

}  // namespace regrasp
