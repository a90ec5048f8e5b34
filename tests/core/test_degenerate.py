"""Degenerate surfaces (the normal vanishes identically) are a case of the analysis, not
an exception: every property built on the normal is undefined everywhere, its range is
undefined, and ``exact`` refuses with the reason; speed and twist stay defined."""
import numpy as np
import pytest

from core.analysis import PROPERTIES, build, fundamental_forms
from core.spline import Spline, basis

K4 = basis.uniform_knots(0.0, 1.0, 4, 4)
U = np.linspace(0.0, 1.0, 4)


def _surface(xyz, weights=None):
    if weights is None:
        return Spline([K4, K4], xyz)
    hom = np.concatenate([xyz * weights[..., None], weights[..., None]], axis=-1)
    return Spline([K4, K4], hom, rational=True)


DEGENERATE = {
    "equal": (np.ones((4, 4, 3)), "all control points coincide"),
    "collinear": ((U[:, None] + U[None, :])[..., None] * np.array([1.0, 0.5, 0.25]),
                  "vanishes identically"),
    "duplicated rows": (np.stack([U[:, None] + 0 * U, 0 * U[:, None] + 0 * U,
                                  np.zeros((4, 4))], -1), "vanishes identically"),
    "float32 collinear": ((np.random.default_rng(3).random((4, 4))[..., None]
                           * np.array([0.3, 0.7, 0.1])).astype(np.float32).astype(float),
                          "vanishes identically"),
}
NO_NORMAL = ("SPEED", "TWIST")


@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("rational", [False, True])
def test_every_property_is_undefined_on_a_degenerate_surface(case, rational):
    xyz, reason = DEGENERATE[case]
    weights = np.linspace(0.5, 2.0, 16).reshape(4, 4) if rational else None
    surface = _surface(xyz, weights)
    assert reason in fundamental_forms(surface).degenerate
    us = vs = np.linspace(0.0, 1.0, 7)
    for pid in PROPERTIES:
        prop = build(pid, surface)
        values, undefined = prop.evaluate_grid(us, vs)
        rng = prop.true_range(1e-3)
        if pid in NO_NORMAL:
            assert prop.degenerate is None and not undefined.any(), pid
            assert np.isfinite(rng.lo) and np.isfinite(rng.hi) and rng.lo <= rng.hi, pid
            continue
        assert reason in prop.degenerate, pid
        assert undefined.all(), pid
        assert rng.method == "undefined" and np.isnan(rng.lo) and np.isnan(rng.hi), pid
        assert not rng.bounded and rng.excluded_fraction == 1.0, pid
        with pytest.raises(ValueError, match="undefined on a degenerate surface"):
            prop.exact


def test_speed_of_coincident_points_is_zero():
    prop = build("SPEED", _surface(np.ones((4, 4, 3))))
    lo, hi = prop.true_range(1e-3)
    assert lo == hi == 0.0


@pytest.mark.parametrize("scale", [(1e3, 1e-3), (1e-6, 1e-6), (1e6, 1e6)])
def test_thin_and_scaled_surfaces_are_not_degenerate(scale):
    """A 1 km x 1 mm strip, and the unit saddle at 1e-6 and 1e6: sin of the angle between
    S_u and S_v is what counts, not the size."""
    x, y = np.meshgrid(U, U, indexing="ij")
    xyz = np.stack([scale[0] * x, scale[1] * y, 0.1 * min(scale) * x * y], axis=-1)
    surface = _surface(xyz)
    assert fundamental_forms(surface).degenerate is None
    _, undefined = build("GAUSSIAN", surface).evaluate_grid(U, U)
    assert not undefined.any()


def test_tiny_coordinates_are_named():
    x, y = np.meshgrid(U, U, indexing="ij")
    xyz = 1e-160 * np.stack([x, y, x * y], axis=-1)
    assert "underflows" in fundamental_forms(_surface(xyz)).degenerate
