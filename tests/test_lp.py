"""The LP layer's own pieces (sgmo.lp, sgmo.quality): the sparse rows handed to HiGHS and
the hull of a body's wrenches, each against scipy's, which the planner no longer imports."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix, csr_matrix, vstack

from sgmo.lp import SparseRows, _rows
from sgmo.quality import _qhull_radius, inscribed_radius


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(1, 7), st.integers(0, 2**32 - 1))
def test_sparse_rows_are_scipy_s_canonical_csr(m, n, seed):
    """Stacked blocks, dense and by entries (repeated entries and explicit zeros among
    them), give HiGHS the arrays that scipy's ``vstack`` and ``csr_matrix`` gave."""
    rng = np.random.default_rng(seed)
    dense = np.where(rng.random((m, n)) < 0.5, rng.normal(size=(m, n)), 0.0)
    count = int(rng.integers(0, 2 * m * n + 1))
    rows, cols = rng.integers(0, m, count), rng.integers(0, n, count)
    values = np.where(rng.random(count) < 0.2, 0.0, rng.normal(size=count))
    ours = _rows(SparseRows.stacked([dense, SparseRows((m, n), rows, cols, values), dense]))
    theirs = csr_matrix(vstack([csr_matrix(dense), coo_matrix((values, (rows, cols)),
                                                              shape=(m, n)),
                                csr_matrix(dense)]))
    np.testing.assert_array_equal(ours[0], theirs.indptr[:-1])
    np.testing.assert_array_equal(ours[1], theirs.indices)
    np.testing.assert_allclose(ours[2], theirs.data, rtol=1e-15, atol=0)


def test_a_cube_s_corners_hold_the_unit_ball():
    """Closed form: the corners of [-1, 1]^3 (six facets of four coplanar corners each)
    hold the ball of radius 1; moved 2 along x, the origin is 1 outside."""
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    assert inscribed_radius(corners) == pytest.approx(1.0, abs=1e-12)
    assert inscribed_radius(corners + np.array([2.0, 0.0, 0.0])) == pytest.approx(-1.0, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(4, 32), st.integers(0, 2**32 - 1), st.booleans())
def test_the_enumerated_hull_is_qhull_s(k, seed, grid):
    """On random wrenches, some on a coarse grid (many coplanar and repeated), the signed
    radius by enumeration is Qhull's."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(k, 3)) + rng.normal(scale=0.5, size=3)
    if grid:
        w = np.round(w * 2.0) / 2.0
    if np.linalg.matrix_rank(w - w.mean(axis=0)) < 3:
        return
    assert inscribed_radius(w) == pytest.approx(_qhull_radius(w), abs=1e-9)
