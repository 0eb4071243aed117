"""Every case file, end to end through the real CLI, checked by an independent verifier.

The cases are a copy of the shared corpus (``data/cases/paper``, ``data/cases/robust``) and
a few of our own (``data/cases/own``). Each runs once, in process, through ``cli.main``;
the claims about it (issue 11, "Done when") are separate tests of that one run. Cases of
one family (an exact set and its rounded, turned, inches and halved twins) share an xdist
group, so ``pytest -n 2 --dist loadgroup`` runs each case once and on both cores.

The first part of this file tests the verifier itself on closed forms.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import io
import json
import math
import traceback
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.verify import immobility, verify_plan, without_timings, wrench_rows

CASES = Path(__file__).parent / "data" / "cases"
TWIN_KINDS = ("rounded", "turned", "inches", "x0.5")
#: The one shared case that may exit 3, when plan.json names a part that no pin can hold.
MAY_BE_UNHOLDABLE: set[str] = set()  # smooth-outlines is held since round parts are
#: Where plan.json names those parts: ``{id: why}``.
UNHOLDABLE_KEY = "unheld_parts"


# --- the verifier on closed forms ---------------------------------------------------------

SIDE = 10.0


def square(x0: float = 0.0, y0: float = 0.0, side: float = SIDE) -> list[list[float]]:
    return [[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]]


def finger(obj: str, edge: int, point, normal, notch=None) -> dict:
    return {"object": obj, "edge": edge, "s": 0.0, "point": list(point),
            "normal": list(normal), "region": None, "notch": notch}


def plan_of(objects: dict[str, list], fingers: list[dict], contacts=()) -> dict:
    """A minimal plan.json document: parts at the identity pose, 5 mm pins, 0.2 mm gaps."""
    return {"objects": [{"id": k, "vertices": v, "pose": {"x": 0, "y": 0, "theta_deg": 0}}
                        for k, v in objects.items()],
            "contacts": list(contacts), "fingers": fingers, "finger_radius": 2.5,
            "play": {"clearance_mm": 0.2}, "quality": {"torque_length_mm": 2 * SIDE}}


def held_square_fingers(obj: str = "A") -> list[dict]:
    """Four fingers on a 10 mm square whose torques about the centre pair off: bottom at
    x = 7.5 and top at x = 2.5 turn it one way, left at y = 7.5 and right at y = 2.5 the
    other, so the four unit wrenches sum to zero with rank 3 (form closure)."""
    return [finger(obj, 0, (7.5, 0), (0, 1)), finger(obj, 2, (2.5, 10), (0, -1)),
            finger(obj, 3, (0, 7.5), (1, 0)), finger(obj, 1, (10, 2.5), (-1, 0))]


def test_square_with_four_paired_fingers_is_held():
    verdict = verify_plan(plan_of({"A": square()}, held_square_fingers()))
    assert verdict.immobilized and verdict.rank == 3 and verdict.margin > 0.1
    assert verdict.problems == []


def test_square_with_three_fingers_is_free():
    verdict = verify_plan(plan_of({"A": square()}, held_square_fingers()[:3]))
    assert not verdict.immobilized


def test_square_with_four_pinwheel_fingers_is_free():
    """One finger per edge, every torque of one sign: the square turns out of them."""
    fingers = [finger("A", 0, (7.5, 0), (0, 1)), finger("A", 2, (2.5, 10), (0, -1)),
               finger("A", 3, (0, 2.5), (1, 0)), finger("A", 1, (10, 7.5), (-1, 0))]
    assert not verify_plan(plan_of({"A": square()}, fingers)).immobilized


def test_square_with_four_midpoint_fingers_spins():
    """Every row passes through the centre: the LP alone finds lam > 0 (the four forces
    cancel), only the rank test (2, not 3) sees the free spin."""
    fingers = [finger("A", 0, (5, 0), (0, 1)), finger("A", 2, (5, 10), (0, -1)),
               finger("A", 3, (0, 5), (1, 0)), finger("A", 1, (10, 5), (-1, 0))]
    verdict = verify_plan(plan_of({"A": square()}, fingers))
    assert verdict.margin > 0.1 and verdict.rank == 2 and not verdict.immobilized


def two_squares(drop: int | None = None, contacts: bool = True) -> dict:
    """A at [0, 10]^2 and B at [10, 20] x [0, 10] sharing an edge (edge-edge contact,
    normals into B at both ends of the overlap), each with a finger pressing it against
    the other and a bottom and a top finger: a known six-finger grasp."""
    contact = {"type": "edge-edge", "a": "A", "b": "B", "points": [[10, 0], [10, 10]],
               "normals": [[1, 0], [1, 0]]}
    fingers = [finger("A", 3, (0, 5), (1, 0)), finger("A", 0, (3, 0), (0, 1)),
               finger("A", 2, (7, 10), (0, -1)), finger("B", 1, (20, 5), (-1, 0)),
               finger("B", 0, (17, 0), (0, 1)), finger("B", 2, (13, 10), (0, -1))]
    if drop is not None:
        del fingers[drop]
    return plan_of({"A": square(), "B": square(SIDE)}, fingers, [contact] if contacts else [])


def test_two_squares_with_edge_contact_and_six_fingers_are_held():
    verdict = verify_plan(two_squares())
    assert verdict.immobilized and verdict.rank == 6 and verdict.rows == 8
    assert verdict.problems == []


def test_two_squares_lose_the_grasp_without_the_finger_pressing_b_against_a():
    assert not verify_plan(two_squares(drop=3)).immobilized


def test_two_squares_lose_the_grasp_without_their_contact():
    """Three fingers per square hold neither alone: the contact rows matter."""
    assert not verify_plan(two_squares(contacts=False)).immobilized


def test_contact_row_is_plus_b_minus_a():
    """Row of point (10, 0), n = (1, 0): B's torque (p - (15, 5)) x n = 5, A's
    (p - (5, 5)) x n = 5, divided by L = 20."""
    row = wrench_rows(two_squares())[0]
    assert row.tolist() == [-1, 0, -0.25, 1, 0, 0.25]


def test_notch_pin_adds_its_second_contact():
    """Three fingers and a notch pin whose second contact is the fourth finger: held,
    and the same pin without its notch is not."""
    four = held_square_fingers()
    notch = {k: four[3][k] for k in ("object", "edge", "s", "point", "normal")}
    a = wrench_rows(plan_of({"A": square()}, [*four[:2], dict(four[2], notch=notch)]))
    assert len(a) == 4 and immobility(a)[0] and not immobility(a[:3])[0]


def test_overlapping_parts_are_found():
    verdict = verify_plan(plan_of({"A": square(), "B": square(9.0)}, []))
    assert len(verdict.overlaps) == 1 and verdict.problems


def test_parts_that_share_an_edge_do_not_overlap():
    assert verify_plan(two_squares()).overlaps == []


def test_pin_inside_another_part_is_found():
    """A finger on A's right edge when B sits 3 mm away: its 5 mm pin cuts into B."""
    plan = plan_of({"A": square(), "B": square(13.0)},
                   [finger("A", 1, (10, 5), (-1, 0))])
    assert len(verify_plan(plan).pins_inside_parts) == 1


def test_pin_closer_than_the_clearance_is_found():
    """A finger point 0.1 mm inside the part: its pin stands only 0.1 mm off the edge."""
    plan = plan_of({"A": square()}, [finger("A", 0, (5, 0.1), (0, 1))])
    assert len(verify_plan(plan).pins_inside_parts) == 1


def test_finger_normal_that_is_not_the_edges_is_found():
    plan = plan_of({"A": square()}, [finger("A", 0, (5, 0), (0, -1))])
    assert any("inward normal" in p for p in verify_plan(plan).problems)


def test_pose_maps_input_in_cm_onto_placed_vertices():
    """A 1 cm square turned 90 degrees and moved to (100, 0) mm."""
    placed = {"id": "A", "vertices": [[100, 0], [100, 10], [90, 10], [90, 0]],
              "pose": {"x": 100, "y": 0, "theta_deg": 90}}
    plan = dict(plan_of({}, []), objects=[placed])
    given = {"units": "cm", "objects": [{"id": "A", "vertices": [[0, 0], [1, 0], [1, 1],
                                                                 [0, 1]]}]}
    assert verify_plan(plan, input_set=given).pose_mismatches == []
    placed["pose"]["theta_deg"] = 89.0
    assert verify_plan(plan, input_set=given).pose_mismatches


def test_pose_takes_a_vertex_dropped_within_the_fit_of_a_tiny_part():
    """A 2 mm^2 part whose vertex 0.005 mm off the line through its neighbours is
    dropped (round-off, within the 0.01 mm fit) changes its area by 0.12 %, over the
    relative bound but within half the fit along its outline; the same vertex 0.05 mm
    off, dropped, is a changed part."""
    def given(off: float) -> dict:
        return {"objects": [{"id": "A", "vertices": [[0, 0], [1, -off], [2, 0], [2, 1],
                                                     [0, 1]]}]}

    placed = {"id": "A", "vertices": [[0, 0], [2, 0], [2, 1], [0, 1]],
              "pose": {"x": 0, "y": 0, "theta_deg": 0}}
    plan = dict(plan_of({}, []), objects=[placed], fit_tolerance_mm=0.01)
    assert verify_plan(plan, input_set=given(0.005)).pose_mismatches == []
    assert verify_plan(plan, input_set=given(0.05)).pose_mismatches


# --- the corpus through the CLI -----------------------------------------------------------


def case_id(path: Path) -> str:
    return f"{path.parent.name}/{path.stem}"


def exact_twin(path: Path) -> Path | None:
    """``paper/<set>.json`` for ``robust/<set>-<kind>.json``, else None."""
    if path.parent.name != "robust":
        return None
    for kind in TWIN_KINDS:
        if path.stem.endswith(f"-{kind}"):
            twin = CASES / "paper" / f"{path.stem[: -len(kind) - 1]}.json"
            return twin if twin.exists() else None
    return None


def family(path: Path) -> str:
    twin = exact_twin(path)
    return case_id(twin if twin is not None else path)


def param(path: Path, *values, id: str | None = None):
    """A case as its own test id, in its family's xdist group (when xdist is there)."""
    marks = ([pytest.mark.xdist_group(family(path))]
             if importlib.util.find_spec("xdist") else [])
    return pytest.param(path, *values, id=id or case_id(path), marks=marks)


ALL = sorted(CASES.glob("*/*.json"))
TWINS = [p for p in ALL if exact_twin(p) is not None]


@dataclass
class Run:
    """One run of the CLI on a case: its exit code (None: it raised), what it printed on
    stderr (or the traceback it raised) and its output folder."""

    case: Path
    code: int | None
    stderr: str
    out: Path

    @cached_property
    def plan(self) -> dict:
        path = self.out / "plan.json"
        assert path.exists(), f"no plan.json: exit {self.code}, {self.last_line}"
        return json.loads(path.read_text())

    @property
    def last_line(self) -> str:
        lines = self.stderr.strip().splitlines()
        return lines[-1] if lines else "(nothing on stderr)"

    @property
    def fingers(self) -> int:
        return len(self.plan["fingers"])


def run_cli(case: Path, out: Path) -> Run:
    """``make-gripper CASE --out OUT --quiet --max-play inf --jobs 1`` in process
    (imported here, so that the verifier's own tests above run even while the planner
    does not import; one job, as the test workers keep the cores busy, and any number
    gives the same plan: tests/test_lanes.py). The corpus checks issue 11's claims on the
    paper's objective, the fewest pins however loose; the default play limit has its own
    tests below."""
    err = io.StringIO()
    try:
        from cli import main

        with contextlib.redirect_stderr(err):
            code = main([str(case), "--out", str(out), "--quiet", "--max-play", "inf",
                         "--jobs", "1"])
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception:
        return Run(case, None, err.getvalue() + traceback.format_exc(), out)
    return Run(case, code, err.getvalue(), out)


@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    """``runs(case)``: the case's run, made once per session (per xdist worker)."""
    done: dict[Path, Run] = {}

    def get(case: Path) -> Run:
        if case not in done:
            done[case] = run_cli(case, tmp_path_factory.mktemp("case") / case.stem)
        return done[case]

    return get


def unholdable_parts(plan: dict) -> list[str]:
    """The ids that plan.json names as parts that no pin can hold."""
    named = plan.get(UNHOLDABLE_KEY) or {}
    ids = {o["id"] for o in plan["objects"]}
    return [k for k in named if k in ids]


@pytest.mark.parametrize("case", [param(p) for p in ALL])
def test_case_exits_0_or_names_what_no_pin_holds(case, runs):
    """Exit 0; never 1 or a traceback. Exit 3 only for a case allowed it (our own and
    smooth-outlines), and only with plan.json naming the part that no pin can hold."""
    run = runs(case)
    assert run.code is not None, run.stderr
    assert run.code != 1, f"solver failure: {run.last_line}"
    if run.code == 3 and (case_id(case) in MAY_BE_UNHOLDABLE or case.parent.name == "own"):
        assert unholdable_parts(run.plan), "exit 3 but plan.json names no part unholdable"
        return
    assert run.code == 0, f"exit {run.code}: {run.last_line}"


@pytest.mark.parametrize("case", [param(p) for p in ALL])
def test_case_solids_read_back_closed(case, runs):
    """plate.stl is one watertight body; each part's file (plan.json's ``part_files``) is
    watertight."""
    run = runs(case)
    assert (run.out / "plate.stl").exists(), f"no plate.stl: exit {run.code}, {run.last_line}"
    plate = trimesh.load_mesh(run.out / "plate.stl")
    assert plate.is_watertight and len(plate.split(only_watertight=False)) == 1
    for obj in run.plan["objects"]:
        part = trimesh.load_mesh(run.out / run.plan["part_files"][obj["id"]])
        assert part.is_watertight and part.volume > 0, obj["id"]


@pytest.mark.parametrize("case", [param(p) for p in ALL])
def test_case_verifier_agrees_with_plan(case, runs):
    """The rebuilt whole-set test says what plan.json says; and exit 0 means held."""
    run = runs(case)
    verdict = verify_plan(run.plan)
    assert verdict.dof == 3 * len(run.plan["objects"])
    assert verdict.immobilized == run.plan["immobilized"], (
        f"verifier: rank {verdict.rank}/{verdict.dof}, margin {verdict.margin:.3g}; plan: "
        f"{run.plan['verification']}")
    assert verdict.immobilized or run.code != 0


@pytest.mark.parametrize("case", [param(p) for p in ALL])
def test_case_geometry_is_sound(case, runs):
    """No overlap, every pin clear of every part, poses that map the input onto the plan."""
    input_set = json.loads(case.read_text())
    verdict = verify_plan(runs(case).plan, input_set=input_set)
    assert not verdict.problems, "\n".join(verdict.problems)


@pytest.mark.parametrize(("case", "most"), [
    param(CASES / "paper" / "fig5e-three-isosceles-and-concave.json", 4, id="fig5e"),
    param(CASES / "paper" / "6-triangles.json", 7, id="6-triangles"),
])
def test_paper_set_is_held_with_no_more_fingers_than_known(case, most, runs):
    """fig5e: 4 fingers, which is also the least any set can have; six triangles: 7 or
    fewer (the slip margin costs one over the first-order bound of 6)."""
    run = runs(case)
    assert run.code == 0 and run.plan["immobilized"], f"exit {run.code}: {run.last_line}"
    assert run.fingers <= most


@pytest.mark.parametrize("case", [param(p) for p in TWINS if not p.stem.endswith("x0.5")])
def test_twin_needs_no_more_fingers_than_exact_set(case, runs):
    """Rounded to 3 decimals, turned and moved, or in inches: the same set plans as well
    as its exact twin (no more fingers; rounding may open a notch the exact set closes)."""
    twin, exact = runs(case), runs(exact_twin(case))
    assert twin.code == 0 and twin.plan["immobilized"], f"exit {twin.code}: {twin.last_line}"
    assert exact.code == 0, f"exact twin: exit {exact.code}: {exact.last_line}"
    assert twin.fingers <= exact.fingers


@pytest.mark.parametrize("case", [param(p) for p in TWINS if p.stem.endswith("x0.5")])
def test_halved_set_is_held_with_at_most_one_more_finger(case, runs):
    """Half size leaves less room for 5 mm pins: held still, one more pin at most."""
    half, exact = runs(case), runs(exact_twin(case))
    assert half.code == 0 and half.plan["immobilized"], f"exit {half.code}: {half.last_line}"
    assert verify_plan(half.plan).immobilized
    assert exact.code == 0, f"exact twin: exit {exact.code}: {exact.last_line}"
    assert half.fingers <= exact.fingers + 1


SAME_TWICE = CASES / "robust" / "6-triangles-rounded.json"


@pytest.mark.parametrize("case", [param(SAME_TWICE)])
def test_same_input_twice_gives_same_plan(case, runs, tmp_path):
    first, again = runs(case), run_cli(case, tmp_path / "again")
    assert (first.code, again.code) == (0, 0), f"{first.last_line} / {again.last_line}"
    assert without_timings(again.plan) == without_timings(first.plan)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(["3-triangles", "4-squares", "fig5e-three-isosceles-and-concave"]),
       digits=st.integers(2, 6), turn=st.floats(0.0, 2 * math.pi),
       shift=st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000)))
def test_rounded_turned_moved_sets_plan_within_one_finger(name, digits, turn, shift):
    """Rounding to 2-6 decimals, turning and moving a built-in set never raises and never
    changes the finger count by more than one (issue 11)."""
    from sgmo.objectset import ObjectSet
    from sgmo.planner import PlanOptions, plan_object_set
    from sgmo.sets import builtin_set

    exact = builtin_set(name)
    c, s = math.cos(turn), math.sin(turn)
    moved = {p.id: np.round(p.polygon.vertices @ np.array([[c, s], [-s, c]]) + shift, digits)
             for p in exact.parts}
    twin = plan_object_set(ObjectSet.from_vertices(name, moved),
                           options=PlanOptions(max_play=math.inf))
    assert twin.held and verify_plan(twin.to_dict()).immobilized
    assert abs(len(twin.fingers) - _exact_fingers(name)) <= 1


@functools.cache
def _exact_fingers(name: str) -> int:
    """The fingers of the exact built-in set at ``--max-play inf``, planned once a name."""
    from sgmo.planner import PlanOptions, plan_object_set
    from sgmo.sets import builtin_set

    return len(plan_object_set(builtin_set(name),
                               options=PlanOptions(max_play=math.inf)).fingers)


#: The built-in sets held in groups apart at the default play limit (sgmo.groups).
DENSE = {"10-triangles", "20-triangles"}


@pytest.mark.parametrize("case", sorted((CASES / "paper").glob("*.json")),
                         ids=lambda p: p.stem)
def test_paper_set_at_the_default_play_limit_is_held_within_it_and_mounted(case, tmp_path):
    """Issue 12, "Done when": every built-in set at the default --max-play (1 mm) is held,
    verified from plan.json alone, and no hull vertex moves farther than 1 mm (36
    directions, scipy). Issue 15: each takes the ISO 9409 mount, its plate closed and no
    pin within a wall of a screw hole, counterbore or the dowel (tests/test_mount.py takes
    a few of them apart). Planned with the options the command line gives (cli.plan_options,
    cli.fixture_options) but without the report: the corpus above runs the CLI whole."""
    from cli import build_parser, fixture_options, plan_options
    from fixtures import build_fixture
    from fixtures.export import write_stl
    from fixtures.mount import MOUNT_WALL_MM
    from sgmo.inputs import load_object_set
    from sgmo.planner import plan_object_set
    from tests.verify import point_play

    args = build_parser().parse_args([str(case), "--mount", "iso9409-50"])
    made = plan_object_set(load_object_set([str(case)]), options=plan_options(args))
    fixture = build_fixture(made, options=fixture_options(args))
    plan = json.loads(json.dumps({**made.to_dict(), "fixture": fixture.to_dict()}))
    assert plan["held"] and plan["play"]["within_limit"] and plan["play"]["limit_mm"] == 1.0
    # ten and twenty triangles stacked round a corner leave inner ones out of every pin's
    # reach at 1 mm: groups of six (and the rest), laid apart, are held within it
    assert plan["search"]["best"].startswith("groups of 6") == (case.stem in DENSE)
    verdict = verify_plan(plan)
    assert verdict.immobilized and verdict.sound, verdict.problems
    assert max(point_play(plan).values()) <= 1.0
    holes, pins = plan["fixture"]["mount"]["holes"], plan["fixture"]["pins"]
    assert [h["kind"] for h in holes] == ["screw"] * 4 + ["dowel"]
    clear = [math.dist(h["center"], p["center"]) - 0.5 * max(h["diameter"], h["counterbore"] or 0)
             - p["radius"] >= MOUNT_WALL_MM - 1e-9 for h in holes for p in pins]
    assert len(clear) == 5 * len(plan["fingers"]) and all(clear)
    write_stl(fixture.plate, tmp_path / "plate.stl")
    assert trimesh.load_mesh(tmp_path / "plate.stl").is_watertight


def test_a_plan_stopped_by_the_time_cap_still_writes_every_file(tmp_path):
    """A safety cap too short to finish: exit 0 or 3, every file written, and plan.json
    says the cap stopped the work; not held, it names the cap, and no part as one no pin
    holds (a part whose own test the cap cut short was called so)."""
    from cli import main

    out = tmp_path / "capped"
    code = main([str(CASES / "robust" / "mixed-30.json"), "--out", str(out), "--quiet",
                 "--time-cap", "0.05"])
    assert code in (0, 3)
    plan = json.loads((out / "plan.json").read_text())
    assert plan["search"]["time_capped"]
    if code == 3:
        assert plan["not_held_because"].startswith("the safety time cap stopped")
        assert not plan["unheld_parts"]
    for name in plan["files"]:
        assert (out / name).stat().st_size > 0
