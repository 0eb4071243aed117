"""The plan: frozen records that serialise to plan.json (format ``sgmo-plan``, version 1).

Units in the file are mm and degrees; inside the package, mm and radians. Conversion to
degrees happens here, in :meth:`Plan.to_dict`, and nowhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .geometry import Pose

__all__ = [
    "PLAN_FORMAT",
    "PLAN_VERSION",
    "ContactRecord",
    "FingerRecord",
    "PinContact",
    "PlacedObject",
    "Plan",
    "Reach",
    "SearchStats",
    "json_number",
]

PLAN_FORMAT = "sgmo-plan"
PLAN_VERSION = 1


def _pts(a: np.ndarray) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(a, dtype=float).reshape(-1, 2)]


@dataclass(frozen=True)
class PlacedObject:
    """A part at its planned pose. ``vertices`` (mm, counter-clockwise, plate frame) equal
    ``R(theta) @ input + (x, y)``; ``input_vertices`` are the cleaned input outline;
    ``input_holes`` its through-holes (clockwise) in the same input frame; ``round``: the
    outline is a circle, held up to its rotation (which moves none of its material);
    ``solid``: the real part of a mesh input, in the input frame (not in plan.json: the
    fixture writes it as the part's file)."""

    id: str
    x: float
    y: float
    theta: float
    height: float
    vertices: tuple[tuple[float, float], ...]
    input_vertices: tuple[tuple[float, float], ...]
    input_holes: tuple[tuple[tuple[float, float], ...], ...] = ()
    round: bool = False
    solid: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @property
    def holes(self) -> list[np.ndarray]:
        """The holes at the planned pose, ``(k, 2)`` mm in the plate frame."""
        pose = Pose(self.x, self.y, self.theta)
        return [pose.apply(h) for h in self.input_holes]

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "vertices": _pts(self.vertices),
                "holes": [_pts(h) for h in self.holes], "height": self.height,
                "held_up_to": "rotation" if self.round else None,
                "pose": {"x": self.x, "y": self.y, "theta_deg": math.degrees(self.theta)}}


@dataclass(frozen=True)
class ContactRecord:
    """A classified inter-object contact; ``normals`` (unit) point into ``b``; ``gaps``
    (mm) how far it stands open at each point (0: touching; a fit closed within the fit
    tolerance keeps its gap, and the play includes it)."""

    type: str
    a: str
    b: str
    points: tuple[tuple[float, float], ...]
    normals: tuple[tuple[float, float], ...]
    gaps: tuple[float, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type, "a": self.a, "b": self.b, "points": _pts(self.points),
                "normals": _pts(self.normals), "gaps_mm": list(self.gaps)}


@dataclass(frozen=True)
class PinContact:
    """Where a pin touches edge ``edge`` (placed vertex ``edge`` to ``edge + 1``) of
    ``object``: edge parameter ``s``, ``point`` (mm) and the edge's unit ``normal`` into the
    part. ``hole``: ``None`` for an edge of the outline, else the index of the hole (in the
    object's ``holes``, a clockwise ring) whose edge it is: the pin stands in that hole."""

    object: str
    edge: int
    s: float
    point: tuple[float, float]
    normal: tuple[float, float]
    hole: int | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"object": self.object, "edge": self.edge, "hole": self.hole, "s": self.s,
                "point": list(self.point), "normal": list(self.normal)}


@dataclass(frozen=True)
class FingerRecord:
    """A finger on edge ``edge`` (placed vertex ``edge`` to ``edge + 1``) of ``object``'s
    outline, or of its hole ``hole`` (a pin standing in the hole, pushing outward).

    ``normal`` is the edge's unit normal into the part; ``region`` the segment of the edge along
    which this finger alone may slide, the others fixed, keeping the set immobilised
    (``None`` when the set is not immobilised, and for a notch pin). ``notch`` is the
    second edge that a pin seated in a notch touches as well (``None`` for a pin on one
    edge); the pin's centre is the same seen from either contact.
    """

    object: str
    edge: int
    s: float
    point: tuple[float, float]
    normal: tuple[float, float]
    region: tuple[tuple[float, float], tuple[float, float]] | None
    notch: PinContact | None = None
    hole: int | None = None

    @property
    def contacts(self) -> tuple[PinContact, ...]:
        """Every edge this pin touches: one, or two for a notch pin."""
        first = PinContact(self.object, self.edge, self.s, self.point, self.normal, self.hole)
        return (first,) if self.notch is None else (first, self.notch)

    def centre(self, reach: float) -> tuple[float, float]:
        """The pin's centre, mm: ``reach`` (its radius plus the clearance) off its contact,
        against the inward normal."""
        return (self.point[0] - reach * self.normal[0], self.point[1] - reach * self.normal[1])

    @property
    def region_length(self) -> float:
        if self.region is None:
            return 0.0
        (x0, y0), (x1, y1) = self.region
        return math.hypot(x1 - x0, y1 - y0)

    def to_dict(self) -> dict[str, Any]:
        return {"object": self.object, "edge": self.edge, "hole": self.hole, "s": self.s,
                "point": list(self.point), "normal": list(self.normal),
                "region": None if self.region is None else _pts(self.region),
                "region_length_mm": self.region_length,
                "notch": None if self.notch is None else self.notch.to_dict()}


@dataclass(frozen=True)
class Reach:
    """The motion within the play that takes a part's worst point farthest
    (:func:`sgmo.reach.reaches`): ``point`` (mm, plate frame) is the hull vertex whose
    motion gives the part's point play, ``motion`` (mm) that vertex's displacement, and
    ``turn`` (rad, counter-clockwise) the part's rotation in the same motion. First order:
    a point ``x`` of the part moves by ``motion + turn * k x (x - point)``."""

    point: tuple[float, float]
    motion: tuple[float, float]
    turn: float

    def displaced(self, points: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """``(k, 2)`` mm: ``points`` of the part moved rigidly by this motion magnified
        ``scale`` times (turned by ``scale * turn`` about :attr:`point`, which moves by
        ``scale * motion``): what a drawing shows."""
        turned = Pose(theta=scale * self.turn).apply(np.asarray(points, dtype=float) - self.point)
        return turned + self.point + scale * np.asarray(self.motion)

    def to_dict(self) -> dict[str, Any]:
        return {"worst_point_mm": list(self.point), "worst_motion_mm": list(self.motion),
                "worst_turn_deg": math.degrees(self.turn)}


_NO_REACH = {"worst_point_mm": None, "worst_motion_mm": None, "worst_turn_deg": None}


@dataclass(frozen=True)
class SearchStats:
    """What the arrangement search did: ``candidates`` generated, ``evaluated`` scored,
    ``budget`` and ``spent`` in work units (simplex iterations, and 30 a vertex laid: the
    unit of ``--budget``), ``used_s`` seconds
    (reported, never decisive), ``exhausted`` (every candidate the moves make was tried),
    the ``best`` recipe, and ``time_capped``: the safety clock stopped work, so this plan
    may differ on a faster machine. The counts are summed over the search's ``lanes``
    (:mod:`sgmo.lanes`; the greedy they share counted once; ``budget`` is each lane's), and
    ``lane`` is the one whose arrangement won."""

    candidates: int
    evaluated: int
    budget: int
    spent: int
    used_s: float
    exhausted: bool
    best: str
    time_capped: bool = False
    lanes: int = 1
    lane: int = 0

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class Plan:
    """Everything the planner decided and proved for one object set.

    ``paper_fingers`` is what the paper's Algorithm 3 places on the same arrangement (each
    part held with its neighbours fixed), and ``paper_immobilized`` what the whole-set test
    says of that grasp.

    ``immobilized`` comes only from :func:`sgmo.immobility.check_immobility` on the final
    contacts and fingers. ``quality`` maps ids to the inscribed-ball radius (torque divided
    by ``torque_length``); ``play`` maps ids to (translation mm, rotation rad) under
    ``clearance``; ``slip_margin`` (mm) is the least distance that any contact (a pin's,
    or two parts') keeps from losing its place when the parts shift within that play; the
    planner keeps it above ``corner_allowance`` (mm, the printed corners' rounding), or
    says it failed to.
    ``free_motion`` maps ids to a unit twist ``(vx, vy, w * L)`` when the set
    is not immobilised. ``point_play`` maps ids to how far any point of the part can move
    within the play (mm), and ``reach`` to the motion that realises it (:class:`Reach`;
    ``None`` where the part is not held or it was not computed).
    """

    name: str
    objects: tuple[PlacedObject, ...]
    contacts: tuple[ContactRecord, ...]
    fingers: tuple[FingerRecord, ...]
    finger_radius: float
    clearance: float
    immobilized: bool
    proven_minimal: bool
    lower_bound: int
    paper_fingers: int
    paper_immobilized: bool
    rank: int
    dof: int
    margin: float
    torque_length: float
    quality: dict[str, float]
    play: dict[str, tuple[float, float]]
    slip_margin: float
    corner_allowance: float
    free_motion: dict[str, tuple[float, float, float]] | None
    search: SearchStats
    plan_s: float
    graph_edges: tuple[tuple[str, str, tuple[str, ...]], ...] = field(default=())
    fit_tolerance: float = 0.0
    largest_gap: float = 0.0
    reinforced: int = 0
    unheld: dict[str, str] = field(default_factory=dict)
    not_computed: tuple[str, ...] = ()
    point_play: dict[str, float] = field(default_factory=dict)
    max_play_limit: float = math.inf
    reach: dict[str, Reach | None] = field(default_factory=dict)
    #: Parts drawn as circles coarser than the fit tolerance, by id: how far (mm) each
    #: strays from its circle and the fit tolerance at which it is one
    #: (:func:`sgmo.unheld.off_round`); such a part turns on its chords' lever arms.
    coarse: dict[str, tuple[float, float]] = field(default_factory=dict)
    #: Parts that turn a full circle between the pins, by id: why (:mod:`sgmo.turns`);
    #: held to first order, free in truth.
    turns: dict[str, str] = field(default_factory=dict)

    @property
    def min_quality(self) -> float:
        return min(self.quality.values()) if self.quality else 0.0

    @property
    def notch_pins(self) -> int:
        """How many pins sit in a notch, touching two edges."""
        return sum(f.notch is not None for f in self.fingers)

    @property
    def held(self) -> bool:
        """Immobilised (the whole-set test) and every contact keeps its place within the
        play (slip margin above the corner allowance), with no part that no pin can hold
        (:attr:`unheld`): what exit code 0 promises. Where nothing holds, the paper's
        Algorithm 3 points stand in to show why; they may immobilise the set where no pin
        fits (on a 2 mm end cap), and that is no grip."""
        return (not self.unheld and not self.turns and self.immobilized
                and self.slip_margin > self.corner_allowance)

    @property
    def max_point(self) -> float:
        """How far any point of any part can move within the play, mm (an upper bound,
        :meth:`sgmo.problem.FingerProblem.point_play`; ``nan`` if not computed)."""
        return max(self.point_play.values(), default=math.nan)

    @property
    def tight(self) -> bool:
        """Held, and no point moves farther than the play limit asked for (exit 0); held
        but not tight is exit 4."""
        return self.held and not self.max_point > self.max_play_limit

    @property
    def reason(self) -> str:
        """Why the plan is not held, in one line ('' when it is)."""
        if self.held:
            return ""
        if self.unheld or self.turns:
            return "; ".join(f"{pid}: {why}" for pid, why in {**self.unheld,
                                                              **self.turns}.items())
        if self.search.time_capped:
            return "the safety time cap stopped the planning before it found a held plan"
        if not self.immobilized:
            return "the whole-set LP finds a free motion"
        if math.isnan(self.slip_margin):
            return "the slip margins could not be computed"
        return (f"a contact can slip within the play: {self.slip_margin:.2f} mm from its "
                f"corner, the allowance is {self.corner_allowance:g} mm")

    @property
    def max_play(self) -> float:
        """The largest translation play of any part, mm (``inf``: not held)."""
        return max((t for t, _ in self.play.values()), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """The plan.json contract (the ``fixture`` and ``timings`` sections are added by
        whoever builds the fixture and writes the files)."""
        return {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "units": "mm",
            "name": self.name,
            "objects": [o.to_dict() for o in self.objects],
            "contacts": [c.to_dict() for c in self.contacts],
            "contact_graph": [{"a": a, "b": b, "types": list(t)} for a, b, t in self.graph_edges],
            "fingers": [f.to_dict() for f in self.fingers],
            "finger_radius": self.finger_radius,
            "immobilized": self.immobilized,
            "held": self.held,
            "not_held_because": self.reason or None,
            "unheld_parts": dict(self.unheld),
            "turns_freely": dict(self.turns),
            "coarse_circles": {pid: {"round_within_mm": off, "round_at_fit_mm": fit}
                               for pid, (off, fit) in self.coarse.items()},
            "proven_minimal": self.proven_minimal,
            "reinforced_pins": self.reinforced,
            "fit_tolerance_mm": self.fit_tolerance,
            "largest_closed_gap_mm": self.largest_gap,
            "not_computed": list(self.not_computed),
            "lower_bound": self.lower_bound,
            "paper_algorithm3": {"fingers": self.paper_fingers,
                                 "immobilized": self.paper_immobilized},
            "verification": {"method": "whole-set Stiemke LP + rank", "rank": self.rank,
                             "dof": self.dof, "margin": self.margin},
            "quality": {"per_object": dict(self.quality), "min": self.min_quality,
                        "torque_length_mm": self.torque_length},
            "play": {"clearance_mm": self.clearance,
                     "slip_margin_mm": json_number(self.slip_margin),
                     "corner_allowance_mm": self.corner_allowance,
                     "max_point_mm": json_number(self.max_point),
                     "limit_mm": json_number(self.max_play_limit),
                     "within_limit": not self.max_point > self.max_play_limit,
                     "per_object": {
                k: {"translation_mm": json_number(t), "rotation_deg": json_number(math.degrees(r)),
                    "point_mm": json_number(self.point_play.get(k, math.nan)),
                    **_reach_dict(self.reach.get(k))}
                for k, (t, r) in self.play.items()}},
            "free_motion": None if self.free_motion is None else {
                k: {"vx": v[0], "vy": v[1], "w_times_L": v[2]}
                for k, v in self.free_motion.items()},
            "search": self.search.to_dict(),
        }


def _reach_dict(reach: Reach | None) -> dict[str, Any]:
    return dict(_NO_REACH) if reach is None else reach.to_dict()


def json_number(value: float) -> float | None:
    """``value`` for plan.json: JSON has no infinity or NaN, so unbounded or not computed
    is ``null``."""
    return value if math.isfinite(value) else None
