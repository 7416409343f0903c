// The physics replay's model (planner/physics.hpp, "The model"): the MJCF text of the task's
// hand and object (build_mjcf), MuJoCo's compiler and message handlers, and MuJoCo's view of the
// compiled model at a plan sample (model_terms). Conventions: core/MODEL.md's planar frames and
// fingers (the plane is x-y; q1 from the base x axis, q2 relative to link 1; a link's mass centre
// at com * length), the task's fields and units as core/io/FORMATS.md "Task file" gives them.
#include "planner/physics_internal.hpp"
#include "core/shape.hpp"
#include "planner/mu_band.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <sstream>
#include <vector>

namespace regrasp::planner {
namespace detail {

// ---- MuJoCo plumbing ----------------------------------------------------------------------------

// MuJoCo's default handlers print, append to MUJOCO_LOG.TXT in the working directory and (errors)
// exit the process. Warnings are counted in mjData::warning anyway, so the handler only keeps the
// first text; an error becomes a PhysicsError.
thread_local std::string* warning_sink = nullptr;

namespace {

void on_mujoco_warning(const char* msg) {
  if (warning_sink && warning_sink->empty()) *warning_sink = msg;
}
void on_mujoco_error(const char* msg) { throw PhysicsError(std::string("MuJoCo: ") + msg); }
void install_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_warning = on_mujoco_warning;
    mju_user_error = on_mujoco_error;
  });
}

}  // namespace

ModelPtr load_mjcf(const std::string& xml) {
  install_handlers();
  // Replays may run in parallel (planner/physics_trials.hpp); MuJoCo's XML parser and compiler
  // are not documented as thread-safe, so models are loaded one at a time (a small part of a
  // replay's time).
  static std::mutex parser;
  const std::lock_guard<std::mutex> lock(parser);
  const char* name = "regrasp_physics.xml";
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0)
    throw PhysicsError("MuJoCo: cannot create the model file in memory");
  const int i = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[i], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (!m) throw PhysicsError(std::string("MuJoCo refused the model: ") + error);
  return ModelPtr(m);
}

// ---- MJCF text ---------------------------------------------------------------------------------

namespace {

// The shortest of %.15g .. %.17g that reads back as exactly v.
std::string num(double v) {
  char buf[32];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string nums(std::initializer_list<double> vs) {
  std::string out;
  for (double v : vs) out += (out.empty() ? "" : " ") + num(v);
  return out;
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace

ModelSpec model_spec(const Task& task, const Plan& plan, const PhysicsOptions& o) {
  check_plan_fits_task(task, plan);
  ModelSpec s{task};
  s.length = object_length(s.task.scene.object.shape);
  s.rho = o.tip_radius * s.length;
  if (!(s.rho > 0.0)) throw PhysicsError("physics: the fingertip radius must be > 0");
  const PhysicsPerturbation& p = o.perturbation;
  if (!(p.friction > -1.0 && p.mass > -1.0 && p.inertia > -1.0))
    throw PhysicsError("physics: a perturbation scales friction, mass or inertia to zero or below");
  return s;
}

namespace {

// Convex CCW polygon moved inwards by d: every edge line shifted along its inward normal, the new
// vertices where consecutive shifted lines meet.
std::vector<Vec2> inset_polygon(const std::vector<Vec2>& v, double d) {
  const int n = static_cast<int>(v.size());
  std::vector<Vec2> normal(n);
  std::vector<double> offset(n);
  for (int i = 0; i < n; ++i) {
    const Vec2 e = (v[(i + 1) % n] - v[i]).normalized();
    normal[i] = Vec2(-e.y(), e.x());  // left of a CCW edge: inwards
    offset[i] = normal[i].dot(v[i]) + d;
  }
  std::vector<Vec2> out(n);
  for (int i = 0; i < n; ++i) {
    const int a = (i + n - 1) % n, b = i;  // the edges meeting at vertex i
    Eigen::Matrix2d A;
    A.row(0) = normal[a].transpose();
    A.row(1) = normal[b].transpose();
    out[i] = A.inverse() * Vec2(offset[a], offset[b]);
  }
  // The inset must still be a convex CCW polygon (d small against every edge).
  for (int i = 0; i < n; ++i) {
    const Vec2 e0 = out[(i + 1) % n] - out[i], e1 = out[(i + 2) % n] - out[(i + 1) % n];
    if (e0.x() * e1.y() - e0.y() * e1.x() <= 0.0 || e0.dot(v[(i + 1) % n] - v[i]) <= 0.0)
      throw PhysicsError("physics: the object polygon is too small for the fingertip radius");
  }
  return out;
}

// <asset> content (the object's mesh) and the object's collision <geom>, from the shape's
// collider (PlanarShape::collider). A polygon (a box is the polygon of its corners) is an extruded
// convex mesh, collided through libccd: unlike MuJoCo's analytic sphere-box collider, which reports
// the sphere's radius as the depth once the sphere's centre is inside the box, it gives the right
// depth however deep a fingertip arrives (a regrasping fingertip can arrive inside when the
// object's pose error has moved the surface towards it). On the example plan the two agree to
// 0.01 mm. A disc is a sphere.
void object_geom(const ModelSpec& s, std::string& asset, std::string& geom) {
  const ShapeSpec& shape = s.task.scene.object.shape;
  const double hz = 0.1 * s.length;  // thickness out of the plane: any value, contacts lie at z = 0
  const double rho = s.rho;
  const std::string common = "name=\"object\" contype=\"0\" conaffinity=\"1\" rgba=\"0.85 0.6 0.2 1\"";
  auto mesh = [&](const std::vector<Vec2>& v) {
    std::string vertex;
    for (double z : {-hz, hz})
      for (const Vec2& p : inset_polygon(v, rho)) vertex += (vertex.empty() ? "" : "  ") + nums({p.x(), p.y(), z});
    asset = "  <asset>\n    <mesh name=\"object\" vertex=\"" + vertex + "\"/>\n  </asset>\n";
    geom = "<geom " + common + " type=\"mesh\" mesh=\"object\"/>";
  };
  const PlanarCollider c = PlanarShape(shape).collider();
  if (!c.polygon.empty()) {
    mesh(c.polygon);
    return;
  }
  if (c.disc_radius <= rho) throw PhysicsError("physics: the object is too small for the fingertip radius");
  // A sphere: in the plane z = 0 it is the disc, like a cylinder, with an exact collider.
  geom = "<geom " + common + " type=\"sphere\" size=\"" + num(c.disc_radius - rho) + "\"/>";
}

}  // namespace

std::string mjcf_text(const Plan& plan, const ModelSpec& s, const PhysicsOptions& o) {
  const Scene& scene = s.task.scene;
  const PhysicsPerturbation& pert = o.perturbation;  // scales of exactly 1 when unperturbed
  const double mu = scene.object.friction * (1.0 + pert.friction);
  const double mass = scene.object.mass * (1.0 + pert.mass);
  const double inertia = scene.object.inertia_planar * (1.0 + pert.inertia);
  std::string asset, geom;
  object_geom(s, asset, geom);
  std::ostringstream x;
  x << "<mujoco model=\"regrasp physics replay\">\n"
    << "  <!-- The physics replay's model of a plan (regrasp replay, planner/physics.hpp), built\n"
    << "       from the plan's task; planar: the plane is x-y. Fingertip spheres of radius\n"
    << "       " << num(s.rho) << " m are centred on the fingertip points; the object's collision shape is\n"
    << "       inset by that radius. Only fingertips touch the object; during the replay only a holding\n"
    << "       fingertip does (its contype is switched at the plan's events). Links and fingertips never\n"
    << "       touch each other. Keyframe plan_start: the plan's first sample. -->\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    << "  <option timestep=\"" << num(o.timestep) << "\" gravity=\""
    << nums({scene.gravity.x(), scene.gravity.y(), 0.0}) << "\" cone=\"elliptic\" impratio=\""
    << num(o.impratio) << "\" integrator=\"Euler\" solver=\"Newton\"/>\n"
    << "  <default>\n"
    << "    <geom contype=\"0\" conaffinity=\"0\" condim=\"3\" friction=\"" << nums({mu, 0.0, 0.0})
    << "\" solref=\"" << nums({o.contact_timeconst, o.contact_dampratio}) << "\" solimp=\""
    << nums({o.solimp_dmin, o.solimp_dmax, o.solimp_width * s.length}) << "\"/>\n"
    << "    <joint limited=\"false\" damping=\"0\" armature=\"0\"/>\n"
    << "  </default>\n"
    << asset << "  <worldbody>\n"
    << "    <body name=\"object\" pos=\"0 0 0\">\n"
    << "      <joint name=\"object/x\" type=\"slide\" axis=\"1 0 0\"/>\n"
    << "      <joint name=\"object/y\" type=\"slide\" axis=\"0 1 0\"/>\n"
    << "      <joint name=\"object/phi\" type=\"hinge\" axis=\"0 0 1\"/>\n"
    << "      <inertial pos=\"0 0 0\" mass=\"" << num(mass) << "\" diaginertia=\""
    << nums({inertia, inertia, inertia}) << "\"/>\n"
    << "      " << geom << "\n"
    << "    </body>\n";
  std::ostringstream act;
  for (const Finger& f : scene.fingers) {
    const std::string n = xml_escape(f.name);
    x << "    <body name=\"" << n << "/link1\" pos=\"" << nums({f.base.x(), f.base.y(), 0.0})
      << "\" axisangle=\"" << nums({0.0, 0.0, 1.0, f.base_angle}) << "\">\n";
    std::string indent = "      ";
    for (int i = 0; i < 2; ++i) {
      const PlanarLink& l = f.planar_links[i];
      const double r = f.link_radius > 0.0 ? f.link_radius : 0.02 * l.length;
      if (i == 1) x << indent << "<body name=\"" << n << "/link2\" pos=\"" << nums({f.planar_links[0].length, 0.0, 0.0}) << "\">\n";
      if (i == 1) indent += "  ";
      x << indent << "<joint name=\"" << n << "/q" << i + 1 << "\" type=\"hinge\" axis=\"0 0 1\"/>\n"
        << indent << "<inertial pos=\"" << nums({l.com * l.length, 0.0, 0.0}) << "\" mass=\"" << num(l.mass)
        << "\" diaginertia=\"" << nums({l.inertia, l.inertia, l.inertia}) << "\"/>\n"
        << indent << "<geom type=\"capsule\" fromto=\"" << nums({0.0, 0.0, 0.0, l.length, 0.0, 0.0})
        << "\" size=\"" << num(r) << "\" rgba=\"0.4 0.5 0.7 1\"/>\n";
      if (i == 1)
        x << indent << "<geom name=\"" << n << "/tip\" type=\"sphere\" pos=\"" << nums({l.length, 0.0, 0.0})
          << "\" size=\"" << num(s.rho) << "\" contype=\"1\" conaffinity=\"0\" rgba=\"0.8 0.2 0.2 1\"/>\n"
          << indent << "<site name=\"" << n << "/tip\" pos=\"" << nums({l.length, 0.0, 0.0}) << "\"/>\n";
      const bool limited = static_cast<int>(f.torque_limits.size()) > i;
      act << "    <motor name=\"" << n << "/q" << i + 1 << "\" joint=\"" << n << "/q" << i + 1 << "\" gear=\"1\"";
      if (limited) act << " ctrllimited=\"true\" ctrlrange=\"" << nums({-f.torque_limits[i], f.torque_limits[i]}) << "\"";
      else act << " ctrllimited=\"false\"";
      act << "/>\n";
    }
    x << "      </body>\n    </body>\n";
  }
  x << "  </worldbody>\n  <actuator>\n" << act.str() << "  </actuator>\n";
  // The plan's first sample as a keyframe (qpos: object x, y, phi, then each finger's q1, q2), so
  // that a viewer can start where the replay starts.
  if (!plan.samples.empty()) {
    const PlanSample& s0 = plan.samples.front();
    std::string qpos = nums({s0.pose.position.x(), s0.pose.position.y(), s0.pose.phi});
    for (const Finger& f : scene.fingers)
      for (int i = 0; i < 2; ++i) {
        const auto it = std::find(plan.joint_names.begin(), plan.joint_names.end(), f.name + "/q" + std::to_string(i + 1));
        qpos += " " + num(it == plan.joint_names.end() ? 0.0 : s0.q[it - plan.joint_names.begin()]);
      }
    x << "  <keyframe>\n    <key name=\"plan_start\" time=\"" << num(s0.t) << "\" qpos=\"" << qpos << "\"/>\n  </keyframe>\n";
  }
  x << "</mujoco>\n";
  return x.str();
}

}  // namespace detail

std::string build_mjcf(const Task& task, const Plan& plan, const PhysicsOptions& options) {
  return detail::mjcf_text(plan, detail::model_spec(task, plan, options), options);
}

PhysicsModelTerms model_terms(const Task& task, const Plan& plan, int sample, const PhysicsOptions& o) {
  const detail::ModelSpec spec = detail::model_spec(task, plan, o);
  const Scene& scene = spec.task.scene;
  if (sample < 0 || sample >= static_cast<int>(plan.samples.size())) throw PhysicsError("physics: no such sample");
  detail::ModelPtr model = detail::load_mjcf(detail::mjcf_text(plan, spec, o));
  mjModel* m = model.get();
  detail::DataPtr data(mj_makeData(m));
  mjData* d = data.get();
  const PlanSample& s = plan.samples[sample];
  const int nj = static_cast<int>(plan.joint_names.size());
  std::vector<int> dadr(nj);
  for (int a = 0; a < nj; ++a) {
    const int j = mj_name2id(m, mjOBJ_JOINT, plan.joint_names[a].c_str());
    if (j < 0) throw PhysicsError("physics: model has no joint " + plan.joint_names[a]);
    d->qpos[m->jnt_qposadr[j]] = s.q[a];
    d->qvel[m->jnt_dofadr[j]] = s.qd[a];
    dadr[a] = m->jnt_dofadr[j];
  }
  const int obj = mj_name2id(m, mjOBJ_JOINT, "object/x");
  d->qpos[m->jnt_qposadr[obj]] = s.pose.position.x();
  d->qpos[m->jnt_qposadr[obj] + 1] = s.pose.position.y();
  d->qpos[m->jnt_qposadr[obj] + 2] = s.pose.phi;
  mj_forward(m, d);
  std::vector<mjtNum> M(static_cast<std::size_t>(m->nv) * m->nv);
  mj_fullM(m, M.data(), d->qM);
  PhysicsModelTerms t;
  t.M.resize(nj, nj);
  t.bias.resize(nj);
  for (int a = 0; a < nj; ++a) {
    t.bias[a] = d->qfrc_bias[dadr[a]];
    for (int b = 0; b < nj; ++b) t.M(a, b) = M[static_cast<std::size_t>(dadr[a]) * m->nv + dadr[b]];
  }
  const int nf = static_cast<int>(scene.fingers.size());
  t.tips.resize(nf, 2);
  for (int j = 0; j < nf; ++j) {
    const int site = mj_name2id(m, mjOBJ_SITE, (scene.fingers[j].name + "/tip").c_str());
    t.tips(j, 0) = d->site_xpos[3 * site];
    t.tips(j, 1) = d->site_xpos[3 * site + 1];
  }
  const int body = mj_name2id(m, mjOBJ_BODY, "object");
  t.object_mass = m->body_mass[body];
  t.object_inertia = m->body_inertia[3 * body + 2];
  return t;
}

}  // namespace regrasp::planner
