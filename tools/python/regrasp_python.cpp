// The Python module `regrasp` (pybind11): the library's entry points on plain Python values.
// Inputs are dicts shaped like the files of core/io/FORMATS.md, or paths to such files; outputs
// are dicts shaped like the command line's JSON (measure's arrays as NumPy arrays). Bad input
// raises regrasp.InputError (a ValueError) with the one-line "path: cause" message of the file
// readers; a task that does not plan raises regrasp.PlanningError (a RuntimeError) with the
// planner's reason. The GIL is released while the library computes.
//
//   measure(grasp) -> {mu_T, singular_values, directions {most_accurate, least_accurate},
//                      joint_angles {finger: array}, weights}          (`regrasp measure`)
//   optimize(problem) -> dict                                           (`regrasp optimize`)
//   plan(task, seed=None, band=True) -> plan dict (regrasp-plan/1)      (`regrasp plan`)
//   verify(plan) -> verification report                                (`regrasp replay`)
//   physics(plan, **options) -> physics report, with "trials" when trials=N is given
//                                                                       (`regrasp replay --physics`)
#include "core/io/json_reader.hpp"
#include "core/io/measure_io.hpp"
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"
#include "core/verify.hpp"
#include "planner/contact_optimizer.hpp"
#include "planner/mu_band.hpp"
#include "planner/optimizer_io.hpp"
#include "planner/physics.hpp"
#include "planner/physics_trials.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace py = pybind11;
using namespace regrasp;

namespace {

struct PlanningError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ---- Python values <-> JSON -------------------------------------------------------------------

io::Json to_json(const py::handle& v, const std::string& path) {
  if (v.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) return v.cast<long long>();
  if (py::isinstance<py::float_>(v)) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::dict>(v)) {
    io::Json o = io::Json::object();
    for (const auto& kv : v.cast<py::dict>()) {
      if (!py::isinstance<py::str>(kv.first))
        throw io::InputError(path, "expected string keys, found " + py::str(py::type::of(kv.first)).cast<std::string>());
      const std::string key = kv.first.cast<std::string>();
      o[key] = to_json(kv.second, path.empty() ? key : path + "." + key);
    }
    return o;
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    io::Json a = io::Json::array();
    std::size_t i = 0;
    for (const auto& x : v) a.push_back(to_json(x, path + "[" + std::to_string(i++) + "]"));
    return a;
  }
  if (py::hasattr(v, "tolist")) return to_json(v.attr("tolist")(), path);  // NumPy arrays and scalars
  throw io::InputError(path, "expected a JSON value, found " + py::str(py::type::of(v)).cast<std::string>());
}

template <typename J>
py::object to_py(const J& j) {
  switch (j.type()) {
    case J::value_t::null: return py::none();
    case J::value_t::boolean: return py::bool_(j.template get<bool>());
    case J::value_t::number_integer: return py::int_(j.template get<long long>());
    case J::value_t::number_unsigned: return py::int_(j.template get<unsigned long long>());
    case J::value_t::number_float: return py::float_(j.template get<double>());
    case J::value_t::string: return py::str(j.template get<std::string>());
    case J::value_t::array: {
      py::list l;
      for (const auto& x : j) l.append(to_py(x));
      return std::move(l);
    }
    case J::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = to_py(it.value());
      return std::move(d);
    }
    default: return py::none();  // binary / discarded: never produced by the library
  }
}

// A dict (or any JSON-shaped value) or a path (str or os.PathLike) to a JSON file.
io::Json document(const py::object& v) {
  const py::module_ os = py::module_::import("os");
  if (py::isinstance<py::str>(v) || py::isinstance(v, os.attr("PathLike")))
    return io::read_file_strict(py::str(os.attr("fspath")(v)).cast<std::string>());
  return to_json(v, "");
}

// ---- the entry points -------------------------------------------------------------------------

py::dict measure(const py::object& grasp) {
  const io::GraspFile g = io::parse_grasp(document(grasp));
  MeasureReport report;
  {
    py::gil_scoped_release release;
    const EvalStatus st = measure_report(g.scene, g.grasp, g.scene.weights, report);
    if (!st.ok())  // io::eval_error_message's "contacts[i]: cause"
      throw io::InputError(st.contact >= 0 ? "contacts[" + std::to_string(st.contact) + "]" : "contacts", st.message());
  }
  const MeasureResult& r = report.raw;
  py::dict d = to_py(io::measure_to_json(g.scene, g.grasp, report));
  d["singular_values"] = py::cast(r.singular_values);
  py::dict dirs;
  dirs["most_accurate"] = py::cast(r.most_accurate);
  dirs["least_accurate"] = py::cast(r.least_accurate);
  d["directions"] = dirs;
  py::dict q;
  for (std::size_t i = 0; i < g.grasp.contacts.size(); ++i)
    q[py::str(g.scene.fingers[static_cast<std::size_t>(g.grasp.contacts[i].finger)].name)] =
        py::cast(Eigen::VectorXd(r.joint_angles.row(static_cast<Eigen::Index>(i)).transpose()));
  d["joint_angles"] = q;
  d["weights"] = py::cast(g.scene.weights);
  if (const auto& t = report.time_normalised) {  // numpy arrays here too; None without a time scale
    py::dict tn = d["time_normalised"].cast<py::dict>();
    tn["singular_values"] = py::cast(t->singular_values);
    py::dict tdirs;
    tdirs["most_accurate"] = py::cast(t->most_accurate);
    tdirs["least_accurate"] = py::cast(t->least_accurate);
    tn["directions"] = tdirs;
  }
  return d;
}

py::dict optimize(const py::object& problem) {
  const planner::OptimizeFile f = planner::parse_optimize_file(document(problem));
  io::Json out;
  {
    py::gil_scoped_release release;
    const planner::OptimizeResult r = planner::optimize_contacts(f.bound());
    if (!r.ok()) throw PlanningError(std::string(planner::status_name(r.status)) + ": " + r.message);
    out = planner::optimize_result_to_json(f, r);
  }
  return to_py(out);
}

// Every plan_task call seeds OMPL's process-wide generator of seeds from its task's
// planner.seed (planner::seed_ompl), so plans from threads that run at once would draw from one
// sequence: they are planned one at a time.
std::mutex plan_mutex;

py::dict plan(const py::object& task_in, std::optional<unsigned> seed, bool band) {
  io::Json doc = document(task_in);
  // seed= overrides planner.seed and is recorded in the plan's embedded task, as `regrasp plan
  // --seed` does.
  if (seed && doc.is_object() && (!doc.contains("planner") || doc["planner"].is_object())) doc["planner"]["seed"] = *seed;
  const Task task = io::parse_task(doc);
  if (task.scene.dimension != 2) throw io::InputError("dimension", "planning supports planar tasks (dimension 2) only");
  io::Json out;
  {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(plan_mutex);
    const auto t0 = std::chrono::steady_clock::now();
    planner::PlanTaskResult r = planner::plan_task(task, doc);
    if (!r.ok) throw PlanningError(r.error);
    if (band) planner::add_plan_band(planner::with_elbows(task, r.elbows), r.plan, planner::BandOptions{});
    r.plan.summary.planning_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out = io::plan_to_json(r.plan);
  }
  return to_py(out);
}

Plan read_plan(const py::object& plan_in) {
  Plan p = io::plan_from_json(document(plan_in));
  io::validate_plan(p);
  return p;
}

py::dict verify(const py::object& plan_in) {
  const Plan p = read_plan(plan_in);
  io::Json out;
  {
    py::gil_scoped_release release;
    out = report_to_json(verify_plan(io::parse_embedded_task(p.task), p));
  }
  return to_py(out);
}

py::dict physics(const py::object& plan_in, const py::kwargs& kwargs) {
  const Plan p = read_plan(plan_in);
  planner::PhysicsOptions o;
  std::optional<int> trials;
  planner::TrialsOptions to;
  for (const auto& kv : kwargs) {
    const std::string key = kv.first.cast<std::string>();
    const py::handle v = kv.second;
    // The value as a T, or an InputError naming the option.
    auto as = [&](auto tag, const char* expected) {
      using T = typename decltype(tag)::type;
      try {
        return v.cast<T>();
      } catch (const py::cast_error&) {
        throw io::InputError(key, std::string("expected ") + expected + ", found " + py::str(py::type::of(v)).cast<std::string>());
      }
    };
    auto number = [&] {
      const double x = as(std::common_type<double>{}, "a number");
      if (!std::isfinite(x)) throw io::InputError(key, "expected a finite number");
      return x;
    };
    auto text = [&] { return as(std::common_type<std::string>{}, "a string"); };
    auto integer = [&] { return as(std::common_type<long long>{}, "an integer"); };
    if (key == "controller") {
      const std::string name = text();
      const auto c = planner::parse_controller(name);
      if (!c) throw io::InputError("controller", "expected \"object\" or \"joint-pd\", found \"" + name + "\"");
      o.controller = *c;
    } else if (key == "timestep") o.timestep = number();
    else if (key == "tracking_frequency") o.tracking_frequency = number();
    else if (key == "object_frequency") o.object_control.frequency = number();
    else if (key == "force_gain") o.object_control.force_gain = number();
    else if (key == "max_squeeze") o.object_control.max_squeeze = number();
    else if (key == "share_floor") o.object_control.share_floor = number();
    else if (key == "seek_speed") o.object_control.seek_speed = number();
    else if (key == "trials") {
      const long long n = integer();
      if (n < 1 || n > 1000000) throw io::InputError("trials", "expected 1 to 1,000,000 trials");
      trials = static_cast<int>(n);
    } else if (key == "seed") {
      const long long n = integer();
      if (n < 0) throw io::InputError("seed", "expected a non-negative integer");
      to.seed = static_cast<std::uint64_t>(n);
    } else if (key == "perturb") {
      try {
        to.ranges = planner::parse_perturbation_ranges(text());
      } catch (const std::invalid_argument& e) {
        std::string why = e.what();  // "--perturb: <key>: <cause>"
        if (why.rfind("--perturb: ", 0) == 0) why.erase(0, 11);
        throw io::InputError("perturb", why);
      }
    } else if (key == "threads") {
      const long long n = integer();
      if (n < 0 || n > 1024) throw io::InputError("threads", "expected 0 (one per core) to 1024");
      to.threads = static_cast<int>(n);
    }
    else if (key == "min_success") to.min_success = number();
    else
      throw py::type_error("physics() got an unexpected keyword argument '" + key +
                           "' (controller, timestep, tracking_frequency, object_frequency, force_gain, max_squeeze, "
                           "share_floor, seek_speed, trials, seed, perturb, threads, min_success)");
  }
  if (!(o.timestep > 0.0)) throw io::InputError("timestep", "expected > 0");
  io::Json out;
  {
    py::gil_scoped_release release;
    try {
      if (trials) {
        to.trials = *trials;
        const planner::TrialsReport tr = planner::run_physics_trials(p, o, to);
        out = planner::physics_report_to_json(tr.nominal);
        out["trials"] = planner::trials_report_to_json(tr);
      } else {
        out = planner::physics_report_to_json(planner::simulate_plan(p, o));
      }
    } catch (const planner::PhysicsError& e) {
      throw PlanningError(e.what());
    }
  }
  return to_py(out);
}

}  // namespace

PYBIND11_MODULE(regrasp, m) {
  m.doc() = "regrasp: the task-oriented accuracy measure mu_T, contact optimisation, regrasp planning, "
            "verification and physics replay (see the module's functions)";
  py::register_exception<io::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<PlanningError>(m, "PlanningError", PyExc_RuntimeError);
  m.def("measure", &measure, py::arg("grasp"),
        "mu_T of a grasp (a dict like a grasp file, or its path): {mu_T, singular_values, directions, joint_angles, "
        "weights}, the arrays as NumPy arrays");
  m.def("optimize", &optimize, py::arg("problem"),
        "place the free contacts to maximise mu_T (a dict like `regrasp optimize`'s file, or its path)");
  m.def("plan", &plan, py::arg("task"), py::arg("seed") = py::none(), py::arg("band") = true,
        "plan a task (a dict like a task file, or its path); returns the plan (regrasp-plan/1) as a dict. seed: "
        "the task's planner.seed by default; one seed per process (OMPL's generator)");
  m.def("verify", &verify, py::arg("plan"), "verify a plan (a dict or a path); returns the report");
  m.def("physics", &physics, py::arg("plan"),
        "replay a plan in MuJoCo; options: controller, timestep, tracking_frequency, object_frequency, force_gain, "
        "max_squeeze, share_floor, seek_speed, trials, seed, perturb, threads, min_success");
}
