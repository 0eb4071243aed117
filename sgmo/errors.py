"""Typed exceptions of the planner.

Every error a user can cause is an :class:`InputError` (or a subclass) whose message is
one line naming the source, the object and the problem. The CLI catches
:class:`SgmoError` once and prints that line; nothing else in the package catches broadly.
"""

from __future__ import annotations

__all__ = [
    "InfeasibleError",
    "InputError",
    "InvalidPolygonError",
    "SearchLimitError",
    "SgmoError",
    "SolverError",
]


class SgmoError(Exception):
    """Base class of every error the package raises on purpose."""


class InputError(SgmoError):
    """The input (file, object set or option) is unusable.

    Parameters
    ----------
    problem : str
        What is wrong, in words a user understands.
    source : str, optional
        The file or set name the input came from.
    object_id : str, optional
        The id of the offending object, when there is one.
    """

    def __init__(self, problem: str, *, source: str | None = None, object_id: str | None = None):
        self.problem = problem
        self.source = source
        self.object_id = object_id
        where = []
        if source:
            where.append(source)
        if object_id is not None:
            where.append(f"object {object_id!r}")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {problem}" if prefix else problem)


class InvalidPolygonError(InputError):
    """A polygon is degenerate, self-intersecting or otherwise not a simple polygon."""


class InfeasibleError(SgmoError):
    """No placement satisfies the request (e.g. no pin fits, a plate exceeds the bed)."""


class SolverError(SgmoError):
    """An LP/MILP solver returned neither an optimum nor a proof of infeasibility."""


class SearchLimitError(SgmoError):
    """A search ran out of time or iterations before it found a verified answer."""
