"""sgmo: simultaneous grasping of multiple objects (Ovcharik & Shapiro), made exact.

Input an :class:`ObjectSet`; :func:`plan_object_set` returns a :class:`Plan` whose
``immobilized`` flag is proven by the whole-set LP (:mod:`sgmo.immobility`).
"""

from .errors import (
    InfeasibleError,
    InputError,
    InvalidPolygonError,
    SearchLimitError,
    SgmoError,
    SolverError,
)
from .objectset import ObjectSet, Part, load_object_set, parse_object_set
from .plan import Plan
from .planner import PlanOptions, plan_object_set
from .sets import DEFAULT_SET, builtin_set, builtin_set_names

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
