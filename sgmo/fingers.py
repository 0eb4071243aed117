"""The fewest fingers that immobilise the whole set, and each finger's allowed region.

grasp-math.md, "Fingers along an edge": a finger anywhere on a candidate stretch is a
non-negative pair of weights on the stretch's two end rows, so choosing stretches is a
MILP (binaries per stretch, solved by HiGHS through :class:`sgmo.lp.LinearProgram`) and
the finger sits at ``u = mu2 / (mu1 + mu2)``. Every answer is re-checked by the exact
whole-set test (:func:`sgmo.immobility.check_immobility`); a choice that fails it is cut
off, with a cut for the free motion it left, and the MILP solved again. Allowed regions are
the two linear-fractional LPs of the same section.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix, vstack

from .candidates import Notch, Segment
from .contacts import Contact
from .errors import InfeasibleError, SearchLimitError
from .immobility import check_immobility, distinct_rows, matrix_rank
from .lp import INFEASIBLE, OPTIMAL, LinearProgram, LPResult
from .quality import slides
from .tolerance import FINGER_BIG_M, LP_TOL, REGION_WEIGHT
from .wrenches import contact_rows, finger_rows

__all__ = [
    "FingerProblem",
    "FingerSolution",
    "allowed_interval",
    "centre_fingers",
    "counting_bound",
    "minimum_fingers",
]

#: A MILP answer that fails the exact test is cut off and re-solved at most this often.
_MAX_CUTS = 25

#: With ``at_most`` (a search asking to beat its best), give up after this many choices
#: that let a contact slip: each costs a MILP solve, a centring and the slip LPs, and a
#: search does better to score the next arrangement.
_MAX_SLIP_CUTS = 4

#: Each MILP solve gets at least this long, even past the caller's deadline.
_MIN_SOLVE_S = 0.05


@dataclass(frozen=True, eq=False)
class FingerProblem:
    """The rows of one arrangement and its candidate fingers.

    Candidate ``k`` is stretch ``segments[k]`` for ``k < K`` (a finger at ``u`` on it has
    the row ``(1 - u) ends[k, 0] + u ends[k, 1]``) and notch ``notches[k - K]`` after them
    (a pin with both rows ``ends[k, 0]`` and ``ends[k, 1]``, each with its own weight).

    Attributes
    ----------
    internal : (m, 3N) float
        Inter-object contact rows.
    segments : list of Segment
        Where pins fit along an edge (``K`` of them).
    notches : list of Notch
        Where one pin touches two edges.
    ends : (K + J, 2, 3N) float
        The two rows of each candidate.
    end_bodies : (K + J, 2) int
        The body each of those rows acts on.
    components : list of list of int
        Bodies of each connected part of the contact graph.
    centroids : (N, 2) float, mm
        The bodies' reference points.
    length : float, mm
        The torque scale of the rows.
    contacts : list of Contact
        The inter-object contacts that ``internal`` writes as rows.
    """

    internal: np.ndarray
    segments: list[Segment]
    notches: list[Notch]
    ends: np.ndarray
    end_bodies: np.ndarray
    components: list[list[int]]
    centroids: np.ndarray
    length: float
    contacts: list[Contact]

    @classmethod
    def build(cls, contacts: list[Contact], segments: list[Segment], notches: list[Notch],
              centroids: np.ndarray, length: float, components: list[list[int]]
              ) -> FingerProblem:
        """Rows of the contacts and of every candidate; ``centroids`` ``(N, 2)`` mm,
        ``length`` the torque scale."""
        n_cols = 3 * len(centroids)
        internal = contact_rows(contacts, centroids, length)
        if segments:
            bodies = np.repeat([s.body for s in segments], 2)
            points = np.vstack([np.array([s.p0, s.p1]) for s in segments])
            normals = np.repeat(np.array([s.normal for s in segments]), 2, axis=0)
            ends = finger_rows(bodies, points, normals, centroids, length)
            ends = ends.reshape(len(segments), 2, n_cols)
            end_bodies = bodies.reshape(-1, 2)
        else:
            ends, end_bodies = np.zeros((0, 2, n_cols)), np.zeros((0, 2), dtype=int)
        if notches:
            pairs = np.array([n.ends for n in notches])  # (J, 2, [stretch, end])
            ends = np.concatenate([ends, ends[pairs[..., 0], pairs[..., 1]]])
            end_bodies = np.concatenate([end_bodies, end_bodies[pairs[..., 0], pairs[..., 1]]])
        return cls(internal, segments, notches, ends, end_bodies, components,
                   np.asarray(centroids, dtype=float), length, contacts)

    @property
    def n_bodies(self) -> int:
        return self.internal.shape[1] // 3

    def is_notch(self, k: int) -> bool:
        return k >= len(self.segments)

    def rows(self, picks: tuple[tuple[int, float], ...]) -> np.ndarray:
        """Rows of fingers ``(candidate index, u)``: one per finger on a stretch (W is
        linear along it), two per notch pin (``u`` unused)."""
        out = [self.ends[k] if self.is_notch(k) else
               ((1.0 - u) * self.ends[k, 0] + u * self.ends[k, 1])[None] for k, u in picks]
        return np.vstack(out) if out else np.zeros((0, self.internal.shape[1]))

    def matrix(self, picks: tuple[tuple[int, float], ...]) -> np.ndarray:
        """The whole-set matrix: inter-object rows, then finger rows."""
        return np.vstack([self.internal, self.rows(picks)])

    def touches(self, picks: tuple[tuple[int, float], ...]
                ) -> list[tuple[int, Segment, float]]:
        """``(pick index, stretch, u)`` of every contact of the picks: a notch pin's two
        are the ends of two stretches."""
        out = []
        for i, (k, u) in enumerate(picks):
            if self.is_notch(k):
                out += [(i, self.segments[j], float(end))
                        for j, end in self.notches[k - len(self.segments)].ends]
            else:
                out.append((i, self.segments[k], u))
        return out

    def slip_margins(self, picks: tuple[tuple[int, float], ...], *, clearance: float
                     ) -> tuple[np.ndarray, np.ndarray]:
        """How far every contact keeps its place when the parts shift within the play that
        ``clearance`` leaves (grasp-math.md, "Play"), mm: for each pin contact, its
        distance to the nearer end of its edge minus the largest slide of the part toward
        that end; for each inter-object contact, its :attr:`Contact.room` either way minus
        the largest slide of ``a`` along ``b`` that way (:func:`sgmo.quality.slides`).
        Also the index of each margin's pick, ``-1`` for an inter-object contact.

        A contact at or below 0 can slip off a corner, or two parts off each other, a
        change of contact that the first-order test cannot see; a notch pin, tangent to
        two edges near their common corner, and two parts touching along a short overlap,
        are the cases that need it.
        """
        # pins: the part's point at the contact moving away from ``toward`` brings the end in
        bodies, points, directions, rooms, owners = [], [], [], [], []
        for i, seg, u in self.touches(picks):
            toward, gap = seg.to_end(u)
            bodies.append(seg.body)
            points.append(seg.at(u)[1])
            directions.append(-toward)
            rooms.append(gap)
            owners.append(i)
        # parts: a's point relative to b's, along b's edge, forward and back
        sliding = [c for c in self.contacts if np.isfinite(c.room).all()]
        for c in sliding:
            rooms += list(c.room)
            owners += [-1, -1]
        if not rooms:
            return np.zeros(0), np.zeros(0, dtype=int)
        queries = [self._velocities(bodies, points, directions)]
        if sliding:
            mid = [c.points.mean(axis=0) for c in sliding]
            along = [c.tangent for c in sliding]
            forward = (self._velocities([c.a for c in sliding], mid, along)
                       - self._velocities([c.b for c in sliding], mid, along))
            queries.append(np.stack([forward, -forward], axis=1).reshape(-1, forward.shape[1]))
        slide = slides(self.internal, self.rows(picks), np.vstack(queries), clearance=clearance)
        return np.array(rooms) - slide, np.array(owners)

    def _velocities(self, bodies: list[int], points: list, directions: list) -> np.ndarray:
        """Rows whose product with a twist is the velocity of each body's material point
        at ``points`` along the unit ``directions``: the finger rows of those points."""
        if not bodies:
            return np.zeros((0, self.internal.shape[1]))
        return finger_rows(np.asarray(bodies), np.asarray(points), np.asarray(directions),
                           self.centroids, self.length)

    def finger_floor(self, rows: int) -> int:
        """The fewest fingers that can give ``rows`` rows: a notch pin gives two."""
        return max(-(-rows // 2), rows - len(self.notches))


@dataclass(frozen=True)
class FingerSolution:
    """Chosen fingers as ``(candidate index, u)``, whether the count is a proven minimum, and
    the best lower bound on the count for this arrangement and these candidates; with a
    clearance, also the picks' least slip margin (mm, :meth:`FingerProblem.slip_margins`).
    ``bound_is_optimum``: the bound is the first-order optimum itself, which no longer
    solve can raise (the answer has more fingers only because fewer let a contact slip)."""

    picks: tuple[tuple[int, float], ...]
    proven: bool
    lower_bound: int
    slip_margin: float | None = None
    bound_is_optimum: bool = False


def counting_bound(internal: np.ndarray, bodies: list[int]) -> int:
    """``max(4, 3n - rank, 3n + 1 - rows)`` for the bodies' own rows (grasp-math.md,
    "Lower bound"): finger rows that any placement needs, whatever the candidates (as many
    fingers without notch pins; see :meth:`FingerProblem.finger_floor`)."""
    cols = np.concatenate([np.arange(3 * b, 3 * b + 3) for b in bodies])
    rest = np.setdiff1d(np.arange(internal.shape[1]), cols)
    own = internal[np.all(internal[:, rest] == 0, axis=1)][:, cols] if len(internal) else \
        np.zeros((0, len(cols)))
    n = 3 * len(bodies)
    return max(4, n - matrix_rank(own), n + 1 - distinct_rows(own))


def minimum_fingers(problem: FingerProblem, *, time_limit: float, seed: int = 0,
                    at_most: int | None = None, clearance: float | None = None,
                    corner: float = 0.0) -> FingerSolution:
    """The fewest fingers on the candidate stretches that immobilise the whole set.

    With ``clearance``, every answer has its sliding fingers centred in their allowed
    regions (:func:`centre_fingers`) and must keep every contact (pins and the parts' own)
    more than ``corner`` (mm) from its edge's ends within the play
    (:meth:`FingerProblem.slip_margins`). A choice that does not is cut off, or, when one
    of its notch pins slips, that notch is dropped from the candidates (and if the drops
    leave no answer, the MILP starts again and cuts choices one by one: a notch that slips
    beside some fingers may hold beside others). The MILP's bound from before any such cut
    still holds for every choice, so an answer that meets it is still proven minimal.

    Parameters
    ----------
    problem : FingerProblem
    time_limit : float, s
        For all MILP solves together; past it the best verified answer is returned with
        ``proven=False``.
    seed : int
        Seeds the random LP objectives that place fingers at generic (full-rank) positions.
    at_most : int, optional
        Look only for choices of at most this many fingers (a search that needs to beat
        its best so far lets HiGHS prune at once).

    Raises
    ------
    InfeasibleError
        No choice of candidate fingers (of at most ``at_most``) immobilises the set.
    SearchLimitError
        The time or the cuts ran out before a verified answer.
    SolverError
        HiGHS failed.
    """
    if not problem.segments:
        raise InfeasibleError("no pin fits on any free edge")
    deadline = time.monotonic() + time_limit
    rng = np.random.default_rng(seed)
    model = _MilpModel(problem, at_most)
    # Motion cuts hold for every placement, so the MILP's bound stays a proof; a no-good
    # cut (a choice whose placements all failed) may drop a choice that other positions
    # would make work, and ends the proof.
    bound, exact, optimum = model.floor, True, False
    may_drop, dropped, slips = True, False, 0
    for _ in range(_MAX_CUTS):
        res = model.solve(max(deadline - time.monotonic(), _MIN_SOLVE_S))
        if res.status == INFEASIBLE and dropped:
            # dropping notch pins was too hasty: look again, cutting choices one by one
            model, may_drop, dropped = _MilpModel(problem, at_most), False, False
            continue
        if res.status == INFEASIBLE:
            if not exact:
                raise SearchLimitError("no placement found for the finger choices left")
            limit = "" if at_most is None else f" with at most {at_most} fingers"
            raise InfeasibleError(f"no choice of fingers on the free edges{limit} "
                                  "immobilises the set")
        if res.x is None:
            raise SearchLimitError("the finger MILP found no answer within its time")
        if exact:
            bound = max(bound, math.ceil(res.bound - LP_TOL))
            optimum = res.status == OPTIMAL
        chosen = model.chosen(res.x)
        picks, motions = _place(problem, chosen, rng, res.x)
        slip = None
        if picks is not None and clearance is not None:
            picks, slip, notches = _settle(problem, picks, clearance, corner)
            if slip <= corner:
                exact, slips = False, slips + 1
                if at_most is not None and slips > _MAX_SLIP_CUTS:
                    raise SearchLimitError(f"{slips} choices of at most {at_most} fingers "
                                           "each let a contact slip")
                # first drop a notch pin that slips, though other fingers might hold it
                # better: one cut instead of one for each choice it is in
                if notches and may_drop:
                    model.forbid(notches)
                    dropped = True
                else:
                    model.cut(chosen)
                continue
        if picks is not None:
            # the bound came from exact solves only: it holds for every choice
            return FingerSolution(picks, bound >= len(picks), bound, slip, optimum)
        blocked = [model.block(motion) for motion in motions]
        if not any(mask is not None and not mask[chosen].any() for mask in blocked):
            model.cut(chosen)
            exact = False
        if time.monotonic() > deadline:
            break
    raise SearchLimitError("no finger choice passed the exact test within the time and cuts")


class _MilpModel:
    """The finger MILP of grasp-math.md, strengthened per body.

    Columns: ``lam`` (m, inter-object rows, >= 1), ``mu1, mu2`` (K, weights of each
    candidate's two rows), ``y1, y2`` (K each, binary, ``y2 <= y1``: the first and second
    finger on a stretch; two fingers at a stretch's ends give both its end rows, so a third
    adds nothing; a notch pin has both rows already and no ``y2``), then for every body
    and each direction ``d`` of ``{e1, e2, e3, -(e1 + e2 + e3)}`` weights that write ``d``
    as a non-negative sum of the body's own rows and the rows of its chosen candidates.
    Equilibrium alone lets a rank-deficient choice through (a middle square held only
    sideways); every body must be held with its neighbours fixed, and its block of rows
    must then positively span R^3. Both ends of a stretch span at least what one finger on
    it does, so the added rows cut off no true answer. Minimise ``sum y1 + y2``.
    """

    def __init__(self, problem: FingerProblem, at_most: int | None = None):
        self.problem = problem
        m, k = len(problem.internal), len(problem.ends)
        self.m, self.k = m, k
        self.z0 = m + 2 * k  # y1 at z0, y2 at z0 + k
        self.floor = problem.finger_floor(
            counting_bound(problem.internal, list(range(problem.n_bodies))))
        self.copies = [(b, _own_rows(problem.internal, b)) for b in range(problem.n_bodies)]
        width = [len(own) + int(np.sum(problem.end_bodies == b)) for b, own in self.copies]
        self.n = self.z0 + 2 * k + 4 * int(sum(width))
        self.cost = np.zeros(self.n)
        self.cost[self.z0:self.z0 + 2 * k] = 1.0
        integer = np.zeros(self.n, dtype=bool)
        integer[self.z0:self.z0 + 2 * k] = True
        lb, ub = np.zeros(self.n), np.full(self.n, np.inf)
        lb[:m] = 1.0
        ub[m:self.z0] = 2.0 * FINGER_BIG_M
        ub[self.z0:self.z0 + 2 * k] = 1.0
        ub[self.z0 + k + len(problem.segments):self.z0 + 2 * k] = 0.0
        blocks = [*self._links(), *self._floors(), *self._per_body()]
        rows = vstack([csr_matrix(b[0]) for b in blocks])
        self.lp = LinearProgram(rows, np.concatenate([b[1] for b in blocks]),
                                np.concatenate([b[2] for b in blocks]), lb, ub,
                                integer=integer)
        if at_most is not None:
            self.cap(at_most)

    def solve(self, time_limit: float) -> LPResult:
        return self.lp.minimize(self.cost, time_limit=time_limit)

    def _links(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Equilibrium of the whole set, and each candidate's weights tied to its binaries."""
        p, m, k, z0 = self.problem, self.m, self.k, self.z0
        eq = np.zeros((p.internal.shape[1], self.n))
        eq[:, :m] = p.internal.T
        eq[:, m:m + k] = p.ends[:, 0].T
        eq[:, m + k:z0] = p.ends[:, 1].T
        eye, zero = np.eye(k), np.zeros((k, k))
        gaps = np.zeros((k, self.n - z0 - 2 * k))

        def rows(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
            """``[0 | a mu1 | b mu2 | c y1 | d y2 | 0]``, one row per candidate."""
            return np.hstack([np.zeros((k, m)), a, b, c, d, gaps])

        inf = np.full(k, np.inf)
        return [(eq, np.zeros(len(eq)), np.zeros(len(eq))),
                (rows(eye, eye, -FINGER_BIG_M * eye, -FINGER_BIG_M * eye), -inf, np.zeros(k)),
                (rows(eye, eye, -eye, -eye), np.zeros(k), inf),
                (rows(zero, zero, -eye, eye), -inf, np.zeros(k))]

    def _floors(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Rows that each component (and the whole set) needs from fingers: a stretch
        finger gives one row, a notch pin one per end on the component."""
        p = self.problem
        notch = np.arange(self.k) >= len(p.segments)
        floors: dict[bytes, tuple[int, np.ndarray]] = {}
        for comp in [*p.components, list(range(p.n_bodies))]:
            on = np.isin(p.end_bodies, comp).sum(axis=1)
            weights = np.where(notch, on, on > 0).astype(float)
            key = weights.tobytes()
            lo = max(floors.get(key, (0, weights))[0], counting_bound(p.internal, comp))
            floors[key] = (lo, weights)
        # identical rows are merged: HiGHS presolve has declared such MILPs infeasible
        return [(self._z(weights)[None], np.array([lo]), np.array([np.inf]))
                for lo, weights in floors.values()]

    def _per_body(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        p, z0 = self.problem, self.z0
        directions = np.vstack([np.eye(3), -np.ones((1, 3))])
        col = z0 + 2 * self.k
        eq_rows, eq_rhs, link_rows = [], [], []
        for b, own in self.copies:
            cand, end = np.nonzero(p.end_bodies == b)
            gens = np.vstack([own, p.ends[cand, end][:, 3 * b:3 * b + 3]])
            for d in directions:
                block = np.zeros((3, self.n))
                block[:, col:col + len(gens)] = gens.T
                eq_rows.append(block)
                eq_rhs.append(d)
                alpha = col + len(own)
                for c in np.unique(cand):
                    row = np.zeros(self.n)
                    row[alpha + np.flatnonzero(cand == c)] = 1.0
                    row[z0 + c] = -FINGER_BIG_M
                    link_rows.append(row)
                col += len(gens)
        rhs = np.concatenate(eq_rhs)
        out = [(np.vstack(eq_rows), rhs, rhs)]
        if link_rows:
            out.append((np.vstack(link_rows), np.full(len(link_rows), -np.inf),
                        np.zeros(len(link_rows))))
        return out

    def _z(self, weights: np.ndarray) -> np.ndarray:
        """A row over ``y1`` and ``y2`` alike: ``weights`` counts fingers per stretch."""
        row = np.zeros(self.n)
        row[self.z0:self.z0 + self.k] = weights
        row[self.z0 + self.k:self.z0 + 2 * self.k] = weights
        return row

    def _add(self, row: np.ndarray, lo: float, hi: float) -> None:
        self.lp.add_rows(row[None], [lo], [hi])

    def chosen(self, x: np.ndarray) -> np.ndarray:
        """Stretch indices of the chosen fingers, a stretch twice for two fingers."""
        y = x[self.z0:self.z0 + 2 * self.k] > 0.5
        return np.concatenate([np.flatnonzero(y[:self.k]), np.flatnonzero(y[self.k:])])

    def cap(self, count: int) -> None:
        """At most ``count`` fingers (``y2`` of a notch is 0, so counting it costs nothing)."""
        self._add(self._z(np.ones(self.k)), -np.inf, count)

    def block(self, motion: np.ndarray) -> np.ndarray | None:
        """Some finger must resist ``motion`` (a flat twist that every inter-object row
        allows): a stretch can only if one of its end rows has ``row . motion < 0``, the
        row being linear along it. Valid for every placement, so it cuts no true answer.
        Returns the stretches that can resist it (``None``: no cut, the motion breaks an
        inter-object row)."""
        if np.any(self.problem.internal @ motion < -LP_TOL):
            return None
        blocking = np.minimum(self.problem.ends[:, 0] @ motion,
                              self.problem.ends[:, 1] @ motion) < -LP_TOL
        self._add(self._z(blocking.astype(float)), 1.0, np.inf)
        return blocking

    def forbid(self, candidates: list[int]) -> None:
        """No finger on these candidates."""
        weights = np.zeros(self.k)
        weights[candidates] = 1.0
        self._add(self._z(weights), -np.inf, 0.0)

    def cut(self, chosen: np.ndarray) -> None:
        """Exclude exactly this choice (a no-good cut on the binaries ``y1, y2``)."""
        y = np.zeros(2 * self.k)
        first = np.unique(chosen)
        y[first] = 1.0
        y[self.k + first[np.bincount(chosen)[first] > 1]] = 1.0
        row = np.zeros(self.n)
        row[self.z0:self.z0 + 2 * self.k] = np.where(y > 0, -1.0, 1.0)
        self._add(row, 1.0 - y.sum(), np.inf)


def _settle(problem: FingerProblem, picks: tuple[tuple[int, float], ...], clearance: float,
            corner: float) -> tuple[tuple[tuple[int, float], ...], float, list[int]]:
    """The picks with their sliding fingers centred (kept as they were if centring lost
    the grip), their least slip margin (mm), and the notch pins among them with a contact
    within ``corner`` of its edge's end."""
    centred = centre_fingers(problem, picks)
    if check_immobility(problem.matrix(centred)).immobilized:
        picks = centred
    margins, owner = problem.slip_margins(picks, clearance=clearance)
    lost = owner[(margins <= corner) & (owner >= 0)]
    notches = sorted({picks[i][0] for i in lost if problem.is_notch(picks[i][0])})
    return picks, float(margins.min()) if len(margins) else math.inf, notches


def _own_rows(internal: np.ndarray, body: int) -> np.ndarray:
    """Distinct rows of inter-object contacts on ``body``, restricted to its 3 columns:
    what its neighbours, held fixed, do to it."""
    block = internal[:, 3 * body:3 * body + 3]
    block = block[np.abs(block).sum(axis=1) > 0]
    return np.unique(block, axis=0) if len(block) else np.zeros((0, 3))


#: Random LP vertices averaged into one generic placement, and placements tried per choice.
_SAMPLES, _TRIES = 3, 3


def _place(problem: FingerProblem, chosen: np.ndarray, rng: np.random.Generator,
           milp_x: np.ndarray) -> tuple[tuple[tuple[int, float], ...] | None, list[np.ndarray]]:
    """Positions on the chosen stretches that pass the exact test, or ``None`` and the free
    motions (flat twists) that the failed placements left. A notch pin has no position to
    choose: its two rows keep their own weights.

    Equilibrium alone may land on a rank-deficient point (four fingers at a rectangle's
    edge midpoints balance but let it spin). A random convex combination of the MILP's own
    weights and a few LP vertices reached by random objectives lies inside the feasible
    weights, where positions are generic. (Equal weights would not do: vertices sit at
    stretch ends, and the plain mean of ends puts every finger at a midpoint.)
    """
    p, m, k = problem, len(problem.internal), len(chosen)
    w1, w2 = p.ends[chosen, 0], p.ends[chosen, 1]
    dof = p.internal.shape[1]
    rows = np.vstack([np.hstack([p.internal.T, w1.T, w2.T]),
                      np.hstack([np.zeros((k, m)), np.eye(k), np.eye(k)])])
    lo = np.concatenate([np.zeros(dof), np.ones(k)])
    hi = np.concatenate([np.zeros(dof), np.full(k, np.inf)])
    lp = LinearProgram(rows, lo, hi, np.concatenate([np.ones(m), np.zeros(2 * k)]),
                       np.concatenate([np.full(m, np.inf), np.full(2 * k, FINGER_BIG_M)]))
    motions: list[np.ndarray] = []
    # the MILP's weights, a stretch chosen twice sharing its pair between its two fingers
    total = len(p.ends)
    share = np.bincount(chosen, minlength=total)[chosen]
    own = np.concatenate([milp_x[:m], milp_x[m:m + total][chosen] / share,
                          milp_x[m + total:m + 2 * total][chosen] / share])
    for _ in range(_TRIES):
        points = [own]
        for _ in range(_SAMPLES):
            res = lp.minimize(np.concatenate([np.zeros(m), rng.uniform(-1.0, 1.0, 2 * k)]))
            if res.status != OPTIMAL:
                return None, motions
            points.append(res.x)
        x = rng.dirichlet(np.ones(len(points))) @ np.array(points)
        mu1, mu2 = x[m:m + k], x[m + k:]
        picks = tuple((int(j), 0.0 if p.is_notch(j) else float(b / (a + b)))
                      for j, a, b in zip(chosen, mu1, mu2, strict=True))
        verdict = check_immobility(p.matrix(picks))
        if verdict.immobilized:
            return picks, []
        t = verdict.free_motion.ravel()
        motions += [t, -t] if verdict.rank < verdict.dof else [t]
    return None, motions


def allowed_interval(problem: FingerProblem, picks: tuple[tuple[int, float], ...], i: int
                     ) -> tuple[float, float] | None:
    """Range of ``u`` over which finger ``i`` may slide on its stretch, the others fixed,
    keeping ``A^T lam = 0`` solvable with every weight positive (grasp-math.md, last
    paragraph of "Fingers along an edge"). ``None`` when no position works, and for a
    notch pin, which cannot slide.

    With ``mu1 + mu2 = 1`` (homogeneity lets us fix the finger's weight) ``u = mu2`` is
    linear; fixed rows keep weights of at least :data:`REGION_WEIGHT`.

    Raises
    ------
    SolverError
        When HiGHS fails.
    """
    if problem.is_notch(picks[i][0]):
        return None
    others = tuple(p for j, p in enumerate(picks) if j != i)
    fixed = problem.matrix(others)
    w = problem.ends[picks[i][0]]
    m, dof = fixed.shape
    rows = np.vstack([np.hstack([fixed.T, w.T]), np.concatenate([np.zeros(m), [1.0, 1.0]])])
    rhs = np.concatenate([np.zeros(dof), [1.0]])
    lp = LinearProgram(rows, rhs, rhs, np.concatenate([np.full(m, REGION_WEIGHT), [0.0, 0.0]]),
                       np.concatenate([np.full(m, np.inf), [1.0, 1.0]]))
    ends = []
    for sign in (1.0, -1.0):
        res = lp.minimize(np.concatenate([np.zeros(m), [0.0, sign]]))
        if res.status != OPTIMAL:
            return None
        ends.append(float(res.x[-1]))
    return ends[0], ends[1]


def centre_fingers(problem: FingerProblem, picks: tuple[tuple[int, float], ...], *,
                   passes: int = 2) -> tuple[tuple[int, float], ...]:
    """Move each finger in turn to the middle of its allowed region, so that every pin
    tolerates the largest placement error. Fingers without a region stay."""
    picks = tuple(picks)
    for _ in range(passes):
        for i in range(len(picks)):
            interval = allowed_interval(problem, picks, i)
            if interval is not None:
                picks = (*picks[:i], (picks[i][0], 0.5 * (interval[0] + interval[1])),
                         *picks[i + 1:])
    return picks
