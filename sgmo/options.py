"""The planner's options (:class:`PlanOptions`): pins, fit, limits and work, in mm, counts
and seconds."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InputError
from .tolerance import DEFAULT_FIT_MM, DEFAULT_MAX_PLAY_MM

__all__ = ["PLACED_PARTS", "PLACEMENTS", "VERTEX_WORK", "PlanOptions"]

#: Placements of a kept arrangement's pins that are tightened to a finite play limit,
#: each from its own seed (the option's, the next, ...), the best kept
#: (:func:`sgmo.fingers.minimum_fingers`), on arrangements of at most
#: :data:`PLACED_PARTS` parts. Larger ones take one: tightening 30 parts again cost
#: mixed-30 half its time for no pin fewer, and 10 and 20 squares gained none either. With
#: one, six squares at 1 mm take 11 pins, not 10, and three hexagons 9, not 8. A group
#: laid apart takes them in a set of up to 10 parts, or where it is one part
#: (:func:`sgmo.groups._placements`).
PLACEMENTS, PLACED_PARTS = 2, 6

#: Work units of laying one vertex of a part (:attr:`PlanOptions.budget`): placing a
#: triangle costs about as much time as 100 simplex iterations (0.1 ms each), and the cost
#: grows with the part's vertices (a 96-gon: 30 times a triangle's). A step that an
#: earlier candidate of the lane took comes from its memo and costs nothing
#: (:class:`sgmo.arrangement.StepMemo`).
VERTEX_WORK = 30


@dataclass(frozen=True, kw_only=True)
class PlanOptions:
    """Options of the planner; mm, counts and seconds.

    finger_radius : pin radius (2.5 mm: a 5 mm pin prints solidly on FDM).
    clearance : gap between a printed pin and its edge (0.2 mm: typical FDM fit).
    end_margin : least distance of a contact from its edge's ends (1 mm: printed corners
        round off by about a nozzle width).
    corner_allowance : least distance a contact must keep from its edge's ends when the
        parts shift within the clearance's play (0.4 mm, one nozzle width: closer, the pin
        meets the printed corner's rounding and can roll off it).
    fit : the fit tolerance (:data:`sgmo.tolerance.DEFAULT_FIT_MM`): outlines this close
        touch; the gap they leave stays in the play.
    budget : work of each lane of the arrangement search (:mod:`sgmo.lanes`), in work
        units: one for each simplex iteration of its LPs and MILPs
        (:func:`sgmo.effort.iterations`), and :data:`VERTEX_WORK` for each vertex of each part
        laid, new arrangement or repeat (a step an earlier candidate took is not laid
        again). A lane stops once it has spent the budget (the
        greedy arrangement, which every lane starts from, is always scored).
        Counted, not timed, so the plan is the same on any machine and under any load.
    nodes : branch-and-bound nodes of each finger MILP solve in the search.
    proof_nodes : nodes of the final solve that tries to prove the count minimal.
    time_cap : a safety stop, s: work still running this long after the start ends, and
        the plan says so (``search.time_capped``). The one clock in the planner.
    extent : (width, height) mm or None: arrangements keep their bounding box within it
        where they can (the printer's bed less the plate's border and the pins), the
        search ranks held ones that fit it (either way round) before any that do not,
        and parts held apart are laid in rows no wider.
    max_play : mm (:data:`sgmo.tolerance.DEFAULT_MAX_PLAY_MM`), ``inf`` for none: no point
        of any part may move more than this within the clearance's play (the paper's
        objective, the fewest pins however loose, is ``inf``). Where no choice of pins the
        planner reaches meets it, the plan is the tightest held one, marked as not within
        the limit.
    seed : seeds the search and the finger placement.
    """

    finger_radius: float = 2.5
    clearance: float = 0.2
    end_margin: float = 1.0
    corner_allowance: float = 0.4
    fit: float = DEFAULT_FIT_MM
    budget: int = 8000
    nodes: int = 400
    proof_nodes: int = 4000
    time_cap: float = 120.0
    extent: tuple[float, float] | None = None
    max_play: float = DEFAULT_MAX_PLAY_MM
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("finger_radius", "clearance", "end_margin", "corner_allowance", "fit",
                     "budget", "nodes", "proof_nodes", "time_cap"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.max_play, int | float) and self.max_play > 0):
            raise InputError(f"max_play must be a positive number of mm or inf, got "
                             f"{self.max_play!r}")
        if self.max_play < self.clearance:
            # the whole set can translate by the clearance in any direction
            raise InputError(f"--max-play {self.max_play:g} mm is below the clearance: with "
                             f"pins {self.clearance:g} mm off their edges every part can move "
                             f"{self.clearance:g} mm; ask for {self.clearance:g} mm or more")

    @property
    def reach(self) -> float:
        return self.finger_radius + self.clearance

    @property
    def limits(self) -> dict[str, float]:
        """``clearance``, ``corner`` (the corner allowance) and ``max_play``, mm: the
        keywords of :func:`sgmo.fingers.minimum_fingers`, :func:`sgmo.fingers.tightest`
        and :func:`sgmo.tighten.out_of_reach`."""
        return {"clearance": self.clearance, "corner": self.corner_allowance,
                "max_play": self.max_play}
