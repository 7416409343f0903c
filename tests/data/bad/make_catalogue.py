#!/usr/bin/env python3
"""Generates the bad-input catalogue: one input file per case plus CASE.expect holding the
substring the one-line error must contain. Generated files: do not edit them; to regenerate run
    python3 tests/data/bad/make_catalogue.py
Each case derives from a shipped, valid file (tasks/*.json) by one mutation, so a case tests
exactly one cause. tests/cli/test_bad_input.cpp runs every case through the command named by its
folder (grasp/: `regrasp measure`, task/: `regrasp plan`)."""
import copy, json, os, shutil

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.abspath(os.path.join(here, "..", "..", ".."))
grasp = json.load(open(os.path.join(root, "tasks", "peg_in_hole_grasp.json")))
spatial = json.load(open(os.path.join(root, "tasks", "nda_box_grasp.json")))
task = json.load(open(os.path.join(root, "tasks", "baton_twirl.json")))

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

def write(kind, name, doc, expect):
    write_raw(kind, name, json.dumps(doc, indent=1), expect)

def mutate(base, fn):
    d = copy.deepcopy(base)
    fn(d)
    return d

for kind in ("grasp", "task"):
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
write(T, "missing_motion", mutate(task, lambda d: d.pop("motion")), "motion: missing required field")
write(T, "zero_duration", mutate(task, lambda d: d["motion"].__setitem__("duration", 0)), "motion.duration: expected a number > 0")
write(T, "zero_rotation", mutate(task, lambda d: d["motion"].__setitem__("rotate_deg", 0)), "motion.rotate_deg: expected a non-zero rotation")
write(T, "phase_weight_zero", mutate(task, lambda d: d["phases"][1].__setitem__("weights", [20, 0, 1])), "phases[1].weights[1]: expected a number > 0")
write(T, "no_free_finger", mutate(task, lambda d: d.__setitem__("grasp_size", 3)), "hand.fingers: a regrasp needs a free finger")
write(T, "initial_unknown_finger", mutate(task, lambda d: d.__setitem__("initial_fingers", ["f1", "f9"])), 'initial_fingers[1]: unknown finger "f9"')
write(T, "unreachable_baton", mutate(task, lambda d: d["motion"].__setitem__("start", [0, 6.0, 0])), "infeasible")
print("catalogue written under", here)
