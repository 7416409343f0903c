"""Tests of the Python module `regrasp` (tools/python/regrasp_python.cpp).

Run by ctest (Python.Pytest) with PYTHONPATH=build/python and REGRASP_SOURCE_DIR set; each result
is checked against the command line's output for the same input, or against an independent
property (mu_T = sigma_min / sigma_max, the measure of the optimised grasp, the verifier).
"""
import copy
import json
import math
import os
import subprocess
import tempfile

import numpy as np
import pytest

import regrasp

SOURCE = os.environ.get("REGRASP_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", "..", ".."))
PYTHONPATH = os.environ.get("PYTHONPATH", "").split(os.pathsep)[0]
CLI = os.path.join(os.path.dirname(os.path.abspath(PYTHONPATH)), "bin", "regrasp") if PYTHONPATH else ""


def source(*parts):
    return os.path.join(SOURCE, *parts)


def load(*parts):
    with open(source(*parts)) as f:
        return json.load(f)


def cli(*args):
    if not CLI or not os.path.exists(CLI):
        pytest.skip("the regrasp command line is not built next to the module")
    return subprocess.run([CLI, *args], capture_output=True, text=True, check=True).stdout


# ---- measure -----------------------------------------------------------------------------------

def test_measure_reference_grasp():
    r = regrasp.measure(source("tasks", "peg_in_hole_grasp.json"))
    assert r["mu_T"] == pytest.approx(0.0975538, abs=1e-7)
    sv = r["singular_values"]
    assert isinstance(sv, np.ndarray) and sv.shape == (3,)
    assert sv == pytest.approx([121.164, 13.5275, 11.8200], rel=1e-5)
    assert r["mu_T"] == pytest.approx(sv[-1] / sv[0], rel=1e-14)
    u_min, u_max = r["directions"]["most_accurate"], r["directions"]["least_accurate"]
    assert isinstance(u_min, np.ndarray)
    assert np.linalg.norm(u_min) == pytest.approx(1.0, abs=1e-12)
    assert np.linalg.norm(u_max) == pytest.approx(1.0, abs=1e-12)
    assert abs(float(u_min @ u_max)) < 1e-12
    assert set(r["joint_angles"]) == {"left", "right"}
    assert r["weights"] == pytest.approx([20.0, 1.0, 20.0])


def test_measure_time_normalised_is_independent_of_the_time_unit():
    doc = load("tasks", "peg_in_hole_grasp.json")
    a = regrasp.measure(doc)
    tn = a["time_normalised"]
    assert isinstance(tn["singular_values"], np.ndarray) and tn["singular_values"].shape == (3,)
    assert 0.0 < tn["mu_T"] <= 1.0 and tn["tau"] > 0.0
    # The same grasp in milliseconds: gravity 9.81 m/s^2 is 9.81e-6 m/ms^2.
    doc["gravity"] = [g * 1e-6 for g in doc.get("gravity", [0.0, -9.81])]
    b = regrasp.measure(doc)
    assert b["mu_T"] != pytest.approx(a["mu_T"], rel=1e-3)
    assert b["time_normalised"]["mu_T"] == pytest.approx(tn["mu_T"], rel=1e-9)
    assert b["time_normalised"]["tau"] == pytest.approx(1000.0 * tn["tau"], rel=1e-9)


def test_measure_dict_path_and_cli_agree():
    doc = load("tasks", "peg_in_hole_grasp.json")
    a = regrasp.measure(doc)
    b = regrasp.measure(source("tasks", "peg_in_hole_grasp.json"))
    assert a["mu_T"] == b["mu_T"]
    assert np.array_equal(a["singular_values"], b["singular_values"])
    c = json.loads(cli("measure", source("tasks", "peg_in_hole_grasp.json")))
    assert a["mu_T"] == c["mu_T"]
    assert list(a["singular_values"]) == c["singular_values"]
    assert {k: list(v) for k, v in a["joint_angles"].items()} == c["joint_angles"]


def test_measure_moves_with_the_grasp():
    doc = load("tasks", "peg_in_hole_grasp.json")
    moved = copy.deepcopy(doc)
    moved["pose"][1] += 0.05  # the object 5 cm higher: another grasp, another mu_T
    assert regrasp.measure(moved)["mu_T"] != pytest.approx(regrasp.measure(doc)["mu_T"], rel=1e-6)


@pytest.mark.parametrize("edit, expect", [
    (lambda d: d.update(colour="red"), "colour"),
    (lambda d: d.update(dimension="two"), "dimension"),
    (lambda d: d["contacts"][0].update(finger="thumb"), "contacts[0].finger"),
    (lambda d: d.pop("pose"), "pose"),
])
def test_measure_bad_input_names_the_path(edit, expect):
    doc = load("tasks", "peg_in_hole_grasp.json")
    edit(doc)
    with pytest.raises(regrasp.InputError) as e:
        regrasp.measure(doc)
    assert expect in str(e.value)
    assert "\n" not in str(e.value)
    assert issubclass(regrasp.InputError, ValueError)


def test_values_that_are_not_json_are_refused():
    doc = load("tasks", "peg_in_hole_grasp.json")
    doc["weights"] = [20.0, object(), 20.0]
    with pytest.raises(ValueError, match=r"weights\[1\]"):
        regrasp.measure(doc)
    with pytest.raises(ValueError, match="string keys"):
        regrasp.measure({1: 2})
    with pytest.raises(ValueError):
        regrasp.measure(source("tasks", "no_such_file.json"))


def test_numpy_values_are_accepted():
    doc = load("tasks", "peg_in_hole_grasp.json")
    ref = regrasp.measure(doc)["mu_T"]
    doc["weights"] = np.array(doc["weights"])
    doc["pose"] = [np.float64(v) for v in doc["pose"]]
    assert regrasp.measure(doc)["mu_T"] == ref


# ---- optimize ----------------------------------------------------------------------------------

def test_optimize_matches_the_cli_and_the_measure_of_its_grasp():
    r = regrasp.optimize(source("tasks", "peg_in_hole.json"))
    assert r["status"] == json.loads(cli("optimize", source("tasks", "peg_in_hole.json")))["status"]
    c = json.loads(cli("optimize", source("tasks", "peg_in_hole.json")))
    assert r["mu_T"] == c["mu_T"]
    # Independently: mu_T of the grasp it returns, measured as a grasp file.
    problem = load("tasks", "peg_in_hole.json")
    grasp = {k: problem[k] for k in ("dimension", "gravity", "hand", "object", "weights") if k in problem}
    grasp["pose"] = r["pose"]
    grasp["contacts"] = [{"finger": c["finger"], "point": c["point"]} for c in r["contacts"]]
    assert regrasp.measure(grasp)["mu_T"] == pytest.approx(r["mu_T"], rel=1e-9)
    assert r["mu_T"] > 0.15


# ---- plan, verify, physics ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def baton_plan():
    return regrasp.plan(source("tasks", "baton_twirl.json"))


def test_plan_verifies_and_matches_the_cli(baton_plan):
    p = baton_plan
    assert p["format"] == "regrasp-plan/1"
    assert len(p["events"]) >= 3
    assert p["summary"]["min_mu_T"] > 0
    report = regrasp.verify(p)
    assert report["ok"] is True and report["violations"] == 0
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "baton.plan.json")
        cli("plan", source("tasks", "baton_twirl.json"), "-o", out, "--no-timing")
        with open(out) as f:
            c = json.load(f)
    mine = copy.deepcopy(p)
    mine["summary"]["planning_seconds"] = 0.0
    if "mu_T_band" in mine["summary"]:
        mine["summary"]["mu_T_band"]["seconds"] = 0.0
    assert json.dumps(mine, sort_keys=True) == json.dumps(c, sort_keys=True)


def test_verify_finds_a_broken_plan(baton_plan):
    p = copy.deepcopy(baton_plan)
    k = len(p["samples"]) // 2
    p["samples"][k]["q"][0] += 0.3  # a fingertip off its contact
    report = regrasp.verify(p)
    assert report["ok"] is False and report["violations"] > 0
    p["samples"][k]["t"] = p["samples"][k - 1]["t"]
    with pytest.raises(regrasp.InputError, match=rf"samples\[{k}\]\.t"):
        regrasp.verify(p)


def test_physics_and_trials(baton_plan):
    r = regrasp.physics(baton_plan)
    assert r["ok"] is True
    assert r["controller"] == "object"
    pd = regrasp.physics(baton_plan, controller="joint-pd")
    assert pd["controller"] == "joint-pd"
    t = regrasp.physics(baton_plan, trials=4, seed=3, threads=2)
    assert t["trials"]["trials"] == 4 if isinstance(t["trials"]["trials"], int) else len(t["trials"]["trial_results"]) == 4
    again = regrasp.physics(baton_plan, trials=4, seed=3, threads=1)
    assert [x["final_position_error"] for x in t["trials"]["trial_results"]] == \
        [x["final_position_error"] for x in again["trials"]["trial_results"]]
    with pytest.raises(TypeError, match="colour"):
        regrasp.physics(baton_plan, colour=1)
    with pytest.raises(ValueError, match="controller"):
        regrasp.physics(baton_plan, controller="pid")
    with pytest.raises(ValueError, match="^perturb: friction"):
        regrasp.physics(baton_plan, trials=2, perturb="friction=2")
    with pytest.raises(ValueError, match="^trials: expected an integer"):
        regrasp.physics(baton_plan, trials="many")
    with pytest.raises(ValueError, match="^timestep: expected a number"):
        regrasp.physics(baton_plan, timestep=[1])


def test_infeasible_task_and_a_seed_per_call(baton_plan):
    with pytest.raises(regrasp.PlanningError, match="infeasible"):
        regrasp.plan(source("tests", "data", "tasks", "unreachable.json"), band=False)
    assert issubclass(regrasp.PlanningError, RuntimeError)
    # Another seed in the same process is honoured and recorded, and the task's own seed planned
    # again gives the fixture's plan (planning time aside).
    other = regrasp.plan(source("tasks", "baton_twirl.json"), seed=12345, band=False)
    assert other["task"]["planner"]["seed"] == 12345
    again = regrasp.plan(source("tasks", "baton_twirl.json"))
    for key in ("events", "samples", "phases"):
        assert again[key] == baton_plan[key]
