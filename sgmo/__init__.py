"""sgmo: simultaneous grasping of multiple objects (Ovcharik & Shapiro), made exact.

Input an :class:`ObjectSet`; :func:`plan_object_set` returns a :class:`Plan` whose
``immobilized`` flag is proven by the whole-set LP (:mod:`sgmo.immobility`).

The names below are imported on first use (PEP 562), as scipy's are: reading an input
needs numpy and shapely only, and the planner's HiGHS is imported once the CLI has
started the process that writes the files, which imports its own beside them (manifold3d,
matplotlib).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .errors import (
        InfeasibleError,
        InputError,
        InvalidPolygonError,
        SearchLimitError,
        SgmoError,
        SolverError,
    )
    from .objectset import ObjectSet, Part, load_object_set, parse_object_set
    from .options import PlanOptions
    from .plan import Plan
    from .planner import plan_object_set
    from .sets import DEFAULT_SET, builtin_set, builtin_set_names

#: Each public name and the module that defines it.
_HOME = {
    "DEFAULT_SET": "sets", "InfeasibleError": "errors", "InputError": "errors",
    "InvalidPolygonError": "errors", "ObjectSet": "objectset", "Part": "objectset",
    "Plan": "plan", "PlanOptions": "options", "SearchLimitError": "errors",
    "SgmoError": "errors", "SolverError": "errors", "builtin_set": "sets",
    "builtin_set_names": "sets", "load_object_set": "objectset",
    "parse_object_set": "objectset", "plan_object_set": "planner",
}

__all__ = [
    "DEFAULT_SET",
    "InfeasibleError",
    "InputError",
    "InvalidPolygonError",
    "ObjectSet",
    "Part",
    "Plan",
    "PlanOptions",
    "SearchLimitError",
    "SgmoError",
    "SolverError",
    "builtin_set",
    "builtin_set_names",
    "load_object_set",
    "parse_object_set",
    "plan_object_set",
]


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'sgmo' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    globals()[name] = value  # once: the next lookup is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
