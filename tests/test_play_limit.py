"""The play limit (issue 12): the point play bound against an independent LP, --max-play
at the planner and the CLI, exit codes 2 and 4."""

import json
import math
import re

import numpy as np
import pytest

from cli import EXIT_LOOSE, EXIT_NOT_IMMOBILIZED, EXIT_OK, EXIT_USAGE, main
from sgmo.errors import InputError
from sgmo.objectset import ObjectSet
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.quality import PLAY_COS
from sgmo.sets import builtin_set

from .conftest import problem_of, square
from .verify import point_play


def test_point_play_bounds_the_farthest_vertex_motion_of_a_held_square():
    """A 20 mm square, one pin on each side off the middle (no pinwheel, no spin): our
    bound is never below the farthest motion over every vertex and 360 directions, and
    at most 1 / cos(pi / 8) above it."""
    _, problem, _ = problem_of([square(20.0)])
    picks = ((0, 0.2), (1, 0.8), (2, 0.2), (3, 0.8))
    bound = problem.point_play(picks, clearance=0.2)[0]
    from scipy.optimize import linprog

    rows = problem.rows(picks)
    truth = 0.0
    for angle in np.radians(np.arange(0, 360, 1.0)):
        d = np.array([math.cos(angle), math.sin(angle)])
        for p in square(20.0).vertices:
            c = np.array([10.0, 10.0])
            q = np.array([d[0], d[1], ((p - c)[0] * d[1] - (p - c)[1] * d[0]) / problem.length])
            res = linprog(-q, A_ub=-rows, b_ub=np.full(4, 0.2), bounds=[(None, None)] * 3,
                          method="highs")
            truth = max(truth, -res.fun)
    assert truth <= bound <= truth / PLAY_COS + 1e-9
    # translation alone already takes any point 0.2 mm: the play is at least the clearance
    assert truth >= 0.2


@pytest.mark.parametrize("name", ["2-triangles"])
def test_a_plan_within_the_limit_keeps_every_vertex_within_it(name):
    """Recomputed from plan.json alone (every hull vertex, 36 directions, scipy), the
    plan meets the bound it says it meets; and it needs more pins than the loosest."""
    tight = plan_object_set(builtin_set(name), options=PlanOptions(max_play=1.0))
    loose = plan_object_set(builtin_set(name), options=PlanOptions(max_play=math.inf))
    assert tight.tight and loose.max_point > 1.0
    recomputed = point_play(tight.to_dict())
    assert max(recomputed.values()) <= 1.0
    assert max(recomputed.values()) <= tight.max_point + 1e-9
    assert len(tight.fingers) > len(loose.fingers)


def test_a_limit_out_of_reach_gives_the_tightest_gripper_in_reach():
    """Six triangles at 0.3 mm, closer than any pins reach: each part is held apart and
    tightened toward the closest limit in reach. It came back untightened (2.07 mm)
    where 0.5 mm gives 0.43 mm: asking for a tighter gripper must not give a looser one."""
    asked = plan_object_set(builtin_set("6-triangles"), options=PlanOptions(max_play=0.3))
    easier = plan_object_set(builtin_set("6-triangles"), options=PlanOptions(max_play=0.5))
    assert asked.held and not asked.tight and easier.tight
    assert asked.max_point <= easier.max_point + 1e-9 < 0.5
    assert max(point_play(asked.to_dict()).values()) <= asked.max_point + 1e-9


def test_a_limit_in_reach_that_the_tightening_misses_gives_the_tightest_it_meets():
    """One 40 mm L at 0.5 mm: every pin position together would meet it, but the greedy
    tightening stalls there and came back untightened (3 pins, 1.17 mm), looser than the
    default 1 mm's 0.85 mm; toward 0.55 mm it meets that limit (0.51 mm)."""
    el = ObjectSet.from_vertices("L", {"L": [[0, 0], [40, 0], [40, 8], [8, 8], [8, 40],
                                              [0, 40]]})
    asked = plan_object_set(el, options=PlanOptions(max_play=0.5))
    default = plan_object_set(el, options=PlanOptions())
    assert asked.held and not asked.tight and default.tight
    assert asked.max_point < 0.55 < default.max_point
    assert max(point_play(asked.to_dict()).values()) <= asked.max_point + 1e-9


def test_a_limit_below_the_clearance_is_refused():
    with pytest.raises(InputError, match="below the clearance"):
        PlanOptions(max_play=0.1, clearance=0.2)


def test_cli_limit_below_the_clearance_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["2-triangles", "--out", str(out), "--max-play", "0.1"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "clearance" in err[0] and not out.exists()


def test_cli_held_but_looser_than_asked_exits_4_with_every_file(tmp_path, capsys):
    """Two squares at 0.25 mm, just above the clearance: no pins the planner reaches get
    there, and the tightest held plan comes back; files written, exit 4, the summary says
    how loose."""
    out = tmp_path / "o"
    code = main(["2-squares", "--out", str(out), "--max-play", "0.25"])
    plan = json.loads((out / "plan.json").read_text())
    assert code == EXIT_LOOSE and plan["held"] and not plan["play"]["within_limit"]
    assert plan["play"]["max_point_mm"] > plan["play"]["limit_mm"] == 0.25
    assert "LOOSER THAN --max-play" in capsys.readouterr().out
    for name in plan["files"]:
        assert (out / name).stat().st_size > 0


def test_cli_within_the_limit_exits_0(tmp_path):
    out = tmp_path / "o"
    assert main(["2-squares", "--out", str(out), "--max-play", "1", "--quiet"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert plan["play"]["within_limit"] and plan["play"]["max_point_mm"] <= 1.0
    assert all(o["point_mm"] <= 1.0 for o in plan["play"]["per_object"].values())


def test_a_disc_read_from_rounded_coordinates_is_held_by_three_pins():
    """A 48-gon disc rounded to 0.01 mm (met in a random set) is held up to its turn by
    three pins on points of its curve; no pin on it has a place on a straight stretch, and
    the play MILP, which chooses among those, once crashed on none."""
    from sgmo.objectset import ObjectSet

    a = np.linspace(0, 2 * math.pi, 48, endpoint=False)
    disc = np.round(np.column_stack([-130.6 + 20.3 * np.cos(a), 52.6 + 20.3 * np.sin(a)]), 2)
    plan = plan_object_set(ObjectSet.from_vertices("washer", {"disc": disc}))
    assert plan.held and plan.tight and len(plan.fingers) == 3


def test_a_disc_rounded_coarser_than_the_fit_is_named_with_the_fit_that_holds_it():
    """A disc rounded to 0.1 mm (23 mm radius): its radius varies by about 0.1 mm, so at
    the 0.01 mm fit it is a 48-gon whose 3 mm edges cannot stop it turning. The plan says
    so and names the fit tolerance at which it is a circle, and at that fit it is held."""
    from sgmo.objectset import ObjectSet

    a = np.linspace(0, 2 * math.pi, 48, endpoint=False)
    disc = np.round(np.column_stack([421.5 + 23.4 * np.cos(a), -278.6 + 23.4 * np.sin(a)]), 1)
    parts = ObjectSet.from_vertices("disc", {"disc": disc})
    plan = plan_object_set(parts)
    found = re.search(r"at a fit tolerance of ([0-9.]+) mm it is held", plan.unheld["disc"])
    assert not plan.held and found and 0.01 < float(found.group(1)) <= 0.1
    plan = plan_object_set(parts, options=PlanOptions(fit=float(found.group(1))))
    assert plan.held and plan.tight and len(plan.fingers) == 3


def test_a_single_part_looser_than_the_limit_is_scored_once():
    """A 60 x 8 mm bar at 0.2 mm (the clearance: out of every pin's reach) is held and
    loose; held apart it would be the same arrangement, so it is not solved again as
    its own group, nor called "apart"."""
    bar = np.array([[0, 0], [60, 0], [60, 8], [0, 8.0]])
    plan = plan_object_set(ObjectSet.from_vertices("bar", {"bar": bar}),
                           options=PlanOptions(max_play=0.2))
    assert plan.held and not plan.tight and plan.max_point > 0.2
    assert plan.search.evaluated == 1 and "apart" not in plan.search.best


def test_the_parts_pins_can_hold_are_held_beside_one_no_pin_holds():
    """The coarse disc with two squares: the squares are planned on their own and held
    within the limit, the disc is laid apart with no pin, and the whole-set LP's free
    motion moves the disc alone."""
    from sgmo.objectset import ObjectSet

    a = np.linspace(0, 2 * math.pi, 48, endpoint=False)
    disc = np.round(np.column_stack([421.5 + 23.4 * np.cos(a), -278.6 + 23.4 * np.sin(a)]), 1)
    parts = {"a": square(30.0).vertices, "disc": disc, "b": square(30.0, 40.0).vertices}
    plan = plan_object_set(ObjectSet.from_vertices("disc and squares", parts))
    assert not plan.held and list(plan.unheld) == ["disc"]
    assert "laid apart" in plan.search.best
    moving = {pid for pid, t in plan.free_motion.items() if np.abs(t).max() > 1e-9}
    assert moving == {"disc"}
    assert {c.object for f in plan.fingers for c in f.contacts} == {"a", "b"}
    # the squares alone: the same count of pins, held and within the limit
    alone = plan_object_set(ObjectSet.from_vertices("squares", {k: parts[k] for k in "ab"}))
    assert alone.held and alone.tight and len(plan.fingers) == len(alone.fingers)


def star(spikes: int = 40, tip: float = 25.0, root: float = 10.0) -> np.ndarray:
    """A star of ``spikes`` spikes, tips ``tip`` mm and roots ``root`` mm from its centre:
    at 40, tips 3.9 mm apart along 15 mm edges, no 5 mm pin between them."""
    a = np.arange(2 * spikes) * math.pi / spikes
    r = np.where(np.arange(2 * spikes) % 2 == 0, tip, root)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def test_parts_that_meet_nowhere_are_laid_apart_and_named(tmp_path):
    """Two stars of 40 spikes: no edge of theirs is on their hull, so no candidate lays
    one against the other (the search tried 400 for 3 minutes, past the clock, and exited
    1: "no arrangement of the parts could be laid"). Within the budget they are laid
    apart, and each is named: its edges are long, but no pin fits against them. A square
    beside a star is held."""
    two = plan_object_set(ObjectSet.from_vertices("stars", {"a": star(), "b": star()}))
    assert two.search.best.startswith("apart") and two.search.spent < 2 * two.search.budget
    assert not two.search.time_capped and sorted(two.unheld) == ["a", "b"]
    assert all(why.startswith("no 5 mm pin (1 mm from each corner) fits against an edge")
               for why in two.unheld.values())
    mixed = plan_object_set(ObjectSet.from_vertices(
        "star and square", {"star": star(), "sq": square(20.0).vertices}))
    assert list(mixed.unheld) == ["star"] and mixed.immobilized is False
    assert {c.object for f in mixed.fingers for c in f.contacts} == {"sq"}
    tiny = plan_object_set(ObjectSet.from_vertices("tiny", {"t": square(2.0).vertices}))
    assert tiny.unheld == {"t": "no edge is long enough for a 5 mm pin (1 mm from each "
                                "corner)"}


def test_a_set_no_candidate_lays_is_held_apart(monkeypatch):
    """Whatever keeps every candidate from being laid, the plan is the parts apart, each
    held on its own, verified: not an internal error."""
    import sgmo.search
    from sgmo.errors import InfeasibleError

    def nowhere(*args, **kwargs):
        raise InfeasibleError("found no place for part 1")

    monkeypatch.setattr(sgmo.search, "arrange", nowhere)
    plan = plan_object_set(builtin_set("3-squares"), options=PlanOptions(max_play=math.inf))
    assert plan.held and plan.search.best == "apart (each part held on its own)"
    assert plan.search.evaluated == 1 and plan.search.candidates >= 1


def test_a_sliver_no_pin_keeps_in_place_is_named_and_exits_3(tmp_path, capsys):
    """A 1.6 mm thin triangle alone (met in a random set, where other parts then held it
    from the side): pins on its edges hold it to first order, but within the play some
    contact slides onto a corner. The plan says which part and why, and the CLI exits 3
    with every file written."""
    from cli import EXIT_NOT_IMMOBILIZED
    from sgmo.objectset import ObjectSet

    sliver = {"sliver": [[-202.934, -79.524], [-204.624, -77.949], [-219.459, -78.732]]}
    plan = plan_object_set(ObjectSet.from_vertices("sliver", sliver))
    assert not plan.held and list(plan.unheld) == ["sliver"]
    assert "too short for the pins" in plan.unheld["sliver"]
    path = tmp_path / "sliver.json"
    path.write_text(json.dumps({"units": "mm", "objects": [
        {"id": k, "vertices": np.asarray(v).tolist()} for k, v in sliver.items()]}))
    assert main([str(path), "--out", str(tmp_path / "out")]) == EXIT_NOT_IMMOBILIZED
    assert "sliver: pins on its" in capsys.readouterr().out
    assert (tmp_path / "out" / "plate.stl").exists()


def test_discs_drawn_coarsely_are_named_and_the_rest_held_apart(tmp_path):
    """Eight parts, two of them 96-gon discs whose coordinates were rounded (round only
    within 0.06 mm), at 0.5 mm: nothing holds the whole set, and each disc alone is held
    only by its chords' lever arms, 20 mm loose. The plan names both discs with the fit
    tolerance at which they are circles (it named no part: "a contact can slip"); with
    that tolerance they are (--fit-tolerance 0.1 holds the set, 1.3 mm loose: p1, a
    long bar, alone takes that)."""
    from pathlib import Path

    case = Path(__file__).parent / "data" / "coarse-discs.json"
    out = tmp_path / "o"
    assert main([str(case), "--out", str(out), "--quiet", "--max-play", "0.5"]) == \
        EXIT_NOT_IMMOBILIZED
    named = json.loads((out / "plan.json").read_text())["unheld_parts"]
    assert sorted(named) == ["Teil-3", "p7"]
    assert all("at a fit tolerance of 0.1 mm it is held as a circle" in why
               for why in named.values())


def test_pins_printed_with_no_clearance_leave_no_play(tmp_path):
    """``--clearance 0``: the parts move only within the fit's gaps (none here), so every
    point's play is 0, written as 0 and not -0.000, and the play MILP, whose certificates
    no clearance bounds, is not asked (it divided by zero, a warning on stderr)."""
    import warnings

    objects = [{"id": "a", "vertices": [[0, 0], [30, 0], [30, 20], [0, 20]]},
               {"id": "b", "vertices": [[30, 0], [50, 0], [40, 20]]}]
    (tmp_path / "set.json").write_text(json.dumps({"objects": objects}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main([str(tmp_path / "set.json"), "--out", str(tmp_path / "o"), "--quiet",
                     "--clearance", "0", "--jobs", "1"]) == EXIT_OK
    plan = json.loads((tmp_path / "o" / "plan.json").read_text())
    play = [plan["play"]["max_point_mm"], *(p["point_mm"] for p in
                                            plan["play"]["per_object"].values())]
    assert plan["held"] and all(v == 0.0 and math.copysign(1.0, v) > 0 for v in play), play


def test_a_loose_plan_says_which_coarse_discs_turn_and_the_fit_that_holds_them(
        tmp_path, capsys):
    """The two coarse discs of the case above alone, at 0.5 mm: held to first order by
    their chords' lever arms, 68 mm loose, and in truth each turns a full circle between
    its pins (sgmo.turns; it was exit 4, held): not held, exit 3. The summary and
    plan.json say which parts those are and the fit tolerance at which they are circles."""
    from pathlib import Path

    case = json.loads((Path(__file__).parent / "data" / "coarse-discs.json").read_text())
    discs = [o for o in case["objects"] if o["id"] in ("Teil-3", "p7")]
    (tmp_path / "discs.json").write_text(json.dumps({**case, "objects": discs}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "discs.json"), "--out", str(out), "--max-play", "0.5"]) == \
        EXIT_NOT_IMMOBILIZED
    assert ("note          Teil-3, p7: round only within 0.064 mm, more than the fit "
            "tolerance (0.01 mm), so they turn on the chords; at --fit-tolerance 0.1 they "
            "are held as circles") in capsys.readouterr().out
    plan = json.loads((out / "plan.json").read_text())
    assert {pid: c["round_at_fit_mm"] for pid, c in plan["coarse_circles"].items()} == \
        {"Teil-3": 0.1, "p7": 0.1}
    assert sorted(plan["turns_freely"]) == ["Teil-3", "p7"]

