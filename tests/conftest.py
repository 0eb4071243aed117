"""Shared helpers: build placed polygons and their finger problems directly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import settings

from sgmo.evaluation import finger_problem
from sgmo.geometry import Polygon, Pose, clean_vertices
from sgmo.planner import PlanOptions
from sgmo.tolerance import Tolerances

# Property tests draw the same examples on every machine and every run: a suite that
# passes on one clone and fails on the next for a freshly drawn example is no gate. A
# local search for new examples: pytest --hypothesis-profile explore
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")


def polygon(points, *, tol: float = 1e-9) -> Polygon:
    return Polygon(clean_vertices(np.asarray(points, dtype=float), distance_tol=tol))


def square(side: float = 10.0, x: float = 0.0, y: float = 0.0) -> Polygon:
    return polygon([[0, 0], [side, 0], [side, side], [0, side]]).moved(Pose(x, y))


def independently_immobilised(a: np.ndarray) -> bool:
    """Written apart from sgmo.immobility: no twist in the unit box keeps every row >= 0
    while moving (maximise the sum of the rows, then check no null-space twist)."""
    from scipy.optimize import linprog

    res = linprog(-a.sum(axis=0), A_ub=-a, b_ub=np.zeros(len(a)),
                  bounds=[(-1, 1)] * a.shape[1], method="highs")
    sv = np.linalg.svd(a, compute_uv=False)
    return bool(-res.fun < 1e-7 and sv.min() > 1e-9 * sv.max() and len(sv) == a.shape[1])


def problem_of(polys, options: PlanOptions | None = None):
    """(contacts, FingerProblem, tolerances) of placed polygons."""
    tol = Tolerances.for_polygons([p.vertices for p in polys])
    contacts, problem = finger_problem(polys, tol, options or PlanOptions())
    return contacts, problem, tol


@pytest.fixture(scope="session", autouse=True)
def _outputs_imported():
    """The output worker's imports (matplotlib, manifold3d: about a second of CPU)
    made once in each test process, and its fonts loaded (fixtures.report.warm_up).
    Every in-process CLI run forks its output worker from here (cli._output_worker), so the
    suite's 150-odd runs neither import them again nor load the fonts in each writer (0.25
    s a run on the 16 paper sets); what a fresh process imports, and when, is tested in
    subprocesses (tests/test_cli.py)."""
    from cli import _import_outputs

    _import_outputs()


@pytest.fixture(scope="session")
def default_plan():
    """The plan of the built-in default set, made once per test session."""
    from sgmo.planner import plan_object_set
    from sgmo.sets import DEFAULT_SET, builtin_set

    return plan_object_set(builtin_set(DEFAULT_SET), options=PlanOptions())


@pytest.fixture(scope="session")
def default_fixture(default_plan):
    from fixtures import build_fixture

    return build_fixture(default_plan)


@pytest.fixture(scope="session")
def fewest_plan():
    """The default set's plan for the paper's objective, the fewest pins however loose
    (``--max-play inf``): every pin of it is needed to hold the set."""
    from sgmo.planner import plan_object_set
    from sgmo.sets import DEFAULT_SET, builtin_set

    return plan_object_set(builtin_set(DEFAULT_SET), options=PlanOptions(max_play=math.inf))


@pytest.fixture(scope="session")
def fewest_fixture(fewest_plan):
    from fixtures import build_fixture

    return build_fixture(fewest_plan)
