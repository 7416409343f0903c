#!/usr/bin/env python3
"""Generates the bad-input catalogue: one input file per case plus CASE.expect holding the
substring the one-line error must contain. Generated files: do not edit them; to regenerate run
    python3 tests/data/bad/make_catalogue.py
Each case derives from a shipped, valid file (tasks/*.json; servos_too_soft from the test fixture
tests/data/tasks/baton_stiff_servos.json) by one mutation, so a case tests
exactly one cause. tests/cli/test_bad_input.cpp runs every case through the command named by its
folder (grasp/: `regrasp measure`, task/: `regrasp plan`, plan/: `regrasp replay --report` and
`regrasp export` in both formats). plan/ cases derive from plan_base.json, the fixture
tests/data/plans/peg_regrasp.plan.json cut to every 50th sample (3 samples, 1 s apart, still a
plan the reader accepts: the test checks that first). A plan/ case whose cause only one command
sees has CASE.commands naming the ones to run (replay, joint-trajectory, csv)."""
import copy, json, os, shutil

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.abspath(os.path.join(here, "..", "..", ".."))
grasp = json.load(open(os.path.join(root, "tasks", "peg_in_hole_grasp.json")))
spatial = json.load(open(os.path.join(root, "tasks", "nda_box_grasp.json")))
task = json.load(open(os.path.join(root, "tasks", "baton_twirl.json")))
# The baton's earlier geometry, whose last grasp only stiff servos hold (servos_too_soft).
stiff = json.load(open(os.path.join(root, "tests", "data", "tasks", "baton_stiff_servos.json")))
fixture = json.load(open(os.path.join(root, "tests", "data", "plans", "peg_regrasp.plan.json")))

def out_dir(kind):
    d = os.path.join(here, kind)
    os.makedirs(d, exist_ok=True)
    return d

def write_raw(kind, name, data, expect):
    d = out_dir(kind)
    with open(os.path.join(d, name + ".json"), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
    with open(os.path.join(d, name + ".expect"), "w") as f:
        f.write(expect + "\n")

def write(kind, name, doc, expect, commands=None):
    write_raw(kind, name, json.dumps(doc, indent=1, allow_nan=False), expect)
    if commands:
        with open(os.path.join(out_dir(kind), name + ".commands"), "w") as f:
            f.write(commands + "\n")

def mutate(base, fn):
    d = copy.deepcopy(base)
    fn(d)
    return d

for kind in ("grasp", "task", "plan"):
    shutil.rmtree(os.path.join(here, kind), ignore_errors=True)

G = "grasp"
text = json.dumps(grasp, indent=1)
write_raw(G, "empty_file", b"", "empty file")
write_raw(G, "truncated", text[: len(text) // 2], "malformed JSON")
write_raw(G, "non_utf8", text.replace('"left"', '"l\xe9ft"', 1).encode("latin-1"), "malformed JSON")
write_raw(G, "deep_nesting", "[" * 100000 + "]" * 100000, "nesting deeper than 64")
write_raw(G, "duplicate_key", text.replace('"friction": 0.5', '"friction": 0.5, "friction": 0.7', 1), 'object.friction: duplicate key "friction"')
write_raw(G, "nan_literal", text.replace('"mass": 1', '"mass": NaN', 1), "malformed JSON")
write_raw(G, "infinity_literal", text.replace('"mass": 1', '"mass": Infinity', 1), "malformed JSON")
write_raw(G, "number_overflow", text.replace('"mass": 1', '"mass": 1e400', 1), "number overflow")
write(G, "top_level_array", [grasp], "(root): expected an object")
write(G, "wrong_type_mass", mutate(grasp, lambda d: d["object"].__setitem__("mass", "heavy")), "object.mass: expected a number, found a string")
write(G, "wrong_type_fingers", mutate(grasp, lambda d: d["hand"].__setitem__("fingers", {})), "hand.fingers: expected an array")
write(G, "narrowing_dimension", mutate(grasp, lambda d: d.__setitem__("dimension", 2.5)), "dimension: expected an integer, found 2.5")
write(G, "narrowing_elbow", mutate(grasp, lambda d: d["hand"]["fingers"][0].__setitem__("elbow", 0.5)), "hand.fingers[0].elbow: expected an integer")
write(G, "bad_elbow", mutate(grasp, lambda d: d["hand"]["fingers"][0].__setitem__("elbow", 0)), "hand.fingers[0].elbow: expected +1 or -1")
write(G, "auto_elbow", mutate(grasp, lambda d: d["hand"]["fingers"][0].__setitem__("elbow", "auto")), 'hand.fingers[0].elbow: "auto" is for the tasks of regrasp plan')
write(G, "bad_dimension", mutate(grasp, lambda d: d.__setitem__("dimension", 4)), "dimension: expected 2 or 3")
write(G, "unknown_top_level_field", mutate(grasp, lambda d: d.__setitem__("contact", [])), 'contact: unknown field "contact"')
write(G, "unknown_link_field", mutate(grasp, lambda d: d["hand"]["fingers"][1]["links"][0].__setitem__("lenght", 1)), 'hand.fingers[1].links[0].lenght: unknown field')
write(G, "missing_pose", mutate(grasp, lambda d: d.pop("pose")), "pose: missing required field")
write(G, "missing_link_mass", mutate(grasp, lambda d: d["hand"]["fingers"][0]["links"][1].pop("mass")), "hand.fingers[0].links[1].mass: missing required field")
write(G, "duplicate_finger_names", mutate(grasp, lambda d: d["hand"]["fingers"][1].__setitem__("name", "left")), 'hand.fingers[1].name: duplicate finger name "left"')
write(G, "contact_unknown_finger", mutate(grasp, lambda d: d["contacts"][1].__setitem__("finger", "thumb")), 'contacts[1].finger: contact names unknown finger "thumb"')
write(G, "finger_in_contact_twice", mutate(grasp, lambda d: d["contacts"][1].__setitem__("finger", "left")), 'contacts[1].finger: finger "left" is in contact twice')
write(G, "friction_zero", mutate(grasp, lambda d: d["object"].__setitem__("friction", 0)), "object.friction: expected a number > 0")
write(G, "friction_negative", mutate(grasp, lambda d: d["object"].__setitem__("friction", -0.5)), "object.friction: expected a number > 0")
write(G, "mass_zero", mutate(grasp, lambda d: d["object"].__setitem__("mass", 0)), "object.mass: expected a number > 0")
write(G, "inertia_negative", mutate(grasp, lambda d: d["object"].__setitem__("inertia", -1)), "object.inertia: expected a number > 0")
write(G, "link_mass_negative", mutate(grasp, lambda d: d["hand"]["fingers"][0]["links"][0].__setitem__("mass", -1)), "hand.fingers[0].links[0].mass: expected a number > 0")
write(G, "link_length_zero", mutate(grasp, lambda d: d["hand"]["fingers"][0]["links"][0].__setitem__("length", 0)), "hand.fingers[0].links[0].length: expected a number > 0")
write(G, "weight_zero", mutate(grasp, lambda d: d.__setitem__("weights", [20, 0, 20])), "weights[1]: expected a number > 0")
write(G, "weights_wrong_count", mutate(grasp, lambda d: d.__setitem__("weights", [20, 1])), "weights: expected an array of 3 elements")
write(G, "box_size_negative", mutate(grasp, lambda d: d["object"]["shape"].__setitem__("size", [1, -2])), "object.shape.size[1]: expected a number > 0")
write(G, "unknown_shape", mutate(grasp, lambda d: d["object"]["shape"].__setitem__("type", "cube")), 'object.shape.type: unknown shape type "cube"')
write(G, "contact_off_boundary", mutate(grasp, lambda d: d["contacts"][0].__setitem__("point", [-0.4, 0.5])), "contacts[0].point: contact point is not on the object's boundary")
write(G, "no_contacts", mutate(grasp, lambda d: d.__setitem__("contacts", [])), "contacts: expected at least one contact")
write(G, "unreachable_contact", mutate(grasp, lambda d: d.__setitem__("pose", [0, 2.0, 0])), "contacts[0]: contact point unreachable")
write(G, "stretched_singularity", mutate(grasp, lambda d: d.__setitem__("pose", [0, 1.5, 0])), "contacts[0]: finger Jacobian J is singular")
write(G, "degenerate_W_spatial_two_contacts", mutate(spatial, lambda d: d["contacts"].pop()), "contacts: grasp matrix W is rank deficient")
write(G, "non_unit_quaternion", mutate(spatial, lambda d: d["pose"].__setitem__("quaternion", [1, 0.1, 0, 0])), "pose.quaternion: expected a unit quaternion")
write(G, "spatial_axis_not_unit", mutate(spatial, lambda d: d["hand"]["fingers"][0]["joints"][1].__setitem__("axis", [0, 2, 0])), "hand.fingers[0].joints[1].axis: expected a unit axis")
write(G, "spatial_inertia_not_pd", mutate(spatial, lambda d: d["object"].__setitem__("inertia", [[1, 0, 0], [0, -1, 0], [0, 0, 1]])), "object.inertia: inertia matrix is not positive definite")
T = "task"
write(T, "phases_out_of_order", mutate(task, lambda d: d["phases"].__setitem__(2, dict(d["phases"][2], from_deg=20))), "phases[2].from_deg: phases must have increasing from_deg")
write(T, "first_phase_not_zero", mutate(task, lambda d: d["phases"][0].__setitem__("from_deg", 5)), "phases[0].from_deg: the first phase must start at 0")
write(T, "switch_beyond_motion", mutate(task, lambda d: d["phases"][3].__setitem__("from_deg", 200)), "phases[3].from_deg: switch angle 200 is not inside the motion")
write(T, "grasp_size_negative", mutate(task, lambda d: d.__setitem__("grasp_size", -1)), "grasp_size: expected 1 to")
write(T, "grasp_size_fraction", mutate(task, lambda d: d.__setitem__("grasp_size", 2.5)), "grasp_size: expected an integer, found 2.5")
write(T, "seed_negative", mutate(task, lambda d: d.__setitem__("planner", {"seed": -1})), "planner.seed: expected a non-negative integer")
write(T, "unknown_planner_field", mutate(task, lambda d: d.__setitem__("planner", {"sead": 1})), 'planner.sead: unknown field "sead"')
write(T, "unknown_objective", mutate(task, lambda d: d.__setitem__("planner", {"objective": "fast"})), 'planner.objective: expected "paper" or "min_mu"')
write(T, "unknown_measure", mutate(task, lambda d: d.__setitem__("planner", {"measure": "normalised"})), 'planner.measure: expected "raw" or "time_normalised"')
write(T, "normalised_without_gravity", mutate(task, lambda d: (d.__setitem__("gravity", [0, 0]), d.__setitem__("planner", {"measure": "time_normalised"}))), "planner.measure: the time-normalised measure needs gravity")
write(T, "elbow_word", mutate(task, lambda d: d["hand"]["fingers"][1].__setitem__("elbow", "left")), 'hand.fingers[1].elbow: expected +1, -1 or "auto", found "left"')
write(T, "elbow_zero", mutate(task, lambda d: d["hand"]["fingers"][1].__setitem__("elbow", 0)), 'hand.fingers[1].elbow: expected +1, -1 or "auto", found 0')
write(T, "missing_motion", mutate(task, lambda d: d.pop("motion")), "motion: missing required field")
write(T, "zero_duration", mutate(task, lambda d: d["motion"].__setitem__("duration", 0)), "motion.duration: expected a number > 0")
write(T, "zero_rotation", mutate(task, lambda d: d["motion"].__setitem__("rotate_deg", 0)), "motion.rotate_deg: expected a non-zero rotation")
write(T, "phase_weight_zero", mutate(task, lambda d: d["phases"][1].__setitem__("weights", [20, 0, 1])), "phases[1].weights[1]: expected a number > 0")
write(T, "no_free_finger", mutate(task, lambda d: d.__setitem__("grasp_size", 3)), "hand.fingers: a regrasp needs a free finger")
write(T, "initial_unknown_finger", mutate(task, lambda d: d.__setitem__("initial_fingers", ["f1", "f9"])), 'initial_fingers[1]: unknown finger "f9"')
write(T, "unreachable_baton", mutate(task, lambda d: d["motion"].__setitem__("start", [0, 6.0, 0])), "infeasible")
write(T, "servo_frequency_negative", mutate(task, lambda d: d["planner"].__setitem__("servo_frequency", -20)), "planner.servo_frequency: expected a number > 0")
write(T, "stiffness_ratio_above_one", mutate(task, lambda d: d["planner"].__setitem__("min_stiffness_ratio", 1.5)), "planner.min_stiffness_ratio: expected a number from 0 to 1")
write(T, "squeeze_margin_negative", mutate(task, lambda d: d["planner"].__setitem__("squeeze_margin", -5)), "planner.squeeze_margin: expected a force from 0 to 1e6 N, found -5")
write(T, "friction_margin_one", mutate(task, lambda d: d["planner"].__setitem__("friction_margin", 1)), "planner.friction_margin: expected a fraction from 0 to below 1, found 1")
write(T, "mass_margin_negative", mutate(task, lambda d: d["planner"].__setitem__("mass_margin", -0.1)), "planner.mass_margin: expected a fraction from 0 to below 1, found -0.1")
write(T, "friction_margin_text", mutate(task, lambda d: d["planner"].__setitem__("friction_margin", "0.2")), "planner.friction_margin: expected a number")
write(T, "sample_rate_huge", mutate(task, lambda d: d["planner"].__setitem__("sample_rate", 1e9)), "planner.sample_rate: the plan would hold")
write(T, "duration_huge", mutate(task, lambda d: d["motion"].__setitem__("duration", 1e7)), "motion.duration: the plan would hold")
write(T, "servos_too_soft", mutate(stiff, lambda d: d["planner"].__setitem__("servo_frequency", 20)), "unstable")

# ---- plan files -----------------------------------------------------------------------------
plan = copy.deepcopy(fixture)
plan["samples"] = plan["samples"][::50]  # t = 0, 1, 2: both phases, the event at t = 1
assert [s["t"] for s in plan["samples"]] == [0.0, 1.0, 2.0]
plan["summary"]["sample_rate"] = 1.0
with open(os.path.join(here, "plan_base.json"), "w") as f:
    f.write(json.dumps(plan, indent=1, allow_nan=False))

def sample_edit(i, key, value):
    return lambda d: d["samples"][i].__setitem__(key, value)

P = "plan"
ptext = json.dumps(plan, indent=1)
def ptext_replace(old, new):
    assert old in ptext, old
    return ptext.replace(old, new, 1)
mu2 = json.dumps(plan["samples"][2]["mu_T"])
tau2 = json.dumps(plan["samples"][2]["tau"][1])
write_raw(P, "empty_file", b"", "empty file")
write_raw(P, "truncated", ptext[: len(ptext) // 2], "malformed JSON")
write_raw(P, "non_utf8", ptext_replace('"status": "fixture"', '"status": "fixt\xfcre"').encode("latin-1"), "malformed JSON")
write_raw(P, "deep_nesting", '{"format": "regrasp-plan/1", "task": ' + "[" * 10000 + "]" * 10000 + "}", "nesting deeper than 64")
write_raw(P, "duplicate_key", ptext_replace('"mu_T": ' + mu2, '"mu_T": ' + mu2 + ', "mu_T": 0.5'), 'samples[2].mu_T: duplicate key "mu_T"')
write_raw(P, "duplicate_top_level_key", ptext_replace('"format": "regrasp-plan/1"', '"format": "regrasp-plan/1", "format": "regrasp-plan/1"'), 'format: duplicate key "format"')
write_raw(P, "nan_literal", ptext_replace('"mu_T": ' + mu2, '"mu_T": NaN'), "malformed JSON")
write_raw(P, "infinity_literal", ptext_replace(tau2, "-Infinity"), "malformed JSON")
write_raw(P, "number_overflow", ptext_replace(tau2, "1e400"), "number overflow")
write_raw(P, "number_overflow_negative", ptext_replace(tau2, "-1e400"), "number overflow")
write(P, "top_level_array", [plan], "(root): expected an object")
write(P, "wrong_format", mutate(plan, lambda d: d.__setitem__("format", "regrasp-plan/2")), 'format: expected "regrasp-plan/1", found "regrasp-plan/2"')
write(P, "format_not_a_string", mutate(plan, lambda d: d.__setitem__("format", 1)), "format: expected a string, found a number")
write(P, "missing_format", mutate(plan, lambda d: d.pop("format")), "format: missing required field")
write(P, "missing_samples", mutate(plan, lambda d: d.pop("samples")), "samples: missing required field")
write(P, "missing_summary", mutate(plan, lambda d: d.pop("summary")), "summary: missing required field")
write(P, "missing_sample_tau", mutate(plan, lambda d: d["samples"][2].pop("tau")), "samples[2].tau: missing required field")
write(P, "missing_event_contact", mutate(plan, lambda d: d["events"][0].pop("contact")), "events[0].contact: missing required field")
write(P, "unknown_top_level_field", mutate(plan, lambda d: d.__setitem__("sampels", [])), 'sampels: unknown field "sampels"')
write(P, "unknown_sample_field", mutate(plan, sample_edit(1, "tau_ext", [0] * 6)), 'samples[1].tau_ext: unknown field "tau_ext"')
write(P, "unknown_summary_field", mutate(plan, lambda d: d["summary"].__setitem__("max_mu_T", 0.1)), 'summary.max_mu_T: unknown field "max_mu_T"')
write(P, "wrong_type_t", mutate(plan, sample_edit(2, "t", "1.0")), "samples[2].t: expected a number, found a string")
write(P, "wrong_type_q", mutate(plan, sample_edit(1, "q", {})), "samples[1].q: expected an array, found an object")
write(P, "wrong_type_sample", mutate(plan, lambda d: d["samples"].__setitem__(0, 5)), "samples[0]: expected an object, found a number")
write(P, "wrong_type_events", mutate(plan, lambda d: d.__setitem__("events", {})), "events: expected an array, found an object")
write(P, "wrong_type_joint_name", mutate(plan, lambda d: d["joint_names"].__setitem__(2, 3)), "joint_names[2]: expected a string, found a number")
write(P, "wrong_type_contact_forces", mutate(plan, sample_edit(2, "contact_forces", "f2")), "samples[2].contact_forces: expected an array, found a string")
write(P, "no_samples", mutate(plan, lambda d: d.__setitem__("samples", [])), "samples: expected at least one sample")
write(P, "no_phases", mutate(plan, lambda d: d.__setitem__("phases", [])), "phases: expected at least one phase")
write(P, "samples_out_of_time_order", mutate(plan, sample_edit(2, "t", 0.5)), "samples[2].t: expected a time > the previous sample's (1.0), found 0.5")
write(P, "samples_not_fixed_rate", mutate(plan, sample_edit(2, "t", 1.5)), "samples[2].t: expected a fixed sample rate")
write(P, "sample_time_negative", mutate(plan, sample_edit(0, "t", -0.5)), "samples[0].t: expected a number >= 0, found -0.5")
write(P, "joint_names_shorter_than_q", mutate(plan, lambda d: d["joint_names"].pop()), "joint_names: expected the hand's joints in hand order")
write(P, "joint_names_duplicate", mutate(plan, lambda d: d["joint_names"].__setitem__(1, "f1/q1")), 'joint_names[1]: joint name "f1/q1" listed twice')
write(P, "joint_names_empty", mutate(plan, lambda d: d.__setitem__("joint_names", [])), "joint_names: expected at least one joint name")
write(P, "q_shorter_than_joint_names", mutate(plan, lambda d: d["samples"][1]["q"].pop()), "samples[1].q: expected an array of 6 elements, found 5")
write(P, "tau_longer_than_joint_names", mutate(plan, lambda d: d["samples"][2]["tau"].append(0.0)), "samples[2].tau: expected an array of 6 elements, found 7")
write(P, "pose_wrong_length", mutate(plan, sample_edit(0, "pose", [0.0, 1.0])), "samples[0].pose: expected an array of 3 elements, found 2")
write(P, "force_wrong_length", mutate(plan, lambda d: d["samples"][1]["contact_forces"][0].__setitem__("force", [1.0, 2.0, 3.0])), "samples[1].contact_forces[0].force: expected an array of 2 elements, found 3")
write(P, "normal_not_unit", mutate(plan, lambda d: d["samples"][1]["contact_forces"][1].__setitem__("normal", [-2.0, 0.0])), "samples[1].contact_forces[1].normal: expected a unit vector")
write(P, "mu_T_above_one", mutate(plan, sample_edit(2, "mu_T", 1.5)), "samples[2].mu_T: expected a number in [0, 1], found 1.5")
write(P, "summary_mu_T_negative", mutate(plan, lambda d: d["summary"].__setitem__("min_mu_T", -0.1)), "summary.min_mu_T: expected a number in [0, 1], found -0.1")
write(P, "summary_regrasps_fraction", mutate(plan, lambda d: d["summary"].__setitem__("regrasps", 1.5)), "summary.regrasps: expected an integer, found 1.5")
write(P, "phases_end_before_last_sample", mutate(plan, lambda d: d["phases"][1].__setitem__("t_end", 1.5)), "samples[2].t: no phase covers t = 2.0 (the last phase, phases[1], ends at 1.5)")
write(P, "phases_start_after_first_sample", mutate(plan, lambda d: d["phases"][0].__setitem__("t_start", 0.2)), "samples[0].t: no phase covers t = 0.0 (phases[0] starts at 0.2)")
write(P, "phases_gap_over_a_sample", mutate(plan, lambda d: d["phases"][1].__setitem__("t_start", 1.2)), "samples[1].t: no phase covers t = 1.0 (phases[0] ends at 1.0, phases[1] starts at 1.2)")
write(P, "phases_overlap", mutate(plan, lambda d: d["phases"][1].__setitem__("t_start", 0.8)), "phases[1].t_start: expected a time >= the previous phase's t_end (1.0), found 0.8")
write(P, "phase_ends_before_start", mutate(plan, lambda d: d["phases"][0].__setitem__("t_end", 0.0)), "phases[0].t_end: expected a time > t_start (0.0), found 0.0")
write(P, "phase_contacts_count", mutate(plan, lambda d: d["phases"][0]["contacts"].pop()), "phases[0].contacts: expected an array of 2 elements, found 1")
write(P, "phase_weights_count", mutate(plan, lambda d: d["phases"][1].__setitem__("weights", [1.0, 20.0])), "phases[1].weights: expected an array of 3 elements, found 2")
write(P, "phase_weight_zero", mutate(plan, lambda d: d["phases"][1]["weights"].__setitem__(0, 0)), "phases[1].weights[0]: expected a number > 0, found 0")
write(P, "phase_unknown_finger", mutate(plan, lambda d: d["phases"][0]["fingers"].__setitem__(1, "thumb")), 'phases[0].fingers[1]: expected a finger of joint_names (f1, f2, f3), found "thumb"')
write(P, "phase_finger_twice", mutate(plan, lambda d: d["phases"][0]["fingers"].__setitem__(1, "f1")), 'phases[0].fingers[1]: finger "f1" listed twice')
write(P, "event_unknown_finger", mutate(plan, lambda d: d["events"][0].__setitem__("regrasp", "f4")), 'events[0].regrasp: expected a finger of joint_names (f1, f2, f3), found "f4"')
write(P, "event_release_is_regrasp", mutate(plan, lambda d: d["events"][0].__setitem__("regrasp", "f1")), 'events[0].regrasp: expected a finger other than the released one, found "f1"')
write(P, "events_not_in_time_order", mutate(plan, lambda d: d["events"].append(dict(d["events"][0], t=0.5))), "events[1].t: expected a time > the previous event's (1.0), found 0.5")
def window(e, t_contact, t_release):
    e["t_contact"], e["t_release"] = t_contact, t_release
    return e
write(P, "event_window_contact_after_switch", mutate(plan, lambda d: window(d["events"][0], 1.05, 1.1)), "events[0].t_contact: expected a time <= the event's t (1.0), found 1.05")
write(P, "event_window_release_before_switch", mutate(plan, lambda d: window(d["events"][0], 0.9, 0.95)), "events[0].t_release: expected a time >= the event's t (1.0), found 0.95")
write(P, "event_window_one_end", mutate(plan, lambda d: d["events"][0].__setitem__("t_contact", 0.9)), "events[0].t_contact: expected t_release with t_contact (a handover window has both ends), found none")
def overlapping_windows(d):
    window(d["events"][0], 0.9, 1.3)
    d["events"].append(window(dict(d["events"][0], t=1.5), 1.2, 1.6))
write(P, "event_windows_overlap", mutate(plan, overlapping_windows), "events[1].t_contact: expected the handover window to start at or after the previous event's window ends (1.3), found 1.2")
write(P, "event_inserted_not_a_boolean", mutate(plan, lambda d: d["events"][0].__setitem__("inserted", "yes")), "events[0].inserted: expected a boolean, found a string")
write(P, "contact_force_unknown_finger", mutate(plan, lambda d: d["samples"][0]["contact_forces"][0].__setitem__("finger", "f7")), 'samples[0].contact_forces[0].finger: expected a finger of joint_names (f1, f2, f3), found "f7"')
write(P, "transit_finger_in_contact", mutate(plan, sample_edit(0, "transit", ["f1"])), 'samples[0].transit[0]: finger "f1" is in contact_forces, so it cannot be in transit')
write(P, "task_not_an_object", mutate(plan, lambda d: d.__setitem__("task", [])), "task: expected an object, found an array")
write(P, "task_bad_dimension", mutate(plan, lambda d: d["task"].__setitem__("dimension", 4)), "task.dimension: expected 2 or 3, found 4")
write(P, "task_finger_renamed", mutate(plan, lambda d: d["task"]["hand"]["fingers"][2].__setitem__("name", "thumb")), "joint_names: expected the hand's joints in hand order [f1/q1, f1/q2, f2/q1, f2/q2, thumb/q1, thumb/q2]")
write(P, "task_mass_negative", mutate(plan, lambda d: d["task"]["object"].__setitem__("mass", -1)), "cannot verify: task.object.mass: expected a number > 0, found -1", commands="replay")
write(P, "task_auto_elbow", mutate(plan, lambda d: d["task"]["hand"]["fingers"][0].__setitem__("elbow", "auto")), "cannot verify: task.hand.fingers[0].elbow: a plan's task names each elbow", commands="replay")
write(P, "task_planner_unknown_field", mutate(plan, lambda d: d["task"].setdefault("planner", {}).__setitem__("sead", 3)), 'cannot verify: task.planner.sead: unknown field "sead"', commands="replay")
def shift_times(d, by):
    for s in d["samples"]:
        s["t"] += by
    for ph in d["phases"]:
        ph["t_start"] += by
        ph["t_end"] += by
    for e in d["events"]:
        e["t"] += by
write(P, "time_beyond_ros_duration", mutate(plan, lambda d: shift_times(d, 1e10)), "samples[0].t: expected a time below 2147483647 s", commands="joint-trajectory")
print("catalogue written under", here)
