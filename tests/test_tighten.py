"""Tightening to a play limit (issue 12): sgmo.tighten's heuristic and play MILP, and the
planner's fewest pins under --max-play."""

import math

import numpy as np
import pytest

from sgmo.evaluation import evaluate
from sgmo.immobility import check_immobility
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.quality import PLAY_COS
from sgmo.search import ArrangementSearch
from sgmo.sets import builtin_set
from sgmo.tighten import fewest_within, play_positions, tighten
from sgmo.tolerance import Tolerances

from .conftest import problem_of, square
from .verify import point_play, verify_plan

LIMIT, CLEARANCE, CORNER = 1.0, 0.2, 0.4


def _margin(problem, picks):
    margins, _, _ = problem.excess(picks, clearance=CLEARANCE, corner=CORNER,
                                   max_play=LIMIT)
    return float(margins.min())


def test_play_positions_keep_their_contacts_off_the_corners():
    """Every offered pin on a stretch keeps more than the limit plus the corner allowance
    from both ends of its edge, so no motion within the limit slides it off."""
    _, problem, _ = problem_of([square(20.0)])
    options = play_positions(problem, keep=LIMIT + CORNER)
    assert len(options) == 3 * len(problem.segments) + len(problem.notches)
    for k, u in options:
        seg = problem.segments[k]
        edge = np.linalg.norm(seg.p1 - seg.p0) / (seg.s1 - seg.s0)
        s, _ = seg.at(u)
        assert min(s, 1.0 - s) * edge > LIMIT + CORNER


def test_a_loose_square_is_tightened_and_every_pin_left_is_needed():
    """Four pins near the middles of a 20 mm square's sides let it turn: tightening
    brings every point within 1 mm, and no pin of the answer can go."""
    _, problem, _ = problem_of([square(20.0)])
    loose = ((0, 0.45), (1, 0.55), (2, 0.45), (3, 0.55))
    assert problem.point_play(loose, clearance=CLEARANCE).max() > 3 * LIMIT
    picks, margin, added = tighten(problem, loose, clearance=CLEARANCE, corner=CORNER,
                                   max_play=LIMIT, most=8)
    assert margin > 0 and math.isclose(margin, _margin(problem, picks))
    assert problem.point_play(picks, clearance=CLEARANCE).max() <= LIMIT / PLAY_COS
    assert added == max(0, len(picks) - len(loose))
    for i in range(len(picks)):
        rest = picks[:i] + picks[i + 1:]
        assert not check_immobility(problem.matrix(rest)).immobilized \
            or _margin(problem, rest) <= 0


def _greedy(name: str, options: PlanOptions):
    parts = builtin_set(name).parts
    polygons = [p.polygon for p in parts]
    tol = Tolerances.for_polygons([p.vertices for p in polygons], fit=options.fit)
    _, poses = ArrangementSearch(polygons, tol, seed=0).next()
    return evaluate(polygons, poses, tol, options)


@pytest.mark.parametrize(("name", "fewer"), [("2-squares", False), ("3-squares", True)])
def test_the_play_milp_keeps_every_limit_with_no_more_pins(name, fewer):
    """On the greedy arrangement: the play MILP's answer keeps every limit by the exact
    LPs and has fewer pins than the heuristic's tightening of the fewest held pins (3
    squares: 7 against 13; 2 squares' 6 are its first-order minimum, which none beats);
    the planner's own answer for the arrangement is minimal in the sense that no pin can
    go."""
    ev = _greedy(name, PlanOptions(max_play=LIMIT))
    problem, picks = ev.problem, ev.solution.picks
    assert ev.solution.within and _margin(problem, picks) > 0
    for i in range(len(picks)):
        rest = picks[:i] + picks[i + 1:]
        assert not check_immobility(problem.matrix(rest)).immobilized \
            or _margin(problem, rest) <= 0
    # the fewest pins that hold, however loose: what tightening starts from
    held = _greedy(name, PlanOptions(max_play=math.inf)).solution.picks
    heuristic, margin, _ = tighten(problem, held, clearance=CLEARANCE, corner=CORNER,
                                   max_play=LIMIT, most=12)
    assert margin > 0
    exact = fewest_within(problem, heuristic, clearance=CLEARANCE, corner=CORNER,
                          max_play=LIMIT, nodes=40)
    assert (exact is not None) == fewer
    if exact is not None:
        assert len(exact) < len(heuristic) and _margin(problem, exact) > 0


def test_the_whole_plan_meets_the_limit_from_plan_json_alone():
    """Three squares at 1 mm (the play MILP's 7 pins, against 13 from tightening): the
    independent checker finds them held and every hull vertex within 1 mm."""
    plan = plan_object_set(builtin_set("3-squares"), options=PlanOptions(max_play=LIMIT))
    doc = plan.to_dict()
    assert plan.tight and verify_plan(doc).immobilized and max(point_play(doc).values()) <= LIMIT
    assert len(plan.fingers) <= 7


def test_two_pins_exchanged_for_one_keep_every_limit():
    """The default set, six triangles, on the greedy arrangement at 1 mm: tightening the
    fewest held pins ends at 11, and none can go alone; two of them exchanged for one
    pin give 10 that hold (the exact whole-set test) and keep every limit (the exact
    LPs), and the exchange then finds no pair more."""
    from sgmo.tighten import exchange

    problem = _greedy("6-triangles", PlanOptions(max_play=LIMIT)).problem
    held = _greedy("6-triangles", PlanOptions(max_play=math.inf)).solution.picks
    heuristic, margin, _ = tighten(problem, held, clearance=CLEARANCE, corner=CORNER,
                                   max_play=LIMIT, most=22)
    assert margin > 0 and len(heuristic) == 11
    assert all(not check_immobility(problem.matrix(heuristic[:i] + heuristic[i + 1:]))
               .immobilized or _margin(problem, heuristic[:i] + heuristic[i + 1:]) <= 0
               for i in range(len(heuristic)))
    fewer = exchange(problem, heuristic, clearance=CLEARANCE, corner=CORNER, max_play=LIMIT)
    assert len(fewer) == 10 and len(set(fewer) - set(heuristic)) >= 1
    assert check_immobility(problem.matrix(fewer)).immobilized and _margin(problem, fewer) > 0
    assert exchange(problem, fewer, clearance=CLEARANCE, corner=CORNER,
                    max_play=LIMIT) == fewer


def test_each_run_is_exchanged_on_a_set_placed_once(monkeypatch):
    """Ten squares (more parts than get a second placement), the greedy arrangement at
    1 mm: with every tightening run exchanged, 16 pins that hold and keep every limit;
    with only the best run's answer exchanged, 17."""
    import sgmo.tighten

    problem = _greedy("10-squares", PlanOptions(max_play=LIMIT)).problem
    held = _greedy("10-squares", PlanOptions(max_play=math.inf)).solution.picks
    each, margin, _ = tighten(problem, held, clearance=CLEARANCE, corner=CORNER,
                              max_play=LIMIT, most=22)
    assert len(each) == 16 and margin > 0 and math.isclose(margin, _margin(problem, each))
    assert check_immobility(problem.matrix(each)).immobilized
    monkeypatch.setattr(sgmo.tighten, "_exchanged_each", lambda _: False)
    best, margin, _ = tighten(problem, held, clearance=CLEARANCE, corner=CORNER,
                              max_play=LIMIT, most=22)
    gauge, options = sgmo.tighten._gauged(problem, clearance=CLEARANCE, corner=CORNER,
                                          max_play=LIMIT)
    assert len(sgmo.tighten._exchange(gauge, best, margin, options)[0]) == 17


def test_a_clock_run_out_stops_the_tightening_where_it_is():
    """The safety cap reaches into the tightening (200 squares with --time-cap 20 ran
    past 140 s there, and the plan said it was not capped): with the clock out, no pin
    is added or dropped and the clock says it fired; without it, pins are added."""
    from sgmo.effort import SafetyClock

    ev = _greedy("3-squares", PlanOptions(max_play=math.inf))
    held = ev.solution.picks
    limits = {"clearance": 0.2, "corner": 0.4, "max_play": 1.0, "most": 20}
    clock = SafetyClock(0.0)
    picks, _, added = tighten(ev.problem, held, **limits, clock=clock)
    assert (picks, added) == (tuple(held), 0) and clock.hit
    assert tighten(ev.problem, held, **limits)[2] > 0
