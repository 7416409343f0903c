#include "planner/task_io.hpp"

#include "core/io/scene_io.hpp"
#include "core/io/scene_writer.hpp"

#include <string>

namespace regrasp::io {

Task read_task(const Node& root) {
  Task t;
  static_cast<ManipulationTask&>(t) = read_manipulation_task(root);
  const Node motion = root.get("motion");
  if (auto pl = root.find("planner")) {
    pl->allow_only({"seed", "time_limit", "iterations", "sample_rate", "objective", "measure", "cells_per_face",
                    "require_improvement", "servo_frequency", "min_stiffness_ratio", "squeeze_margin",
                    "friction_margin", "mass_margin", "handover_time", "max_extra_regrasps"});
    for (const char* key : {"friction_margin", "mass_margin"})
      if (auto s = pl->find(key)) {
        const double v = s->number();
        if (!(v >= 0.0 && v < 1.0)) s->fail("expected a fraction from 0 to below 1, found " + brief(s->value()));
        (std::string(key) == "friction_margin" ? t.planner.friction_margin : t.planner.mass_margin) = v;
      }
    if (auto s = pl->find("handover_time")) {
      const double v = s->number();
      if (!(v >= 0.0 && v <= 10.0)) s->fail("expected a time from 0 to 10 s, found " + brief(s->value()));
      t.planner.handover_time = v;
    }
    if (auto s = pl->find("max_extra_regrasps")) {
      const unsigned n = s->count();
      if (n > 8) s->fail("expected a count from 0 to 8, found " + std::to_string(n));
      t.planner.max_extra_regrasps = static_cast<int>(n);
    }
    if (auto s = pl->find("squeeze_margin")) {
      const double v = s->number();
      if (!(v >= 0.0 && v <= 1e6)) s->fail("expected a force from 0 to 1e6 N, found " + brief(s->value()));
      t.planner.squeeze_margin = v;
    }
    if (auto s = pl->find("servo_frequency")) {
      if (t.scene.dimension != 2) s->fail("the servo stability check is planar only");
      t.planner.servo_frequency = s->positive();
    }
    if (auto s = pl->find("min_stiffness_ratio")) {
      const double v = s->number();
      if (!(v >= 0.0 && v <= 1.0)) s->fail("expected a number from 0 to 1, found " + brief(s->value()));
      t.planner.min_stiffness_ratio = v;
    }
    if (auto s = pl->find("seed")) t.planner.seed = s->count();
    if (auto s = pl->find("time_limit")) t.planner.time_limit = s->positive();
    if (auto s = pl->find("iterations")) t.planner.iterations = static_cast<int>(s->count());
    if (auto s = pl->find("sample_rate")) t.planner.sample_rate = s->positive();
    if (auto s = pl->find("require_improvement")) t.planner.require_improvement = s->boolean();
    if (auto s = pl->find("cells_per_face")) {
      const unsigned n = s->count();
      if (n < 1 || n > 64) s->fail("expected a count from 1 to 64, found " + std::to_string(n));
      t.planner.cells_per_face = static_cast<int>(n);
    }
    if (auto s = pl->find("objective")) {
      const std::optional<Objective> o = objective_from_name(s->string());
      if (!o) s->fail("expected \"paper\" or \"min_mu\", found " + brief(s->value()));
      t.planner.objective = *o;
    }
    if (auto s = pl->find("measure")) t.planner.measure = read_measure_scale(*s, t.scene);
  }
  // The plan holds duration x sample_rate + 1 samples, each with the whole hand's state: a bound
  // that keeps a typo (1e9 Hz, a duration in ms) from exhausting memory.
  const double samples = t.motion.duration * t.planner.sample_rate;
  if (!(samples <= kMaxPlanSamples)) {
    const std::string why = "the plan would hold " + brief(Json(samples)) + " samples (duration " +
                            brief(Json(t.motion.duration)) + " s x sample_rate " +
                            brief(Json(t.planner.sample_rate)) + " Hz), more than " +
                            std::to_string(static_cast<long>(kMaxPlanSamples));
    const auto pl = root.find("planner");
    const auto rate = pl ? pl->find("sample_rate") : std::nullopt;
    if (rate) rate->fail(why);
    motion.get("duration").fail(why);
  }
  return t;
}

Task parse_task(const Json& doc) { return parse_task_at(doc, ""); }

Task parse_task_at(const Json& doc, const std::string& root_path) { return read_task(Node(doc, root_path)); }

Task parse_embedded_task(const Json& doc) {
  Task task = parse_task_at(doc, "task");
  require_named_elbows(task.scene, "task");
  return task;
}

Task read_task_file(const std::string& filename) { return parse_task(read_file_strict(filename)); }

Json task_to_json(const Task& t) {
  Json out = manipulation_task_to_json(t);
  const PlannerSettings& pl = t.planner;
  Json planner = {{"seed", pl.seed},
                  {"time_limit", pl.time_limit},
                  {"iterations", pl.iterations},
                  {"sample_rate", pl.sample_rate},
                  {"objective", objective_name(pl.objective)},
                  {"cells_per_face", pl.cells_per_face},
                  {"require_improvement", pl.require_improvement},
                  {"min_stiffness_ratio", pl.min_stiffness_ratio},
                  {"friction_margin", pl.friction_margin},
                  {"mass_margin", pl.mass_margin},
                  {"handover_time", pl.handover_time},
                  {"max_extra_regrasps", pl.max_extra_regrasps}};
  if (pl.squeeze_margin) planner["squeeze_margin"] = *pl.squeeze_margin;
  if (pl.servo_frequency > 0.0) planner["servo_frequency"] = pl.servo_frequency;
  if (pl.measure != MeasureScale::Raw) planner["measure"] = measure_scale_name(pl.measure);
  out["planner"] = planner;
  return out;
}


void validate(const Task& task) { (void)parse_task(task_to_json(task)); }

}  // namespace regrasp::io
