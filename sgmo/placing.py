"""Where the chosen fingers sit: generic positions, allowed regions, centring.

grasp-math.md, "Fingers along an edge": a finger on a stretch is a pair of weights on the
stretch's end rows, so positions come from LP points of the equilibrium weights; the range
over which one finger may slide with the others fixed (its allowed region, the paper's
section V) is two linear-fractional LPs.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import matvec
from .immobility import check_immobility, holds, weakest_motion
from .lp import OPTIMAL, LinearProgram
from .problem import FingerProblem
from .tolerance import FINGER_BIG_M, REGION_WEIGHT

__all__ = ["allowed_interval", "centre_fingers", "place_fingers", "settle"]


#: Random LP vertices averaged into one generic placement, and placements tried per choice.
_SAMPLES, _TRIES = 3, 3


def place_fingers(problem: FingerProblem, chosen: np.ndarray, rng: np.random.Generator,
           milp_x: np.ndarray) -> tuple[tuple[tuple[int, float], ...] | None, list[np.ndarray]]:
    """Positions on the chosen stretches that pass the exact test with a Stiemke margin of
    :data:`~sgmo.tolerance.HOLD_MARGIN` (a grip on round-off is none), or ``None`` and
    the free motions (flat twists) that the failed placements left. A notch pin has no position to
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
                       np.concatenate([np.full(m, np.inf), np.full(2 * k, FINGER_BIG_M)]),
                       primal=True)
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
        x = matvec(np.array(points).T, rng.dirichlet(np.ones(len(points))))
        mu1, mu2 = x[m:m + k], x[m + k:]
        picks = tuple((int(j), 0.0 if p.is_notch(j) else float(b / (a + b)))
                      for j, a, b in zip(chosen, mu1, mu2, strict=True))
        a = p.matrix(picks)
        verdict = check_immobility(a)
        if verdict.holds:
            return picks, []
        # a grip on round-off is none: its motion is the one its rows barely resist
        t = (weakest_motion(a) if verdict.immobilized else verdict.free_motion).ravel()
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
                       np.concatenate([np.full(m, np.inf), [1.0, 1.0]]), primal=True)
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


def settle(problem: FingerProblem, picks: tuple[tuple[int, float], ...], clearance: float,
           corner: float) -> tuple[tuple[tuple[int, float], ...], float, list[int]]:
    """The picks with their sliding fingers centred (kept as they were if centring lost
    the grip, or left it on round-off: :func:`sgmo.immobility.holds`), how far every
    contact keeps more than ``corner`` from its edge's end within the play (mm,
    :meth:`FingerProblem.excess` without a play limit), and the candidates among them
    (stretches and notches) with a contact that comes within ``corner`` of its edge's
    end."""
    centred = centre_fingers(problem, picks)
    if holds(problem.matrix(centred)):
        picks = centred
    excess, owner, _ = problem.excess(picks, clearance=clearance, corner=corner,
                                      max_play=math.inf)
    lost = owner[(excess <= 0) & (owner >= 0)]
    slipping = sorted({picks[i][0] for i in lost})
    return picks, float(excess.min()) if len(excess) else math.inf, slipping
