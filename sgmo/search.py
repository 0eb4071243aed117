"""Search for arrangements that need fewer fingers than the greedy recipe.

An arrangement is a *recipe*: a root (the paper's Algorithm 1, or another part), a stacking
order, and at each stacking step which of the best-keyed placements to take, counted in
distinct shapes (0 is Algorithm 2's own choice). Candidates come in this order:

1. the paper's greedy Algorithms 1-2 (every choice 0): always scored, so searching never
   makes a plan worse;
2. neighbours of the best recipe so far (one choice changed): a local search that moves
   to every strict improvement at once and explores around it, and drops a recipe's
   other neighbours once one lays a shape made before (:meth:`ArrangementSearch.
   laid_again`); after the greedy's, the greedy grown compact (ties toward the middle;
   it and the plain greedy trade places from :data:`_COMPACT_FIRST` parts on);
3. random restarts (another root, order and choices), and their neighbours when they win.

That is lane 0. Other lanes (:mod:`sgmo.lanes`) start elsewhere, each its own stream seeded
by ``(seed, lane)``: lane 1 from the greedy's compact twin (the other of the two), lane 2 from
the greedy offered every move's placements, each with its neighbours; lane 3 from restarts
alone. Each lane takes the shared greedy as scored (:meth:`ArrangementSearch.next` never
lays it outside lane 0).

Each candidate is scored by the exact planner (:func:`sgmo.evaluation.evaluate`). The same
seed gives the same sequence on every machine; a larger budget only scores more of it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from .arrangement import Placement, StepMemo, arrange, placements, root_pair
from .effort import SafetyClock
from .geometry import Polygon, Pose
from .tolerance import Tolerances

__all__ = ["LANE_STARTS", "ArrangementSearch", "Recipe", "signature", "signatures"]

#: A step chooses among this many best-keyed placements.
_TOP = 8

#: From this many parts on, the compact greedy goes first: with so many, the printer's bed
#: binds before the pins do (50 mixed parts: 47 pins on a plate that fits, against 54),
#: and the first arrangement may be the only one the budget scores.
_COMPACT_FIRST = 25

#: A neighbour takes the next distinct shape at one step.
_ALTERNATIVES = (1,)

#: How each lane starts (:data:`sgmo.lanes.LANES` is their number): lane 0 with the
#: greedy; ``twin`` with the greedy lane 0 queues last (the compact one below
#: :data:`_COMPACT_FIRST` parts, the plain one from it on); ``every move`` with the greedy
#: offered every move's best placements; each with its neighbours; ``restarts`` with
#: restarts alone.
LANE_STARTS = ("greedy", "twin", "every move", "restarts")


@dataclass(frozen=True)
class Recipe:
    """How to lay one arrangement.

    ``root`` is a :func:`sgmo.arrangement.root_pair` result (``None``: Algorithm 1);
    ``order`` the stacking order (``None``: sharpest vertex first); ``choices[d]`` which
    distinct placement to take when ``d`` parts are down (missing entries: 0). A restart
    has ``explore``, the chance to take the best placement at a step; otherwise it takes
    a shape no earlier candidate made at that depth, and records what it took.
    ``every_move`` offers each step the best placements of every move, not only of the
    preferred ones; ``compact`` breaks the last ties toward the middle (see
    :func:`sgmo.arrangement.placements`). ``parent``: the label of the recipe a neighbour
    changes one choice of.
    """

    label: str
    root: tuple[int, Pose, int | None, Pose | None] | None = None
    order: tuple[int, ...] | None = None
    choices: tuple[int, ...] = ()
    explore: float | None = None
    every_move: bool = False
    compact: bool = False
    parent: str | None = None

    def choice(self, depth: int) -> int:
        return self.choices[depth] if depth < len(self.choices) else 0


class ArrangementSearch:
    """The candidate recipes in search order; tell it which one :meth:`improved`.

    Parameters
    ----------
    parts : list of Polygon
        Outlines in their own frames.
    tol : Tolerances
    seed : int
        Seeds the random restarts.
    clock : SafetyClock, optional
        The safety cap: once it has run out, laying a candidate raises
        :class:`sgmo.errors.SearchLimitError` (the greedy one is always completed).
    extent : (width, height), mm, optional
        The bounding box the arrangements should keep within (:func:`arrange`).
    lane : int
        Which stream (module docstring): 0 is the paper's greedy and the search around it;
        another lane's restarts are seeded by ``(seed, lane)``, and its first candidate is
        laid under the clock (the greedy, lane 0's first, is the one always completed).
    """

    def __init__(self, parts: list[Polygon], tol: Tolerances, *, seed: int,
                 clock: SafetyClock | None = None, extent: tuple[float, float] | None = None,
                 lane: int = 0):
        self.parts, self.tol, self.clock, self.extent = parts, tol, clock, extent
        # lane 0 keeps the seed's own stream, so that it alone is the search of old
        self.rng = np.random.default_rng(seed if lane == 0 else [seed, lane])
        self.restarts = 0
        self.visited: list[set[tuple[float, ...]]] = [set() for _ in range(len(parts) + 1)]
        # a neighbour lays the steps before the one it changes as its parent did
        self.memo = StepMemo()
        greedy = Recipe("greedy (Algorithms 1-2)")
        compact = Recipe("greedy, compact", compact=True)
        if len(parts) >= _COMPACT_FIRST:
            greedy, compact = compact, greedy
        self.lane = lane
        start = LANE_STARTS[lane]
        first = {"greedy": greedy, "twin": compact, "restarts": None,
                 "every move": replace(greedy, label=f"{greedy.label}, every move",
                                       every_move=True)}[start]
        if first is not None:
            first = replace(first, label=self._label(first.label))
        self.queue: deque[Recipe] = deque() if first is None else deque(
            [first, *self._neighbours(first)])
        if lane == 0:
            self.queue.append(compact)
        self.opening, self.first = first, lane == 0

    def _label(self, label: str) -> str:
        """A recipe's label, named by its lane past lane 0."""
        return f"lane {self.lane}: {label}" if self.lane else label

    @property
    def laid(self) -> int:
        """Vertices of parts laid so far, by every :meth:`next` (steps an earlier
        candidate took already are not laid again)."""
        return self.memo.laid

    def next(self) -> tuple[Recipe, list[Pose]]:
        """The next recipe and its poses.

        Raises
        ------
        InfeasibleError
            Round-off left some part of this recipe no place (the next recipe may do).
        SearchLimitError
            The safety clock ran out.
        """
        recipe = self.queue.popleft() if self.queue else self._restart()
        clock = None if self.first else self.clock
        self.first = False
        made: dict[int, int] = {}
        poses = arrange(self.parts, self.tol, order=None if recipe.order is None else
                        list(recipe.order), root=recipe.root, width=_TOP,
                        choose=partial(self._choose, recipe, made), clock=clock,
                        every_move=recipe.every_move, extent=self.extent,
                        compact=recipe.compact, memo=self.memo)
        if recipe.explore is not None:
            choices = tuple(made.get(d, 0) for d in range(len(self.parts)))
            recipe = replace(recipe, choices=choices, explore=None)
        return recipe, poses

    def _choose(self, recipe: Recipe, made: dict[int, int], cands: list[Placement],
                placed: list[Polygon]) -> Placement:
        """The recipe's choice among the distinct shapes the candidates make; a restart
        prefers one not seen at this depth."""
        depth = len(placed)
        if recipe.explore is None and recipe.choice(depth) == 0:
            # the best placement is always the first distinct shape: no need to key the rest
            made[depth] = 0
            self.visited[depth].add(signature([*placed, cands[0].polygon]))
            return cands[0]
        keyed, seen = [], set()
        for c, key in zip(cands, signatures(placed, [c.polygon for c in cands]), strict=True):
            if key not in seen:
                seen.add(key)
                keyed.append((c, key))
        if recipe.explore is None:
            pick = min(recipe.choice(depth), len(keyed) - 1)
        elif self.rng.random() < recipe.explore:
            pick = 0
        else:
            fresh = [j for j, (_, key) in enumerate(keyed) if key not in self.visited[depth]]
            pool = fresh or list(range(len(keyed)))
            pick = pool[int(self.rng.integers(len(pool)))]
        made[depth] = pick
        self.visited[depth].add(keyed[pick][1])
        return keyed[pick][0]

    def improved(self, recipe: Recipe) -> None:
        """``recipe`` beat the best so far: explore around it next (the lane's first recipe
        has its neighbours queued already)."""
        if recipe == self.opening:
            return
        self.queue.extendleft(reversed(self._neighbours(recipe)))

    def _neighbours(self, recipe: Recipe) -> list[Recipe]:
        out = []
        for depth in range(1, len(self.parts)):
            for alt in (0, *_ALTERNATIVES):
                if alt == recipe.choice(depth):
                    continue
                choices = list(recipe.choices) + [0] * (depth + 1 - len(recipe.choices))
                choices[depth] = alt
                out.append(replace(recipe, label=f"{recipe.label}; step {depth} takes {alt}",
                                   choices=tuple(choices), parent=recipe.label))
        return out

    def laid_again(self, recipe: Recipe) -> None:
        """``recipe`` laid a shape an earlier candidate made (it is not scored): the rest
        of its parent's neighbours are dropped from the queue. Alike parts close up the
        same way from a different step: all seven of 10 triangles' greedy neighbours lay
        the greedy's shape again, 3690 of the 8000 work units for nothing scored (with
        them dropped, a restart finds 8 pins where the greedy's 9 stood; no built-in set
        needs more pins, at inf or at 1 mm)."""
        if recipe.parent is not None:
            self.queue = deque(r for r in self.queue if r.parent != recipe.parent)

    def _restart(self) -> Recipe:
        rng, parts, n = self.rng, self.parts, len(self.parts)
        self.restarts += 1
        order = tuple(int(k) for k in rng.permutation(n))
        root = root_pair(parts, self.tol) if rng.random() < 0.5 else (order[0], Pose(), None,
                                                                         None)
        if root[2] is None and n > 1 and rng.random() < 0.5:
            child = next(k for k in order if k != root[0])
            cands = placements(parts[child], [parts[root[0]]], self.tol)
            if cands:
                root = (root[0], Pose(), child, cands[int(rng.integers(len(cands)))].pose)
        return Recipe(self._label(f"restart {self.restarts}"), root, order,
                      explore=float(rng.uniform(0.2, 0.8)), every_move=bool(rng.random() < 0.5),
                      compact=bool(rng.random() < 0.5))


def signature(polygons: list[Polygon], digits: int = 6) -> tuple[float, ...]:
    """A key equal for arrangements that are rigid motions of each other (up to rounding):
    sorted distances of all vertices from the set's centroid, relative to their largest."""
    return signatures(polygons[:-1], polygons[-1:], digits)[0]


def signatures(placed: list[Polygon], candidates: list[Polygon], digits: int = 6
               ) -> list[tuple[float, ...]]:
    """``signature([*placed, c])`` of each candidate ``c`` (all of one vertex count: one
    part's placements), at once; the same bits as one at a time."""
    moved = np.stack([c.vertices for c in candidates])
    # the placed parts' vertices stacked once, before each candidate's
    fixed = np.vstack([p.vertices for p in placed]) if placed else np.zeros((0, 2))
    pts = np.concatenate([np.broadcast_to(fixed, (len(moved), *fixed.shape)), moved], axis=1)
    d = np.sort(np.linalg.norm(pts - pts.mean(axis=1, keepdims=True), axis=2), axis=1)
    return [tuple(row) for row in np.round(d / d[:, -1:], digits).tolist()]
