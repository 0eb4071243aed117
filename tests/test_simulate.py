"""The physical check in MuJoCo (skipped where the `sim` extra is not installed)."""

import pytest

pytest.importorskip("mujoco", reason="MuJoCo is not installed (pip install '.[sim]'; "
                                     ".ci/run installs it)")

from fixtures.simulate import SimSettings, simulate

QUICK = SimSettings(moving=0.0)  # shake only: enough to show an escape


def test_default_plan_holds_within_predicted_play(default_plan, default_fixture):
    sim = simulate(default_plan, default_fixture)
    assert sim.held
    for run in sim.runs:
        for motion in run.parts:
            assert motion.within, (run.name, motion)


def test_removing_any_finger_of_a_minimal_plan_lets_a_part_escape(default_plan,
                                                                   default_fixture):
    assert default_plan.immobilized
    for k in range(len(default_fixture.pins)):
        sim = simulate(default_plan, default_fixture, settings=QUICK, without_pins=(k,),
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
    import json

    from cli import EXIT_OK, main

    out = tmp_path / "o"
    assert main(["3-squares", "--out", str(out), "--quiet", "--simulate"]) == EXIT_OK
    doc = json.loads((out / "plan.json").read_text())
    assert any(f["notch"] for f in doc["fingers"])  # a notch pin holds, physically too
    sim = doc["simulation"]
    assert sim["held"] is True
    assert set(sim["runs"]) == {"frictionless", "pla"}
