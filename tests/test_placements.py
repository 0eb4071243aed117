"""The finger hunt's placements and restarts (sgmo.fingers.minimum_fingers): several
placements tightened to a play limit keep the best; a hunt that starts its MILP again
reuses the uncut model's answer instead of solving it twice."""

from __future__ import annotations

import math

import pytest

import sgmo.fingers as fingers
from sgmo.milp import FingerMilp
from sgmo.planner import PlanOptions

from .test_tighten import _greedy

OPTIONS = PlanOptions()
LIMITS = {"clearance": OPTIONS.clearance, "corner": OPTIONS.corner_allowance}


@pytest.fixture(scope="module")
def six_of_ten():
    """The first group that the planner holds apart for ten triangles at 1 mm, laid as
    sgmo.groups lays it (the greedy, moved into its row): its own finger problem."""
    from sgmo.arrangement import arrange
    from sgmo.evaluation import finger_problem
    from sgmo.groups import laid_apart
    from sgmo.planner import _fitted
    from sgmo.sets import builtin_set
    from sgmo.tolerance import Tolerances

    parts = [_fitted(p, OPTIONS.fit) for p in builtin_set("10-triangles").parts]
    tol = Tolerances.for_polygons([p.vertices for p in parts], fit=OPTIONS.fit)
    groups = [list(range(6)), list(range(6, 10))]
    poses = laid_apart(parts, groups, [arrange([parts[i] for i in g], tol) for g in groups],
                       OPTIONS)
    return finger_problem([parts[i].moved(poses[i]) for i in groups[0]], tol, OPTIONS)[1]


def test_two_placements_keep_the_better_one_with_any_jobs():
    """Six squares' greedy arrangement at 1 mm: the pins placed from seed 0 tighten to
    14, from seed 1 to 10; two placements give the 10, within the limit by the exact LPs.
    In a pool of two, with another problem beside it (minimum_fingers_each, as
    sgmo.groups asks), each gets the answer it gets alone."""
    problem = _greedy("6-squares", PlanOptions()).problem
    kw = {**LIMITS, "nodes": OPTIONS.nodes, "max_play": 1.0, "seed": 0, "quick": True}
    first = fingers.minimum_fingers(problem, **kw)
    both = fingers.minimum_fingers(problem, placements=2, **kw)
    assert first.within and both.within
    assert len(both.picks) < len(first.picks)
    assert problem.least_excess(both.picks, max_play=1.0, **LIMITS) > 0
    squares = _greedy("2-squares", PlanOptions(max_play=math.inf)).problem
    together = fingers.minimum_fingers_each([problem, squares], placements=[2, 1],
                                            at_most=None, clock=None, jobs=2, **kw)
    assert together == [both, fingers.minimum_fingers(squares, **kw)]


def test_a_hunt_started_again_solves_its_uncut_milp_once(monkeypatch):
    """Three triangles' greedy arrangement: the hunt drops slipping notch pins until
    nothing is left and starts the MILP again; its first answer is the uncut model's,
    already known. The same pins as solving it again, one MILP solve fewer."""
    problem = _greedy("3-triangles", PlanOptions(max_play=math.inf)).problem
    solves = []
    solve = FingerMilp.solve

    def counted(self, **kw):
        solves.append(1)
        return solve(self, **kw)

    monkeypatch.setattr(FingerMilp, "solve", counted)
    kw = {**LIMITS, "nodes": OPTIONS.nodes}
    reused = fingers.minimum_fingers(problem, **kw)
    with_reuse = len(solves)

    def always(self):
        self.fresh = False
        return self.model.solve(nodes=self.nodes)

    monkeypatch.setattr(fingers._Hunt, "_solve", always)
    solves.clear()
    solved = fingers.minimum_fingers(problem, **kw)
    assert solved.picks == reused.picks
    assert len(solves) == with_reuse + 1


def test_groups_take_two_placements_only_where_they_pay(six_of_ten):
    """A group of six in a set of ten (ten triangles: 19 pins with two, 20 with one) is
    tightened from two placements, the same group in a set of twenty from one (the same
    37 pins in 5.8 s, not 9.0 s), and a part alone from two in a set of any size."""
    from sgmo.groups import _placements
    from sgmo.options import PLACEMENTS

    from .conftest import problem_of, square

    _, alone, _ = problem_of([square(20.0)])
    assert _placements(six_of_ten, 10) == PLACEMENTS == 2
    assert _placements(six_of_ten, 20) == 1
    assert _placements(alone, 50) == PLACEMENTS
