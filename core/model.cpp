#include "core/model.hpp"

#include <cmath>

namespace regrasp {

int Scene::finger_index(const std::string& name) const {
  for (std::size_t i = 0; i < fingers.size(); ++i)
    if (fingers[i].name == name) return static_cast<int>(i);
  return -1;
}

void make_planar_chain(Finger& finger) {
  finger.base_position = Vec3(finger.base.x(), finger.base.y(), 0.0);
  finger.base_rotation = Quat(Eigen::AngleAxisd(finger.base_angle, Vec3::UnitZ()));
  finger.joints.assign(finger.planar_links.size(), SpatialJoint{});
  finger.links.assign(finger.planar_links.size(), SpatialLink{});
  double previous_length = 0.0;
  for (std::size_t i = 0; i < finger.planar_links.size(); ++i) {
    const PlanarLink& pl = finger.planar_links[i];
    finger.joints[i].origin = Vec3(previous_length, 0.0, 0.0);
    finger.joints[i].axis = Vec3::UnitZ();
    finger.links[i].mass = pl.mass;
    finger.links[i].com = Vec3(pl.com * pl.length, 0.0, 0.0);
    // Only the z-z inertia acts in the plane; the other axes carry no motion.
    finger.links[i].inertia = Vec3(0.0, 0.0, pl.inertia).asDiagonal();
    previous_length = pl.length;
  }
  finger.tip = Vec3(previous_length, 0.0, 0.0);
}

Pose Pose::planar(double x, double y, double phi) {
  Pose p;
  p.position = Vec3(x, y, 0.0);
  p.phi = phi;
  p.R = Eigen::AngleAxisd(phi, Vec3::UnitZ()).toRotationMatrix();
  return p;
}

Pose Pose::spatial(const Vec3& position, const Quat& q) {
  Pose p;
  p.position = position;
  p.R = q.normalized().toRotationMatrix();
  return p;
}

Pose Pose::perturbed(const Eigen::Ref<const Eigen::VectorXd>& dx, int dimension) const {
  if (dimension == 2) return planar(position.x() + dx[0], position.y() + dx[1], phi + dx[2]);
  Pose p = *this;
  p.position += dx.head<3>();
  const Vec3 w = dx.segment<3>(3);
  const double angle = w.norm();
  if (angle > 0.0) p.R = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() * R;
  return p;
}

const char* measure_scale_name(MeasureScale scale) {
  return scale == MeasureScale::TimeNormalised ? "time_normalised" : "raw";
}

std::optional<MeasureScale> measure_scale_from_name(const std::string& name) {
  if (name == "raw") return MeasureScale::Raw;
  if (name == "time_normalised") return MeasureScale::TimeNormalised;
  return std::nullopt;
}

}  // namespace regrasp
