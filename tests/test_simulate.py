"""The physical check in MuJoCo (skipped where the `sim` extra is not installed)."""

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is not installed (pip install '.[sim]'; "
                                     ".ci/run installs it)")

from fixtures.simulate import SimSettings, _hulls, _track, simulate

QUICK = SimSettings(moving=0.0)  # shake only: enough to show an escape


def test_default_plan_holds_within_predicted_play(default_plan, default_fixture):
    """Issue 12: every part within its predicted play, and no point of it farther than
    its point play plus 0.5 mm; a point of the part moves at least as far as its centre."""
    sim = simulate(default_plan, default_fixture)
    assert sim.held
    for run in sim.runs:
        for motion in run.parts:
            assert motion.within, (run.name, motion)
            assert motion.point_mm <= default_plan.point_play[motion.id] + 0.5
            assert motion.point_mm >= motion.translation_mm


def test_a_part_that_moves_past_its_point_play_and_allowance_is_reported(default_plan,
                                                                        default_fixture):
    """The same shake against point plays set just above and just below what it measured
    less the 0.5 mm allowance: every part is within, then none is, in the result and its
    JSON."""
    first = simulate(default_plan, default_fixture, settings=QUICK,
                     frictions=("frictionless",)).runs[0].parts
    for step, inside in ((0.01, True), (-0.01, False)):
        plan = dataclasses.replace(default_plan, point_play={
            m.id: m.point_mm - QUICK.point_allowance_mm + step for m in first})
        sim = simulate(plan, default_fixture, settings=QUICK, frictions=("frictionless",))
        assert [m.point_mm for m in sim.runs[0].parts] == [m.point_mm for m in first]
        runs = sim.to_dict()["runs"]["frictionless"]["per_object"]
        assert all(m["within_point_play"] is inside and m["within_play"] is inside
                   for m in runs.values())


def test_point_motion_is_the_farthest_hull_vertex(default_plan):
    """A part turned a quarter about its centroid and shifted 1 mm along x: each hull
    vertex r goes to R(90 deg) r + (1 mm, 0); the longest of those motions is kept as its
    point motion, beside the 1 mm translation and the quarter turn."""
    hulls = _hulls(default_plan)[:1]
    quarter = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    data = SimpleNamespace(xpos=np.array([[1e-3, 0.0, 0.0]]), xquat=np.array([quarter]))
    worst = np.zeros((1, 3))
    _track(data, [0], (np.zeros((1, 2)), np.zeros(1)), hulls, worst, np.zeros(2), 0.0,
           np.array([False]))
    r = hulls[0]
    turned = np.column_stack([-r[:, 1], r[:, 0]])
    assert math.isclose(worst[0, 2], np.linalg.norm(turned - r + [1e-3, 0.0], axis=1).max())
    assert math.isclose(worst[0, 0], 1e-3) and math.isclose(worst[0, 1], math.pi / 2)


def test_a_washer_held_up_to_its_rotation_stays(tmp_path):
    """A washer (a 64-gon disc with a hole) on three pins is held up to its rotation,
    which moves no material. Frictionless, the shake's torque spun it up until it jumped
    its pins ('A PART ESCAPED, up to 45 mm'), and its turn counted as motion of its rim:
    no torque spins a round part, its turn is no motion, and it stays within its play."""
    from fixtures import build_fixture
    from sgmo.objectset import load_object_set
    from sgmo.planner import PlanOptions, plan_object_set

    ring = [[15 * math.cos(a), 15 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 64,
                                                                       endpoint=False)]
    hole = [[5 * math.cos(a), -5 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 32,
                                                                      endpoint=False)]
    path = tmp_path / "washer.json"
    path.write_text(json.dumps({"objects": [{"id": "washer", "vertices": ring,
                                             "holes": [hole]}]}))
    plan = plan_object_set(load_object_set(path), options=PlanOptions())
    assert plan.immobilized and plan.objects[0].round
    sim = simulate(plan, build_fixture(plan), settings=QUICK, frictions=("frictionless",))
    (motion,) = sim.runs[0].parts
    assert sim.held and motion.within and not motion.escaped, motion


def test_removing_any_finger_of_a_minimal_plan_lets_a_part_escape(fewest_plan,
                                                                   fewest_fixture):
    assert fewest_plan.immobilized
    for k in range(len(fewest_fixture.pins)):
        sim = simulate(fewest_plan, fewest_fixture, settings=QUICK, without_pins=(k,),
                       frictions=("frictionless",))
        assert not sim.held, f"without pin {k} every part stayed"


def test_a_part_with_no_fingers_escapes(default_plan, default_fixture):
    loose = default_plan.objects[0].id
    mine = tuple(k for k, p in enumerate(default_fixture.pins) if p.object == loose)
    others = tuple(k for k in range(len(default_fixture.pins)) if k not in mine)
    sim = simulate(default_plan, default_fixture, settings=QUICK, without_pins=mine + others,
                   frictions=("frictionless",))
    assert any(m.escaped for m in sim.runs[0].parts)


def test_cli_simulate_writes_the_result(tmp_path):
    from cli import EXIT_OK, main

    out = tmp_path / "o"
    assert main(["3-squares", "--out", str(out), "--quiet", "--simulate"]) == EXIT_OK
    doc = json.loads((out / "plan.json").read_text())
    assert any(f["notch"] for f in doc["fingers"])  # a notch pin holds, physically too
    sim = doc["simulation"]
    assert sim["held"] is True
    assert set(sim["runs"]) == {"frictionless", "pla"}
    for run in sim["runs"].values():
        for pid, m in run["per_object"].items():
            predicted = doc["play"]["per_object"][pid]["point_mm"]
            assert m["allowed_point_mm"] == pytest.approx(predicted + 0.5)
            assert m["point_mm"] <= m["allowed_point_mm"] and m["within_point_play"]


def test_an_escape_is_the_reason_plan_json_gives(tmp_path):
    """A 30 mm square held at --max-play inf by two pins in its 6 mm square hole, fused
    into a blob that the hole turns round: held to first order, shaken out in MuJoCo.
    Exit 3, and plan.json says why (it gave no reason)."""
    from cli import EXIT_NOT_IMMOBILIZED, main

    square = [[0, 0], [30, 0], [30, 30], [0, 30]]
    hole = [[12, 12], [18, 12], [18, 18], [12, 18]]
    (tmp_path / "set.json").write_text(json.dumps(
        {"objects": [{"id": "p", "vertices": square, "holes": [hole]}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "set.json"), "--out", str(out), "--quiet", "--max-play",
                 "inf", "--simulate"]) == EXIT_NOT_IMMOBILIZED
    plan = json.loads((out / "plan.json").read_text())
    assert not plan["simulation"]["held"]
    assert plan["not_held_because"].startswith("the simulation shook out p (")
