"""Built-in object sets: the paper's test sets (Figs. 5-6 and the experiments, Figs. 8-9).

Regular polygons have circumradius 20 mm, one vertex on +x, as in the paper's code.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import InputError
from .objectset import ObjectSet

__all__ = ["DEFAULT_SET", "builtin_set", "builtin_set_names"]

#: The paper's experiment (Fig. 8): six equilateral triangles.
DEFAULT_SET = "6-triangles"

_CIRCUMRADIUS_MM = 20.0
_COUNTS = (2, 3, 4, 5, 6, 10, 20)


def _regular(sides: int) -> np.ndarray:
    angles = 2.0 * np.pi * np.arange(sides) / sides
    return _CIRCUMRADIUS_MM * np.column_stack([np.cos(angles), np.sin(angles)])


def _copies(name: str, stem: str, outline: np.ndarray, count: int, note: str) -> ObjectSet:
    s = ObjectSet.from_vertices(name, {f"{stem}-{k + 1}": outline for k in range(count)})
    return ObjectSet(name=s.name, parts=s.parts, note=note)


def _fig5e() -> ObjectSet:
    apex = np.deg2rad(30.0)
    iso = np.array([[0.0, 0.0], [30.0 * np.cos(apex), 30.0 * np.sin(apex)], [30.0, 0.0]])
    notched = np.array([[0, 0], [30, 30], [25, -5], [-25, -10], [-30, 30]], dtype=float)
    outlines = {"concave": notched, "iso-1": iso, "iso-2": iso, "iso-3": iso}
    s = ObjectSet.from_vertices("fig5e-three-isosceles-and-concave", outlines)
    note = ("three 30-degree isosceles triangles and a pentagon with a 90-degree notch "
            "(paper Figs. 5e and 9)")
    return ObjectSet(name=s.name, parts=s.parts, note=note)


def _catalogue() -> dict[str, Callable[[], ObjectSet]]:
    sets = {}
    for sides, stem in ((3, "triangle"), (4, "square")):
        for count in _COUNTS:
            name = f"{count}-{stem}s"
            note = f"{count} regular {stem}s of circumradius 20 mm (paper Figs. 5-6)"
            sets[name] = (lambda n=name, st=stem, si=sides, c=count, no=note:
                          _copies(n, st, _regular(si), c, no))
    sets["three-hexagons"] = lambda: _copies(
        "three-hexagons", "hex", _regular(6), 3, "three regular hexagons of circumradius 20 mm")
    sets["fig5e-three-isosceles-and-concave"] = _fig5e
    return sets


def builtin_set_names() -> list[str]:
    """Names of the built-in sets, in a stable order."""
    return list(_catalogue())


def builtin_set(name: str) -> ObjectSet:
    """The built-in set ``name``.

    Raises
    ------
    InputError
        For an unknown name (the message lists the known ones).
    """
    sets = _catalogue()
    if name not in sets:
        raise InputError(f"no built-in set {name!r}; known: {', '.join(sets)}")
    return sets[name]()
