"""Fixture build time: a plate with 50 pins and 20 engraved part outlines (target < 1 s).

    python benchmarks/fixture.py
"""

from __future__ import annotations

import time

import numpy as np

from fixtures import FixtureOptions, build_fixture
from sgmo.plan import FingerRecord, PlacedObject, Plan, SearchStats


def _grid_plan(rows: int = 4, cols: int = 5, pins: int = 50) -> Plan:
    """20 squares of 30 mm on a 45 mm grid, pins spread over their outer edges."""
    square = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 30.0], [0.0, 30.0]])
    normals = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])
    objects, fingers = [], []
    for k in range(rows * cols):
        x, y = 45.0 * (k % cols), 45.0 * (k // cols)
        v = square + np.array([x, y])
        objects.append(PlacedObject(f"sq{k + 1}", x, y, 0.0, 10.0, tuple(map(tuple, v)),
                                    tuple(map(tuple, square))))
    for j in range(pins):
        k, edge = j % len(objects), (j // len(objects)) % 4
        v = np.asarray(objects[k].vertices)
        point = v[edge] + (0.3 + 0.2 * (j // (4 * len(objects)))) * (v[(edge + 1) % 4] - v[edge])
        fingers.append(FingerRecord(objects[k].id, edge, 0.3, tuple(point), tuple(normals[edge]),
                                    None))
    return Plan(name="grid", objects=tuple(objects), contacts=(), fingers=tuple(fingers),
                finger_radius=2.5, clearance=0.2, immobilized=False, proven_minimal=False,
                lower_bound=0, paper_fingers=0, paper_immobilized=False, rank=0,
                dof=3 * len(objects), margin=0.0,
                torque_length=42.4, quality={}, play={}, slip_margin=float("inf"),
                corner_allowance=0.4, free_motion=None,
                search=SearchStats(0, 0, 0, 0, 0.0, True, "-"), plan_s=0.0)


def main() -> None:
    plan = _grid_plan()
    print(f"{'case':34s} {'pins':>4s} {'outlines':>8s} {'build s':>8s} {'plate mm3':>10s}")
    for label, opts in [("engraved outlines and ids", FixtureOptions(bed=(400.0, 400.0))),
                        ("no engraving", FixtureOptions(bed=(400.0, 400.0), engrave=False))]:
        best = float("inf")
        for _ in range(3):
            t = time.perf_counter()
            fx = build_fixture(plan, options=opts)
            best = min(best, time.perf_counter() - t)
        print(f"{label:34s} {len(fx.pins):4d} {len(plan.objects):8d} {best:8.3f} "
              f"{fx.plate.volume:10.0f}")


if __name__ == "__main__":
    main()
