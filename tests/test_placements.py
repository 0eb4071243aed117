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
def five_triangles():
    """The five triangles' greedy arrangement (its finger problem)."""
    return _greedy("5-triangles", PlanOptions(max_play=math.inf)).problem


def test_two_placements_keep_the_better_one_with_any_jobs(five_triangles):
    """At 1 mm the pins placed from seed 0 tighten to 12, from seed 1 to 11; two
    placements give the 11, within the limit by the exact LPs, with one job or two."""
    problem = five_triangles
    kw = {**LIMITS, "nodes": OPTIONS.nodes, "max_play": 1.0}
    first = fingers.minimum_fingers(problem, seed=0, **kw)
    both = fingers.minimum_fingers(problem, seed=0, placements=2, **kw)
    assert first.within and both.within
    assert len(both.picks) < len(first.picks)
    assert problem.least_excess(both.picks, max_play=1.0, **LIMITS) > 0
    again = fingers.minimum_fingers(problem, seed=0, placements=2, jobs=2, **kw)
    assert again == both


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


def test_several_problems_placed_at_once_get_each_ones_own_answer(five_triangles):
    """sgmo.groups solves its groups' problems at once (minimum_fingers_each): five
    triangles from two placements and two squares from one, in a pool of two and one by
    one, are what minimum_fingers gives each alone."""
    five = five_triangles
    two = _greedy("2-squares", PlanOptions(max_play=math.inf)).problem
    kw = {**LIMITS, "nodes": OPTIONS.nodes, "max_play": 1.0, "seed": 0, "quick": True}
    alone = [fingers.minimum_fingers(five, placements=2, **kw),
             fingers.minimum_fingers(two, **kw)]
    for jobs in (1, 2):
        assert fingers.minimum_fingers_each([five, two], placements=[2, 1], at_most=None,
                                            clock=None, jobs=jobs, **kw) == alone
    assert len(alone[0].picks) == 11 and alone[1].within
