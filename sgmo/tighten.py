"""Tightening a held choice of pins until no point of any part moves farther than a limit.

grasp-math.md, "Play": with every pin printed ``clearance`` off its edge, the parts can move
within a polytope of twists, and how far a point moves is an LP over it
(:meth:`sgmo.problem.FingerProblem.excess`). The fewest pins that hold the set (the finger
MILP) leave long lever arms: 2 triangles turn 20 degrees. :func:`tighten` takes such a
choice and adds pins where they cut the worst motion deepest, choosing each by the whole
margin it leaves, then drops every pin the others no longer need (reverse deletion). Pins
are offered only where they cannot slip off their edge within the limit, at the ends and
the middle of each stretch: a pin near a stretch's end has a long lever arm, which is what
stops a part turning, while the finger MILP's own placement centres pins. On small sets an
exact MILP over the same positions then looks for fewer pins (:func:`fewest_within`), and
on sets of up to ten parts pairs of pins are exchanged for one (:func:`exchange`).

Neither proves its count minimal for the limit (the first-order minimum stays the lower
bound). Every answer is checked by the exact LPs on its final rows; the limits are counts.
"""

from __future__ import annotations

import itertools
import math
from functools import partial

import numpy as np

from .effort import SafetyClock
from .geometry import matvec, norm2
from .immobility import HoldTest
from .lanes import run_lanes
from .lp import LinearProgram, SparseRows
from .options import PLACED_PARTS
from .playcache import PlayCache
from .problem import FingerProblem
from .quality import farthest
from .tolerance import MARGIN_TIE

__all__ = ["closest_reach", "deepest_cuts", "exchange", "fewest_within", "out_of_reach",
           "play_positions", "tighten"]

#: Fractions of a stretch's slip-free part at which a pin is offered: its ends (the longest
#: lever arms) and its middle. Finer grids did worse: the look-ahead's deepest cuts then
#: crowd onto one or two stretches (2 triangles at 1 mm: 7 pins; 9 with six positions),
#: and the play MILP's LPs grow with them.
_GRID = (0.0, 0.5, 1.0)

#: Of the pins that cut the worst motion deepest, how many are compared by the margin
#: they leave (each costs one evaluation of every play and slip query).
_LOOK_AHEAD = 8

#: Limits of the parts' contacts and points watched per part at every trial (the lowest at
#: the last full evaluation); the others are evaluated once a pin has been chosen.
_WATCHED = 3

#: While more parts than this move too far, each gets a pin at once (one full evaluation
#: a round instead of one a pin and look-ahead); sets of at most :data:`_BOTH_WAYS` parts
#: are also tightened without batches, and the fewer pins kept.
_BATCH_FROM, _BOTH_WAYS = 3, 6

#: A phase ends after this many steps that raised the least margin by no more than
#: :data:`_RISE` mm.
_STALL, _RISE = 3, 1e-3

#: Rounds of moving pins along their stretches and deleting again, on sets of at most
#: :data:`_RELOCATE_PARTS` parts (each round tries every pin at every other position: on
#: 30 mixed parts, 18 s for a pin or two).
_PASSES, _RELOCATE_PARTS = 2, 10

#: Pairs of pins are exchanged for one (:func:`_exchange`) on sets of at most this many
#: parts: every pair of pins on one part or on two in contact is tried, each with up to
#: :data:`_LOOK_AHEAD` full evaluations (pairs on one part only: 6 squares at 1 mm keep
#: 11 pins, not 10; every pair: an 8-part random set takes 16 s, not 8.5 s). On sets of
#: more than :data:`~sgmo.options.PLACED_PARTS` parts, tightened from one placement, each
#: of :func:`tighten`'s runs is exchanged before the best is kept (10 squares at 1 mm: 16
#: pins, not 17; an 8-part random set 23, not 25, for a fifth more time); on smaller
#: sets, two placements' best only (each run: the same pins on 5 triangles and four
#: random 5-part sets, in 2-3 times the time).
_EXCHANGE_PARTS = 10

#: Rounds of :func:`fewest_within`: each a MILP, then the limits its answer breaks added.
#: Which of its equal optima HiGHS returns decides how many rounds the lazy limits need:
#: on 3 squares at 1 mm, highspy 1.16.0 meets them all in 3 rounds, 1.16.1 in 5.
_MILP_ROUNDS = 6

#: :func:`fewest_within` takes sets with at most this many candidate pins: its LPs grow
#: with them and degenerate (the paper's sets of 2-4 parts have 18-26, three hexagons
#: 39 and a 4-part random set 53: 5 s and 19 s for nothing).
_MILP_OPTIONS = 30

Picks = tuple[tuple[int, float], ...]


def play_positions(problem: FingerProblem, *, keep: float) -> list[tuple[int, float]]:
    """Candidate pins ``(candidate index, u)`` for :func:`tighten`: on each straight
    stretch, the :data:`_GRID` positions of its part whose contact is more than ``keep``
    (mm) from both ends of its edge (a pin there cannot slip off its edge within a play
    of ``keep`` less the corner allowance); each point on a curve; each notch."""
    out: list[tuple[int, float]] = []
    for k, seg in enumerate(problem.segments):
        if seg.s1 == seg.s0:
            out.append((k, 0.0))
            continue
        edge = float(norm2(seg.p1 - seg.p0)) / (seg.s1 - seg.s0)
        lo, hi = max(seg.s0, 1.0001 * keep / edge), min(seg.s1, 1.0 - 1.0001 * keep / edge)
        if lo <= hi:
            out += [(k, (lo + f * (hi - lo) - seg.s0) / (seg.s1 - seg.s0)) for f in _GRID]
    return out + [(len(problem.segments) + j, 0.0) for j in range(len(problem.notches))]


def out_of_reach(problem: FingerProblem, picks: Picks, *, clearance: float, corner: float,
                 max_play: float) -> bool:
    """Whether a limit shared by every choice (a part's point, a contact between parts, of
    :meth:`FingerProblem.limits`) is broken even with a pin at every
    :func:`play_positions` besides ``picks``. Removing pins only widens the play polytope,
    so then no choice among them keeps it and :func:`tighten` is bound to fail: the inner
    triangles of a dense cluster (10 and 20 triangles) are out of every pin's reach.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    every = tuple(dict.fromkeys((*picks, *play_positions(problem, keep=max_play + corner))))
    rooms, owners, queries = problem.limits(every, corner=corner, max_play=max_play)
    shared = owners < 0
    margins = PlayCache(problem, clearance=clearance).margins_until(
        every, queries[shared], rooms[shared], floor=0.0)
    return bool((margins <= 0).any())


def closest_reach(problem: FingerProblem, picks: Picks, *, clearance: float, corner: float,
                  max_play: float, clock: SafetyClock | None = None) -> float | None:
    """A play limit (mm) between ``max_play``, which :func:`out_of_reach` finds out of
    reach, and the play that ``picks`` leave, that it does not: the closest of
    :data:`_REACH_STEPS` bisections of that span (the span is not known to be monotone:
    a larger limit offers fewer pin positions), or ``None`` where none is. Tightening
    toward it makes the tightest gripper in reach; toward ``max_play`` itself the
    tightening stalls on the part no pin brings within it. The bisection stops where the
    safety ``clock`` has run out.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    lo = max_play
    hi = float(problem.point_play(picks, clearance=clearance).max(initial=0.0))
    if not math.isfinite(hi) or hi <= lo:
        return None
    found = None
    for _ in range(_REACH_STEPS):
        if clock is not None and clock.expired():
            break
        mid = 0.5 * (lo + hi)
        if out_of_reach(problem, picks, clearance=clearance, corner=corner, max_play=mid):
            lo = mid
        else:
            hi = found = mid
    return found


#: Bisections in :func:`closest_reach`: the limit it finds is within 1/16 of the span of
#: the closest in reach.
_REACH_STEPS = 4


def tighten(problem: FingerProblem, picks: Picks, *, clearance: float, corner: float,
            max_play: float, most: int, jobs: int = 1, clock: SafetyClock | None = None
            ) -> tuple[Picks, float, int]:
    """Add pins to the immobilising ``picks`` until every margin of
    :meth:`FingerProblem.excess` is above 0 (every contact keeps more than ``corner`` mm
    from its edge's end and no point moves more than ``max_play`` mm within the play of
    ``clearance``), at most ``most`` of them; then drop every pin that the others do
    without. Returns the picks, their least margin (mm) and how many pins were added
    (net, at least 0).

    A pin cuts the twist ``t`` behind a margin (:func:`sgmo.quality.farthest`) when its
    row ``r`` has ``r . t < -clearance``. While more than :data:`_BATCH_FROM` parts move
    too far, each of them gets the pin among :func:`play_positions` that cuts its own
    worst twist deepest, all at once. Sets of up to :data:`_BOTH_WAYS` parts are also
    tightened without batches, and sets of up to :data:`_RELOCATE_PARTS` also from
    ``picks`` moved first to the play positions that leave the largest least margin
    (2 squares: 6 pins, its first-order minimum); the fewest pins win. Then pins are
    added one at a time: of the :data:`_LOOK_AHEAD` deepest cuts of the worst twist, the
    one leaving the largest least margin; of margins that tie, the later, shallower cut
    (on the 16 built-in sets at 1 mm: 206 pins in all, against 216 where the deepest
    wins), and where no start then meets the limit, each runs again with the deepest
    winning (3 squares' greedy). Either phase ends once :data:`_STALL` steps in a row
    have not raised the least margin (parts inside a dense cluster can be out of the
    pins' reach). Deletion then drops, in one pass, every pin the others do without
    (:func:`_deletion`); on up to :data:`_RELOCATE_PARTS` parts pins are moved along their
    stretches and deleted again; on sets of more than :data:`~sgmo.options.PLACED_PARTS`
    and at most :data:`_EXCHANGE_PARTS` parts each run then exchanges two pins for one
    (:func:`_exchange`). The set stays immobilised throughout, with a margin of
    :data:`sgmo.tolerance.HOLD_MARGIN` (:func:`sgmo.immobility.holds`).

    The runs from the starts are independent (:func:`_runs`): with ``jobs`` > 1 they go
    to that many forked processes, and any ``jobs`` gives the same answer. Once the
    safety ``clock`` has run out, each phase stops where it is (the picks stay
    immobilising) and the caller's clock says so.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    gauge, options = _gauged(problem, clearance=clearance, corner=corner, max_play=max_play,
                             clock=clock)
    picks = tuple(picks)
    budget = len(picks) + most
    first, _ = gauge(picks, full=True)
    if first == -math.inf:
        return picks, -math.inf, 0  # a grip on round-off (:func:`sgmo.immobility.holds`)
    batched = _batches(gauge, picks, options, budget, _BATCH_FROM)
    # small sets are tightened both ways, the better kept: batches over-add on some
    # (5 squares: 16 pins one at a time, 11 in batches) and under-serve others (5
    # triangles: 12 one at a time, 15 in batches); where no batch was added, both are one
    starts = [batched]
    if problem.n_bodies <= _BOTH_WAYS and batched != picks:
        starts.append(picks)
    if problem.n_bodies <= _RELOCATE_PARTS:
        # after batches the gauge watches the batched picks: back to these first
        margin = first if batched == picks else gauge(picks, full=True)[0]
        moved, _ = _relocation(gauge, picks, margin, options)
        if moved not in starts:
            starts.append(moved)
    runs = partial(_runs, gauge, starts, options, budget=budget, jobs=jobs,
                   swap=_exchanged_each(problem))
    tried = runs(later=True)
    if all(margin <= 0 for _, margin in tried):
        # ties the other way: where the later, shallower cuts lead nowhere (3 squares'
        # greedy), the deepest may
        tried += runs(later=False)
    best, margin = min(tried, key=lambda t: (t[1] <= 0, len(t[0]), -t[1]))
    return best, margin, max(0, len(best) - len(picks))


def exchange(problem: FingerProblem, picks: Picks, *, clearance: float, corner: float,
             max_play: float) -> Picks:
    """``picks``, which keep every limit of :meth:`FingerProblem.excess`, with two pins
    exchanged for one at :func:`play_positions` while some pair can go, and every pin
    the others do without dropped after each (:func:`_exchange`): a set-cover move that
    deletion, one pin at a time, cannot make. On sets of at most :data:`_EXCHANGE_PARTS`
    parts (the pairs on one part or on two in contact are tried); ``picks`` themselves on
    larger ones, and on those of more than :data:`~sgmo.options.PLACED_PARTS`, whose
    every run :func:`tighten` exchanged already. A fresh play cache: the answer depends
    on ``picks`` alone.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    if problem.n_bodies > _EXCHANGE_PARTS or _exchanged_each(problem):
        return picks
    gauge, options = _gauged(problem, clearance=clearance, corner=corner, max_play=max_play)
    margin, _ = gauge(picks, full=True)
    return _exchange(gauge, picks, margin, options)[0] if margin > 0 else picks


def _gauged(problem: FingerProblem, *, clearance: float, corner: float, max_play: float,
            clock: SafetyClock | None = None) -> tuple[_Gauge, list[tuple[int, float]]]:
    """A gauge of the limits and the pin positions offered (:func:`play_positions`),
    whose pins on stretches it need not watch for slipping."""
    options = play_positions(problem, keep=max_play + corner)
    free = frozenset(o for o in options if not problem.is_notch(o[0]))
    return _Gauge(problem, clearance=clearance, corner=corner, max_play=max_play,
                  free=free, clock=clock), options


def _exchanged_each(problem: FingerProblem) -> bool:
    """Whether each of :func:`tighten`'s runs ends with :func:`_exchange`
    (:data:`_EXCHANGE_PARTS`)."""
    return PLACED_PARTS < problem.n_bodies <= _EXCHANGE_PARTS


def _runs(gauge: _Gauge, starts: list[Picks], options: list[tuple[int, float]], *,
          budget: int, later: bool, jobs: int, swap: bool) -> list[tuple[Picks, float]]:
    """:func:`_tightened` from each start, in start order; in ``jobs`` forked processes
    where ``jobs`` > 1 (:func:`sgmo.lanes.run_lanes`). Each run first evaluates its start
    in full, which sets every bit of the gauge's state (what it watches, the last margins):
    no run depends on another, so the answers are the same for any ``jobs``."""
    job = partial(_tightened, gauge, known=gauge.cache.snapshot(), options=options,
                  budget=budget, later=later, swap=swap)
    return run_lanes(job, starts, jobs=jobs if len(starts) > 1 else 1)


def _tightened(gauge: _Gauge, picks: Picks, known: dict, options: list[tuple[int, float]],
               *, budget: int, later: bool, swap: bool) -> tuple[Picks, float]:
    """One run of :func:`tighten` from ``picks`` (after its batches, or none): pins one at
    a time up to ``budget`` pins, then deletion and relocation, and with ``swap`` the
    two-for-one exchange (:func:`_exchange`). Every run starts from the
    play certificates ``known`` before the runs (:meth:`PlayCache.snapshot`), wherever
    and after whichever runs it goes."""
    gauge.restart(known)
    margin, query = gauge(picks, full=True)
    stalled, best = 0, margin
    while (margin <= 0 and query is not None and len(picks) < budget and stalled < _STALL
           and not gauge.stopped()):
        step = _addition(gauge, picks, query, options, later=later)
        if step is None:
            break
        picks, margin, query = step
        stalled, best = (0, margin) if margin > best + _RISE else (stalled + 1, best)
    if margin > 0:
        picks, margin = _deletion(gauge, picks, margin)
        for _ in range(_PASSES if gauge.problem.n_bodies <= _RELOCATE_PARTS else 0):
            moved, margin = _relocation(gauge, picks, margin, options)
            if moved == picks or gauge.stopped():
                break
            picks, margin = _deletion(gauge, moved, margin)
    if swap and margin > 0:
        picks, margin = _exchange(gauge, picks, margin, options)
    return picks, margin


def _batches(gauge: _Gauge, picks: Picks, options: list[tuple[int, float]], budget: int,
             batch_from: float) -> Picks:
    """:func:`tighten`'s first phase: a pin for every part that moves too far, at once."""
    best, stalled = -math.inf, 0
    while stalled < _STALL and not gauge.stopped():
        margins, queries = gauge.last
        worst = gauge.worst_per_body(margins)
        if len(worst) <= batch_from:
            break
        added = []
        for q in worst:
            found = deepest_cuts(gauge.problem, picks, queries[q], options,
                                 clearance=gauge.clearance, count=1)
            if found and options[found[0]] not in added:
                added.append(options[found[0]])
        if not added or len(picks) + len(added) > budget:
            break
        picks = (*picks, *added)
        margin, _ = gauge(picks, full=True)
        stalled, best = (0, margin) if margin > best + _RISE else (stalled + 1, best)
    return picks


class _Gauge:
    """The least margin of a choice of pins and the query behind it.

    A full evaluation computes every limit and watches the :data:`_WATCHED` per part
    lowest of those shared by every choice (the parts' contacts and points). A trial is
    judged on the watched ones only (of the parts in ``bodies``, where given) and on the
    pins' own limits, except those of ``free`` pins (at :func:`play_positions`, which
    cannot slip while every point limit is kept): 30 mixed parts have 700 limits, of
    which a few dozen bind at a time. Only a full evaluation decides. The limits' LP
    values come from its :class:`~sgmo.playcache.PlayCache`, exact either way.
    """

    def __init__(self, problem: FingerProblem, *, clearance: float, corner: float,
                 max_play: float, free: frozenset[tuple[int, float]] = frozenset(),
                 clock: SafetyClock | None = None):
        self.problem, self.clearance, self.clock = problem, clearance, clock
        self.corner, self.max_play, self.free = corner, max_play, free
        self.watched: np.ndarray | None = None  # over the limits shared by every choice
        self.on: np.ndarray | None = None  # (shared limits, N): the parts each one moves
        self.last: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros((0, 0)))
        self.cache = PlayCache(problem, clearance=clearance)
        self.hold = HoldTest(problem.internal, self.cache.pick_rows)
        self.held: frozenset[tuple[int, float]] | None = None  # the last full call's, held

    def stopped(self) -> bool:
        """Whether the safety clock (if any) has run out: every phase then stops."""
        return self.clock is not None and self.clock.expired()

    def __call__(self, picks: Picks, *, full: bool = False, bodies: set[int] | None = None,
                 floor: float = -math.inf) -> tuple[float, np.ndarray | None]:
        """The least margin and its query; ``(-inf, None)`` when ``picks`` do not
        immobilise the set. With a ``floor``, the limits likeliest to bind come first (the
        pins' own, then the lowest at the last full evaluation) and the first margin at or
        below it ends the call (:meth:`PlayCache.margins_until`): the answer is exact
        above ``floor`` and at most ``floor`` otherwise, and a full call so ended watches
        nothing new."""
        p = self.problem
        chosen = frozenset(picks)
        # pins added to a choice that holds cannot free it (more rows: still no twist
        # that every row allows); only drops and moves need the exact test again
        if not (self.held is not None and self.held <= chosen) and not self.hold(picks):
            return -math.inf, None
        if full:
            self.held = chosen
        rooms, owners, queries = p.limits(picks, corner=self.corner, max_play=self.max_play)
        shared = owners < 0
        take = np.ones(len(rooms), dtype=bool)
        if not full and self.watched is not None:
            keep = self.watched.copy()
            if bodies is not None:
                keep &= self.on[:, sorted(bodies)].any(axis=1)
            take[np.flatnonzero(shared)] = keep
            take[~shared] = [picks[i] not in self.free for i in owners[~shared]]
        order = np.flatnonzero(take)
        if not len(order):
            return math.inf, None
        if floor > -math.inf:
            order = order[np.argsort(self._priority(owners)[order], kind="stable")]
        # a full call watches every margin; a trial wants only the least
        got = self.cache.margins_until(picks, queries[order], rooms[order], floor=floor,
                                       least=not full)
        if full and not np.isnan(got).any():
            margins = np.empty(len(rooms))
            margins[order] = got
            self._watch(margins[shared], queries[shared])
        worst = int(np.argmin(np.where(np.isnan(got), np.inf, got)))
        return float(got[worst]), queries[order[worst]]

    def restart(self, known: dict) -> None:
        """Start a run afresh from the play certificates ``known``
        (:meth:`PlayCache.snapshot`): no choice known to hold, an LP with no basis. The
        run's first call, a full one, sets the rest."""
        self.cache.restore(known)
        self.hold.reset()
        self.held = None

    def _priority(self, owners: np.ndarray) -> np.ndarray:
        """Sort keys of the limits of a call: the pins' own first, then the shared ones by
        their margins at the last full evaluation."""
        out = np.full(len(owners), -math.inf)
        shared = np.flatnonzero(owners < 0)
        last = self.last[0]
        out[shared] = last if len(last) == len(shared) else 0.0
        return out

    def _watch(self, margins: np.ndarray, queries: np.ndarray) -> None:
        self.last = (margins, queries)
        self.watched = np.zeros(len(margins), dtype=bool)
        self.watched[np.argsort(margins, kind="stable")[:_WATCHED * self.problem.n_bodies]] = True
        if self.on is None:
            n = self.problem.n_bodies
            self.on = np.abs(queries.reshape(len(queries), n, 3)).sum(axis=2) > 0

    def bodies(self, pick: tuple[int, float]) -> set[int]:
        """The parts a pick touches."""
        return {int(b) for b in self.problem.end_bodies[pick[0]]}

    def worst_per_body(self, margins: np.ndarray) -> list[int]:
        """Indices (into the shared limits of the last full evaluation) of each part's
        lowest point limit, for the parts where it is not kept."""
        n, d = self.problem.extremes.shape[:2]
        if not d or not math.isfinite(self.max_play) or len(margins) < 2 * d * n:
            return []
        point = margins[len(margins) - 2 * d * n:].reshape(n, 2 * d)
        first = len(margins) - 2 * d * n
        return [first + b * 2 * d + int(np.argmin(point[b])) for b in range(n)
                if point[b].min() <= 0]


def deepest_cuts(problem: FingerProblem, picks: Picks, query: np.ndarray,
                 options: list[tuple[int, float]], *, clearance: float, count: int
                 ) -> list[int]:
    """Indices of the ``count`` ``options`` (pins not among ``picks``) that cut deepest the
    twist ``t`` of the play polytope behind ``query`` (:func:`sgmo.quality.farthest`):
    with a pin, ``row . t >= -clearance`` must hold, so a pin whose row has ``row . t``
    below ``-clearance`` forbids that twist. A notch pin cuts with either of its two
    rows. Empty where the play is unbounded or no option cuts."""
    t = farthest(problem.internal, problem.rows(picks), query, clearance=clearance,
                 gaps=problem.gaps)
    if t is None:
        return []
    depth = np.array([np.inf if option in picks else float(matvec(problem.rows((option,)), t).min())
                      for option in options])
    return [int(j) for j in np.argsort(depth, kind="stable")[:count]
            if depth[j] < -clearance]


def _addition(gauge: _Gauge, picks: Picks, query: np.ndarray,
              options: list[tuple[int, float]], *, later: bool
              ) -> tuple[Picks, float, np.ndarray] | None:
    """One pin of :func:`tighten`'s second phase, or ``None`` when no option cuts the
    worst motion. Of margins that tie (:data:`~sgmo.tolerance.MARGIN_TIE`), the ``later``
    (shallower) cut wins, or the earlier."""
    best = None
    for j in deepest_cuts(gauge.problem, picks, query, options, clearance=gauge.clearance,
                          count=_LOOK_AHEAD):
        trial = (*picks, options[j])
        # a trial below the best so far cannot win: its first such limit ends it
        floor = -math.inf if best is None else best[1] + (-MARGIN_TIE if later else MARGIN_TIE)
        margin, worst = gauge(trial, floor=floor)
        if worst is not None and margin > floor:
            best = (trial, margin)
    if best is None:
        return None
    margin, worst = gauge(best[0], full=True)
    return best[0], margin, worst


def _relocation(gauge: _Gauge, picks: Picks, margin: float,
                options: list[tuple[int, float]]) -> tuple[Picks, float]:
    """Each pin in turn moved to the position on its stretch (among ``options``) that
    leaves the largest least margin, where that beats the current one by :data:`_RISE`:
    slack for :func:`_deletion` to use."""
    for i, (k, u) in enumerate(picks):
        if gauge.stopped():
            break
        best = None
        for option in options:
            if option[0] != k or option == (k, u) or option in picks:
                continue
            trial = (*picks[:i], option, *picks[i + 1:])
            floor = margin + _RISE if best is None else best[0] + MARGIN_TIE
            watched, _ = gauge(trial, floor=floor)
            if watched > floor:
                best = (watched, trial)
        if best is not None:
            full, _ = gauge(best[1], full=True, floor=margin + _RISE)
            if full > margin + _RISE:
                picks, margin = best[1], full
    return picks, margin


def _exchange(gauge: _Gauge, picks: Picks, margin: float,
              options: list[tuple[int, float]]) -> tuple[Picks, float]:
    """Two pins for one while some pair can go (:func:`_swap`), deleting again after
    each: a set-cover move that deletion, which drops one pin at a time, cannot make
    (the default 6 triangles at 1 mm: 10 pins where tightening ends at 11)."""
    near: dict[int, set[int]] = {}  # each part and those it touches
    for c in gauge.problem.contacts:
        near.setdefault(c.a, {c.a}).add(c.b)
        near.setdefault(c.b, {c.b}).add(c.a)
    while not gauge.stopped() and (swapped := _swap(gauge, picks, options, near)) is not None:
        picks, margin = _deletion(gauge, *swapped)
    return picks, margin


def _swap(gauge: _Gauge, picks: Picks, options: list[tuple[int, float]],
          near: dict[int, set[int]]) -> tuple[Picks, float] | None:
    """The first pair of ``picks`` on one part or on two in contact (in index order)
    whose place one option takes with every margin kept, and the new picks' least
    margin; ``None`` where none does. For each pair whose removal still holds the set,
    the options tried are those that cut deepest the motion behind the first limit it
    breaks among those watched (:func:`deepest_cuts`); only a full evaluation accepts
    one. ``near``: each part and the parts it touches."""
    bodies = [gauge.bodies(pick) for pick in picks]
    reach = [set().union(*(near.get(b, {b}) for b in bs)) for bs in bodies]
    for i, j in itertools.combinations(range(len(picks)), 2):
        if not reach[i] & bodies[j]:
            continue  # one pin seldom stands in for two on parts that do not touch
        rest = tuple(p for k, p in enumerate(picks) if k not in (i, j))
        _, query = gauge(rest, floor=0.0)
        if query is None:
            continue  # the rest no longer holds the set
        for c in deepest_cuts(gauge.problem, rest, query, options,
                              clearance=gauge.clearance, count=_LOOK_AHEAD):
            trial = (*rest, options[c])
            margin, _ = gauge(trial, full=True, floor=0.0)
            if margin > 0:
                return trial, margin
    return None


def _deletion(gauge: _Gauge, picks: Picks, margin: float) -> tuple[Picks, float]:
    """:func:`tighten`'s last phase: drop pins while the rest keep every margin > 0.

    One pass, the pins whose removal leaves the largest margin first: removing a pin
    only widens the play polytope, so a pin the others could not do without stays
    needed after more are gone, and none need be tried twice.
    """
    # ordered by the limits of the parts each pin touches: a necessary test, so one
    # that fails there fails in full, and so do all after it
    order = sorted(((gauge(picks[:i] + picks[i + 1:], bodies=gauge.bodies(pick), floor=0.0)[0],
                     i)
                    for i, pick in enumerate(picks)),
                   key=lambda x: (-_level(x[0]), x[1]))
    gone: set[int] = set()
    for watched, i in order:
        if watched <= 0 or len(gone) + 1 >= len(picks) or gauge.stopped():
            break
        trial = tuple(p for j, p in enumerate(picks) if j != i and j not in gone)
        full, _ = gauge(trial, full=True, floor=0.0)
        if full > 0:
            gone.add(i)
            margin = full
    return tuple(p for j, p in enumerate(picks) if j not in gone), margin


def _level(margin: float) -> float:
    """A margin on the grid of :data:`~sgmo.tolerance.MARGIN_TIE`: margins that tie sort
    alike (infinite ones stay as they are)."""
    return float(round(margin / MARGIN_TIE)) if math.isfinite(margin) else margin


def fewest_within(problem: FingerProblem, picks: Picks, *, clearance: float, corner: float,
                  max_play: float, nodes: int) -> Picks | None:
    """Fewer pins than ``picks`` that keep every limit of :meth:`FingerProblem.excess`,
    chosen exactly among :func:`play_positions` by the play MILP (grasp-math.md, "Play",
    by LP duality), or ``None`` where it finds none within its limits.

    The largest ``q . t`` over the play polytope ``{t : A t >= -g}`` is at most ``b``
    exactly when some ``lam >= 0`` has ``A^T lam = -q`` and ``g . lam <= b`` (LP
    duality). With a binary ``z`` per candidate pin and ``lam_j <= (b / clearance) z_j`` on its
    rows (the budget row bounds it so anyway), "every limit is kept" is linear: one such
    certificate per limit; sets with more than :data:`_MILP_OPTIONS` candidates, and pins
    with no clearance, are left as they are. Limits are added lazily
    (:data:`_MILP_ROUNDS` rounds): those that bind at ``picks`` first, then, each round,
    every part's worst broken one. The pins on stretches cannot slip once no point moves
    farther than ``max_play`` (:func:`play_positions`); a notch pin whose own contact
    slips is forbidden. Each answer is checked by the exact LPs; each MILP is bounded by
    ``nodes``.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    options = play_positions(problem, keep=max_play + corner)
    if not options or len(options) > _MILP_OPTIONS or clearance <= 0:
        # no pin fits where it cannot slip, or too many for the MILP; or pins printed
        # with no clearance, whose certificates no budget bounds (the tightening's pins
        # then close only the fit's gaps)
        return None
    gauge = _Gauge(problem, clearance=clearance, corner=corner, max_play=max_play)
    rows = [problem.rows((option,)) for option in options]
    gauge(picks, full=True)
    # with no pins, the limits shared by every choice, in the order the gauge keeps them
    rooms, owners, queries = problem.limits((), corner=corner, max_play=max_play)
    active = set(np.flatnonzero(gauge.watched).tolist())
    forbidden: set[int] = set()
    for _ in range(_MILP_ROUNDS):
        cap = len(picks) - 1
        chosen = _play_milp(problem, rows, queries[sorted(active)], rooms[sorted(active)],
                            clearance=clearance, at_most=cap, forbidden=forbidden,
                            nodes=nodes)
        if chosen is None:
            break
        trial = tuple(options[j] for j in chosen)
        margin, _ = gauge(trial, full=True, floor=0.0)
        if margin > 0:
            return trial  # the fewest for the limits so far, and it keeps them all
        broken = _broken(gauge, trial, owners)
        if not broken[0] - active and not broken[1]:
            break
        active |= broken[0]
        forbidden |= {options.index(trial[i]) for i in broken[1]
                      if problem.is_notch(trial[i][0])}
    return None


def _broken(gauge: _Gauge, picks: Picks, owners: np.ndarray) -> tuple[set[int], set[int]]:
    """The limits shared by every choice that ``picks`` break (each part's worst point
    limit, every contact's), and the picks whose own contact slips."""
    p = gauge.problem
    margins, own, _ = p.excess(picks, clearance=gauge.clearance, corner=gauge.corner,
                               max_play=gauge.max_play)
    shared = margins[own < 0]
    worst = set(gauge.worst_per_body(shared))
    contacts = set(np.flatnonzero((shared <= 0) & (owners == -1)).tolist())
    slipping = {int(i) for i in own[(margins <= 0) & (own >= 0)]}
    return worst | contacts, slipping


def _play_milp(problem: FingerProblem, rows: list[np.ndarray], queries: np.ndarray,
               bounds: np.ndarray, *, clearance: float, at_most: int, forbidden: set[int],
               nodes: int) -> list[int] | None:
    """The fewest candidates (indices into ``rows``, at most ``at_most``) with a
    certificate for every query (:func:`fewest_within`), or ``None``."""
    c, m = len(rows), len(problem.internal)
    owner = np.concatenate([np.full(len(r), j) for j, r in enumerate(rows)])
    stacked = np.vstack([problem.internal, *rows])  # (m + W, 3N)
    width, dof = len(stacked), stacked.shape[1]
    cost_of = np.concatenate([problem.gaps, np.full(len(owner), clearance)])
    n = c + len(queries) * width
    eq = SparseRows.of(stacked.T)
    k = np.arange(len(owner))
    blocks, lo, hi = [], [], []
    for t, (q, b) in enumerate(zip(queries, bounds, strict=True)):
        off = c + t * width
        blocks.append(SparseRows((dof, n), eq.rows, eq.cols + off, eq.values))
        budget = SparseRows((1, n), np.zeros(width, dtype=int), off + np.arange(width), cost_of)
        weights = np.concatenate([np.ones(len(owner)), np.full(len(owner), -b / clearance)])
        link = SparseRows((len(owner), n), np.concatenate([k, k]),
                          np.concatenate([off + m + k, owner]), weights)
        blocks += [budget, link]
        lo += [-q, [-np.inf], np.full(len(owner), -np.inf)]
        hi += [-q, [b], np.zeros(len(owner))]
    count = SparseRows((1, n), np.zeros(c, dtype=int), np.arange(c), np.ones(c))
    col_hi = np.full(n, np.inf)
    col_hi[:c] = 1.0
    col_hi[sorted(forbidden)] = 0.0
    integer = np.zeros(n, dtype=bool)
    integer[:c] = True
    lp = LinearProgram(SparseRows.stacked([*blocks, count]), np.concatenate([*lo, [-np.inf]]),
                       np.concatenate([*hi, [at_most]]), np.zeros(n), col_hi,
                       integer=integer)
    cost = np.zeros(n)
    cost[:c] = 1.0
    res = lp.minimize(cost, nodes=nodes)
    if res.x is None:
        return None
    return [int(j) for j in np.flatnonzero(res.x[:c] > 0.5)]
