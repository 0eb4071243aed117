"""Search for arrangements that need fewer fingers than the greedy recipe.

Candidates come from one deterministic stream per seed: first the paper's greedy
Algorithms 1-2, then randomised variants of them (another root, another stacking order,
a near-best placement at some steps: which concavity, which side of it, which edge). Each
is scored by the exact planner (:func:`sgmo.planner.evaluate`): fewest proven fingers, then
quality, then footprint. The greedy result is always evaluated first, so searching never
makes a plan worse, and a larger budget only lets more of the same stream be scored.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import partial

import numpy as np

from .arrangement import Placement, arrange, placements, root_pair
from .geometry import Polygon, Pose
from .tolerance import Tolerances

__all__ = ["arrangement_stream", "signature"]

#: A randomised step picks among this many best-keyed placements.
_TOP = 8


def arrangement_stream(parts: list[Polygon], tol: Tolerances, *, seed: int,
                       deadline: float = math.inf) -> Iterator[tuple[str, list[Pose]]]:
    """``(label, poses)`` candidates: the greedy arrangement, its neighbours (the greedy
    with one decision changed: at step k the best placement that makes a different shape),
    then randomised variants without end. The same ``seed`` gives the same stream.

    ``deadline`` (``time.monotonic()`` seconds) interrupts the laying of a variant with
    :class:`SearchLimitError`; the greedy arrangement is always completed.

    Variants seek novelty: at each step they prefer a placement whose partial arrangement
    (up to a rigid motion) no earlier candidate reached at that depth, so the stream keeps
    finding new shapes instead of symmetric copies of the same few.
    """
    yield "greedy (Algorithms 1-2)", arrange(parts, tol)
    n = len(parts)
    for step in range(1, n):
        yield f"greedy, other choice at step {step}", arrange(
            parts, tol, choose=partial(_other_at, step), width=_TOP, deadline=deadline)
    rng = np.random.default_rng(seed)
    visited: list[set[tuple[float, ...]]] = [set() for _ in range(n + 1)]
    for index in range(1, 1 << 30):
        order = [int(k) for k in rng.permutation(n)]
        root = root_pair(parts, tol) if rng.random() < 0.5 else (order[0], Pose(), None, None)
        if root[2] is None and n > 1 and rng.random() < 0.5:
            root = _random_child(parts, root[0], order, tol, rng)
        greed = float(rng.uniform(0.2, 0.8))

        def choose(cands: list[Placement], placed: list[Polygon], greed: float = greed
                   ) -> Placement:
            seen = visited[len(placed) + 1]
            keyed = [(c, signature([*placed, c.polygon])) for c in cands]
            pool = [ck for ck in keyed if ck[1] not in seen] or keyed
            pick = pool[0] if rng.random() < greed else pool[int(rng.integers(len(pool)))]
            seen.add(pick[1])
            return pick[0]

        yield f"variant {index}", arrange(parts, tol, order=order, choose=choose, width=_TOP,
                                          root=root, deadline=deadline)


def _other_at(step: int, cands: list[Placement], placed: list[Polygon]) -> Placement:
    """The greedy choice, except at ``step`` parts placed: the best placement whose result
    is not congruent to the greedy one's."""
    if len(placed) != step:
        return cands[0]
    greedy = signature([*placed, cands[0].polygon])
    return next((c for c in cands[1:] if signature([*placed, c.polygon]) != greedy), cands[0])


def _random_child(parts: list[Polygon], root: int, order: list[int], tol: Tolerances,
                  rng: np.random.Generator) -> tuple[int, Pose, int | None, Pose | None]:
    child = next(k for k in order if k != root)
    cands = placements(parts[child], [parts[root]], tol)
    return root, Pose(), child, cands[int(rng.integers(len(cands)))].pose


def signature(polygons: list[Polygon], digits: int = 6) -> tuple[float, ...]:
    """A key equal for arrangements that are rigid motions of each other (up to rounding):
    sorted distances of all vertices from the set's centroid, relative to their largest."""
    pts = np.vstack([p.vertices for p in polygons])
    d = np.linalg.norm(pts - pts.mean(axis=0), axis=1)
    return tuple(np.round(np.sort(d) / d.max(), digits).tolist())
