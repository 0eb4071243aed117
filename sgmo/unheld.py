"""Why a part no pin can hold cannot be held: the reason a plan names for each such part
(:func:`unheld_reasons`)."""

from __future__ import annotations

import math

import numpy as np

from .candidates import Holes
from .effort import SafetyClock
from .errors import InfeasibleError, SearchLimitError, SolverError
from .evaluation import evaluate
from .fingers import minimum_fingers
from .geometry import ROUND_VERTICES, Polygon, Pose
from .objectset import ObjectSet
from .options import PlanOptions
from .problem import FingerProblem
from .tolerance import Tolerances

__all__ = ["circle_fit", "off_round", "unheld_reasons"]


def off_round(outline: Polygon, fit: float) -> float | None:
    """How far (mm) a many-vertex outline strays from the circle about its centroid, where
    it is nearly round (within :data:`_NEARLY_ROUND` of its radius) but not within the
    fit tolerance ``fit`` (mm, :meth:`Polygon.is_round`): a disc written with coarsely
    rounded coordinates. ``None`` for any other outline."""
    if len(outline) < ROUND_VERTICES:
        return None
    r = np.linalg.norm(outline.vertices - outline.centroid, axis=1)
    off = 0.5 * float(r.max() - r.min())
    return off if fit < off <= _NEARLY_ROUND * float(r.mean()) else None


#: An outline whose radius varies by at most this share is a circle drawn coarsely (a
#: 48-gon of 23 mm radius rounded to 0.1 mm: 0.06 mm, 0.25 %), not a polygon.
_NEARLY_ROUND = 0.02


def circle_fit(off: float) -> float:
    """The fit tolerance (mm) at which an outline :func:`off_round` by ``off`` is a
    circle: ``off`` rounded up to 1, 2 or 5 times a power of ten."""
    step = 10.0 ** math.floor(math.log10(off))
    return next(m * step for m in (1, 2, 5, 10) if m * step >= off)


def _holds_to_first_order(problem: FingerProblem, options: PlanOptions) -> bool:
    """Whether some choice of pins immobilises the problem's set when slipping off a
    corner within the play is not asked about (the reason :func:`unheld_reasons` gives)."""
    try:
        minimum_fingers(problem, nodes=options.nodes, seed=options.seed)
    except (InfeasibleError, SearchLimitError, SolverError):
        return False
    return True


def _no_stretch(poly: Polygon, options: PlanOptions) -> str:
    """Why a part has no stretch a pin fits on: its edges are too short for the pin, or
    where one is long enough, its own outline comes within the pin's reach (a star's
    spikes 4 mm apart at the tips take no 5 mm pin between them, along 15 mm edges)."""
    pin = f"{2 * options.finger_radius:g} mm pin ({options.end_margin:g} mm from each corner)"
    if np.max(poly.edge_lengths) <= 2 * options.end_margin:
        return f"no edge is long enough for a {pin}"
    return (f"no {pin} fits against an edge: beside each edge long enough for one, the "
            "outline comes back within the pin's reach (spikes or slots narrower than it)")


def unheld_reasons(object_set: ObjectSet, parts: list[Polygon], holes: Holes, tol: Tolerances,
                   options: PlanOptions, clock: SafetyClock) -> dict[str, str]:
    """Why each part of ``object_set`` that no choice of pins holds on its own cannot be
    held, by id, in one line each (parts held alone are left out, but for a disc drawn
    coarser than the fit tolerance that is held only looser than the play limit).
    ``parts`` are their fitted outlines and ``holes`` their holes, in their own frames
    (mm); ``tol`` the whole set's tolerances. Each part alone is planned as a set
    (:func:`evaluate`), then told apart: no stretch a pin fits; a disc written coarser
    than the fit tolerance (with the fit at which it is a circle); a circle whose holes
    take no pin that stops its turn (a pulley's keyway narrower than the pin); pins that
    hold it only with a contact that slips off a corner within the play; or no choice of
    pins that stops every motion. Once the safety ``clock`` has run out, no more parts are told
    apart (an answer it cut short says nothing of the part)."""
    out = {}
    for part, poly, rings in zip(object_set.parts, parts, holes, strict=True):
        alone = evaluate([poly], [Pose()], tol, options, clock=clock, holes=[rings])
        if clock.expired():
            # stopped by the safety cap, not by the part: it is not known to be unholdable
            # (a 40 mm L under --time-cap 0.01 was named "its edges are too short")
            break
        off = off_round(poly, options.fit)
        # a disc drawn coarsely is held to first order by its chords' lever arms, but turns
        # far beyond the play limit (a 96-gon rounded to 0.01 mm at 0.5 mm: 20 mm)
        if alone.solution is not None and (alone.solution.within or off is None):
            continue
        stretches = len(alone.problem.segments)
        if stretches == 0:
            out[part.id] = _no_stretch(poly, options)
        elif off is not None:
            out[part.id] = (f"its outline is a circle only within {off:.2g} mm, more than "
                            f"the fit tolerance ({options.fit:g} mm), and its short edges "
                            "cannot stop it turning: at a fit tolerance of "
                            f"{circle_fit(off):g} mm it is held as a circle, up to its turn")
        elif rings and poly.is_round(options.fit):
            # a circle's pins push through its centre (sgmo.candidates): only a pin in a
            # hole or a keyway off the centre can stop its turn
            out[part.id] = ("its outline is a circle, which pins around it cannot stop "
                            f"turning, and no {2 * options.finger_radius:g} mm pin in its "
                            "holes does: a thinner pin (--pin-diameter) may fit where one "
                            "would")
        elif _holds_to_first_order(alone.problem, options):
            out[part.id] = (f"pins on its {stretches} free stretches hold it only with some "
                            f"contact closer than {options.corner_allowance:g} mm to its "
                            "corner within the play: its edges are too short for the pins")
        else:
            out[part.id] = (f"no choice of pins on its {stretches} free stretches stops "
                            "every motion: too few edges long enough for a pin")
    return out
