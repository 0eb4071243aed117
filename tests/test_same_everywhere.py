"""The same plan on any machine: nothing a plan depends on may follow the processor.

numpy picks SIMD versions of its functions by the processor it finds (``np.arctan2`` has an
AVX-512 one whose last bits differ from the C library's in 8 % of values), and OpenBLAS a
kernel for every product; the last bits decide where the simplex goes, how much work the
search counts, and so which arrangement it keeps. Before sgmo.geometry's rule (elementwise
numpy and :mod:`math` only), 20 triangles at ``inf`` gave 12 pins on this AVX-512 machine
and 13 on an AVX2 one. Here each run is a fresh interpreter told to use fewer of this
processor's features, as an older machine would; where the processor lacks them the
settings change nothing and the runs are the same machine twice.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .verify import without_timings

REPO = Path(__file__).resolve().parent.parent

#: How an older x86 machine computes: numpy at its baseline (SSE4.2, no AVX2 or AVX-512
#: versions) and OpenBLAS's generic kernels. Unknown names are ignored elsewhere.
OLDER = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
         "OPENBLAS_CORETYPE": "Prescott"}

_PLAN = """
import json, math, sys
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.sets import builtin_set
plan = plan_object_set(builtin_set(sys.argv[1]), options=PlanOptions(max_play=math.inf),
                       jobs=1)
print(json.dumps(plan.to_dict()))
"""


def _plan_elsewhere(name: str, env: dict[str, str]) -> dict:
    run = subprocess.run([sys.executable, "-c", _PLAN, name], cwd=REPO, check=True,
                         capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(REPO), **env})
    return without_timings(json.loads(run.stdout))


@pytest.mark.parametrize("name", ["20-triangles", "6-triangles"])
def test_a_plan_is_the_same_bit_for_bit_on_an_older_processor(name):
    here, older = _plan_elsewhere(name, {}), _plan_elsewhere(name, OLDER)
    assert here["search"]["spent"] == older["search"]["spent"]
    assert here == older
