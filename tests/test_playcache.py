"""Play LPs reused by their certificates (sgmo.playcache): every value it gives is the LP's
optimum for the choice asked, whether solved or reused."""

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sgmo.immobility import holds
from sgmo.planner import PlanOptions
from sgmo.playcache import PlayCache
from sgmo.quality import slides
from sgmo.tighten import play_positions

from .conftest import problem_of, square
from .test_tighten import _greedy

CLEARANCE, LIMIT, CORNER = 0.2, 1.0, 0.4


@cache
def _three_squares():
    """The greedy arrangement of 3 squares held at 1 mm, and its play positions."""
    ev = _greedy("3-squares", PlanOptions(max_play=LIMIT))
    return ev, play_positions(ev.problem, keep=LIMIT + CORNER)


def _fresh(problem, picks, queries, rooms):
    """The margins from fresh solves (an endless room keeps margin inf, as in the cache)."""
    slide = slides(problem.internal, problem.rows(picks), queries, clearance=CLEARANCE,
                   gaps=problem.gaps)
    return np.where(np.isposinf(rooms), np.inf, rooms - slide)


def _shared(problem, picks):
    rooms, owners, queries = problem.limits(picks, corner=CORNER, max_play=LIMIT)
    return queries[owners < 0], rooms[owners < 0]


@settings(max_examples=8, deadline=None)
@given(st.lists(st.sets(st.integers(0, 10**6), min_size=1, max_size=6),
                min_size=2, max_size=4))
def test_reused_margins_are_the_fresh_lps_optimum(steps):
    """Along a walk of pin choices (the held answer's pins and some of the play
    positions), each margin from the cache equals a fresh solve's to the LP tolerance;
    the same choice asked again is answered from certificates alone."""
    ev, options = _three_squares()
    problem = ev.problem
    cache = PlayCache(problem, clearance=CLEARANCE)
    for step in steps:
        more = sorted({j % len(options) for j in step})
        picks = tuple(dict.fromkeys((*ev.solution.picks, *(options[j] for j in more))))
        if not holds(problem.matrix(picks)):
            continue
        queries, rooms = _shared(problem, picks)
        got = cache.margins_until(picks, queries, rooms)
        np.testing.assert_allclose(got, _fresh(problem, picks, queries, rooms), atol=1e-6)
        solved = cache.solved
        np.testing.assert_array_equal(cache.margins_until(picks, queries, rooms), got)
        assert cache.solved == solved


def test_a_pin_that_leaves_the_optimum_feasible_reuses_every_value():
    """Adding a pin whose row the old optimum already keeps changes no maximum: with one
    pin's rows far from every worst twist (a pin added where the others hold), the cache
    solves only the limits that pin cuts, and the values match fresh solves."""
    _, problem, _ = problem_of([square(20.0)])
    options = play_positions(problem, keep=LIMIT + CORNER)
    picks = tuple(options[j] for j in (0, 2, 4, 7, 10))
    assert holds(problem.matrix(picks))
    cache = PlayCache(problem, clearance=CLEARANCE)
    queries, rooms = _shared(problem, picks)
    cache.margins_until(picks, queries, rooms)
    first = cache.solved
    assert first == np.isfinite(rooms).sum()
    more = (*picks, options[1])
    got = cache.margins_until(more, queries, rooms)
    np.testing.assert_allclose(got, _fresh(problem, more, queries, rooms), atol=1e-6)
    assert cache.solved - first < first and cache.reused > 0
    # taking the pin away again: the smaller choice's own certificates are still kept
    # (the latest few of each limit), so no limit is solved again
    before = cache.solved
    back = cache.margins_until(picks, queries, rooms)
    np.testing.assert_allclose(back, _fresh(problem, picks, queries, rooms), atol=1e-6)
    assert cache.solved == before


def test_a_floor_ends_the_call_at_a_known_margin_without_an_lp():
    """A certified margin at or below the floor ends the call before any LP: the least
    margin reported is at most the floor, the others not looked at are nan."""
    _, problem, _ = problem_of([square(20.0)])
    options = play_positions(problem, keep=LIMIT + CORNER)
    picks = tuple(options[j] for j in (0, 2, 4, 7, 10))
    cache = PlayCache(problem, clearance=CLEARANCE)
    queries, rooms = _shared(problem, picks)
    full = cache.margins_until(picks, queries, rooms)
    worst = float(np.min(full))
    solved = cache.solved
    got = cache.margins_until(picks, queries, rooms, floor=worst)
    assert cache.solved == solved
    assert np.nanmin(got) <= worst and np.isnan(got).any()


def test_a_twist_that_breaks_the_floor_ends_the_call_for_a_choice_it_does_not_certify():
    """A pin taken away only widens the play polytope, so the twists of the larger
    choice's optima stay in it: where one already breaks the floor, the call ends with
    no LP, though the certificate's dual leans on the pin taken away (the margin it gives
    is a bound, above the optimum), and the fresh margins agree that the floor is
    broken."""
    _, problem, _ = problem_of([square(20.0)])
    options = play_positions(problem, keep=LIMIT + CORNER)
    picks = tuple(options)
    cache = PlayCache(problem, clearance=CLEARANCE)
    queries, rooms = _shared(problem, picks)
    full = cache.margins_until(picks, queries, rooms)
    worst = int(np.argmin(full))
    known = cache.snapshot()[queries[worst].tobytes()][0]
    support = [pick for pick in picks if cache._bits((pick,)) & known.support]
    fewer = next(rest for gone in support
                 if holds(problem.matrix(rest := tuple(p for p in picks if p != gone))))
    floor = float(full[worst]) + 1e-9
    solved = cache.solved
    got = cache.margins_until(fewer, queries, rooms, floor=floor)
    assert cache.solved == solved
    end = int(np.nanargmin(got))
    fresh = _fresh(problem, fewer, queries, rooms)
    assert got[end] <= floor and np.isnan(got).any()
    assert fresh[end] <= got[end] + 1e-9  # a bound: the optimum is at most it


def test_a_trial_leaves_unsolved_the_limits_whose_duals_show_them_above_the_least():
    """A pin added only narrows the play polytope, so each optimum's dual stays feasible
    and bounds the new maximum from above: with ``least``, a limit whose margin that bound
    puts at or above the least one found is not solved, and the least margin (and the
    limit behind it) is the fresh solves' least, for each pin added to a held choice.
    Some pin cuts a limit far above the least, whose solve is saved."""
    _, problem, _ = problem_of([square(20.0)])
    options = play_positions(problem, keep=LIMIT + CORNER)
    picks = tuple(options[j] for j in (0, 2, 4, 7, 10))
    queries, rooms = _shared(problem, picks)
    saved = 0
    for option in options:
        if option in picks:
            continue
        more = (*picks, option)
        fresh = _fresh(problem, more, queries, rooms)
        # the limits likeliest to bind first, as the tightening's trials ask them
        order = np.argsort(fresh, kind="stable")
        solved = []
        for least in (False, True):
            cache = PlayCache(problem, clearance=CLEARANCE)
            cache.margins_until(picks, queries[order], rooms[order])
            before = cache.solved
            got = cache.margins_until(more, queries[order], rooms[order], least=least)
            solved.append(cache.solved - before)
            worst = int(np.nanargmin(got))
            assert got[worst] == pytest.approx(fresh.min(), abs=1e-6)
            assert fresh[order[worst]] == pytest.approx(fresh.min(), abs=1e-6)
        assert solved[1] <= solved[0]
        saved += solved[0] - solved[1]
    assert saved > 0
