"""The branch-and-bound engine (core.solve.boxes): halving keeps the function, corners are
its exact values, the loop stops by the client's rule; the three clients (bounds, property
ranges, offset error) are covered by their own tests."""
import numpy as np

from core.solve import BoxBatch, branch_and_bound
from core.spline import bezier


def _value(rows, box, u, v):
    """Value of scalar Bézier rows (N, k0, k1) on parameter boxes at global (u, v)."""
    s = (u - box[:, 0, 0]) / (box[:, 0, 1] - box[:, 0, 0])
    t = (v - box[:, 1, 0]) / (box[:, 1, 1] - box[:, 1, 0])
    bu = bezier.bernstein(rows.shape[1], s)
    bv = bezier.bernstein(rows.shape[2], t)
    return np.einsum("ni,nij,nj->n", bu, rows, bv)


def test_halving_keeps_the_function_and_the_boxes_tile():
    rng = np.random.default_rng(5)
    rows = rng.normal(size=(3, 4, 3))
    box = np.array([[[0.0, 1.0], [0.0, 2.0]], [[1.0, 3.0], [0.0, 1.0]], [[0.0, 0.5], [1.0, 2.0]]])
    batch = BoxBatch([rows, None], box, [np.arange(3)])
    for axes in (None, np.array([0, 1, 1])):
        kids = batch.halve(axes)
        assert kids.arrays[1] is None
        parent = kids.carried[0]
        areas = np.prod(kids.sides(), axis=1)
        assert np.allclose(np.bincount(parent, areas), np.prod(batch.sides(), axis=1))
        for _ in range(20):
            i = rng.integers(len(kids))
            u = rng.uniform(*kids.box[i, 0])
            v = rng.uniform(*kids.box[i, 1])
            p = parent[i]
            child = _value(kids.arrays[0][i:i + 1], kids.box[i:i + 1], u, v)
            assert np.allclose(child, _value(rows[p:p + 1], box[p:p + 1], u, v), atol=1e-12)


def test_corners_are_exact_values():
    rng = np.random.default_rng(6)
    rows = rng.normal(size=(2, 3, 5))
    box = np.array([[[0.0, 1.0], [0.0, 1.0]], [[2.0, 3.0], [-1.0, 0.0]]])
    batch = BoxBatch([rows], box)
    c = batch.corners(0)
    for corner in range(4):
        for i in range(2):
            u, v = batch.corner_params(i, corner)
            assert np.isclose(c[i, corner], _value(rows[i:i + 1], box[i:i + 1], u, v)[0],
                              atol=1e-14)
    assert np.array_equal(c, bezier.corners(rows))


def test_the_loop_finds_a_minimum_by_hull_pruning():
    """min of (u - 0.3)² on [0, 1]: 0 at 0.3, found by the engine with a client rule."""
    rows = np.array([[0.09, -0.21, 0.49]])   # (u - 0.3)² in the Bernstein basis
    found = {"best": np.inf}

    def assess(batch, fresh, round_):
        c = batch.arrays[0]
        found["best"] = min(found["best"], float(batch.corners(0).min()))
        keep = c.min(axis=1) < found["best"] - 1e-10
        if round_ == 40 or not np.any(keep):
            return None
        return keep, None

    branch_and_bound(BoxBatch([rows], np.array([[[0.0, 1.0]]])), assess)
    assert 0.0 <= found["best"] < 1e-9
