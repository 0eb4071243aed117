"""The warm whole-set test (sgmo.immobility.HoldTest): along any walk of pin choices it
gives the verdict of a fresh :func:`sgmo.immobility.holds` on the same rows."""

import pickle

from hypothesis import given, settings
from hypothesis import strategies as st

from sgmo.immobility import HoldTest, holds
from sgmo.playcache import PlayCache

from .test_playcache import _three_squares


@settings(max_examples=12, deadline=None)
@given(st.lists(st.sets(st.integers(0, 10**6), min_size=1, max_size=9),
                min_size=2, max_size=8))
def test_a_warm_hold_test_gives_the_fresh_verdict_along_any_walk(steps):
    """Choices drawn from the held answer's pins and the play positions, pins added and
    dropped between steps (so that some choices hold and some do not); a reset in the
    middle starts the LP afresh and changes no verdict."""
    ev, options = _three_squares()
    problem = ev.problem
    pool = list(dict.fromkeys((*ev.solution.picks, *options)))
    test = HoldTest(problem.internal, lambda pick: problem.rows((pick,)))
    for k, step in enumerate(steps):
        picks = tuple(pool[j % len(pool)] for j in sorted(step))
        if k == len(steps) // 2:
            test.reset()
        expected = holds(problem.matrix(tuple(dict.fromkeys(picks))))
        assert test(picks) == expected
    # the held answer itself, after the walk, and a choice of one pin, which cannot hold
    assert test(ev.solution.picks) and holds(problem.matrix(ev.solution.picks))
    assert not test(ev.solution.picks[:1])


def test_a_hold_test_pickles_as_a_fresh_one():
    """Sent to a worker (as the tightening's runs are), the test leaves its HiGHS model
    behind and answers as before."""
    ev, _ = _three_squares()
    problem = ev.problem
    test = HoldTest(problem.internal, PlayCache(problem, clearance=0.2).pick_rows)
    assert test(ev.solution.picks)
    copy = pickle.loads(pickle.dumps(test))
    assert copy(ev.solution.picks) and not copy(ev.solution.picks[:1])
