"""Property surfaces against OpenCASCADE (cadquery-ocp), a test-only oracle.

The same NURBS goes to ``Geom_BSplineSurface`` (poles, weights, distinct knots,
multiplicities) and ``GeomLProp_SLProps`` evaluates curvatures and derivatives point by
point. OCCT 8.0.1 returns the previous point's curvature unless ``IsCurvatureDefined()`` is
called after ``SetParameters``, so every query calls it first.
"""
import numpy as np
import pytest

OCP = pytest.importorskip("OCP")
from core import samples  # noqa: E402
from core import analysis as P  # noqa: E402
from tests.helpers import random_splines  # noqa: E402
from tests.helpers.occ import occ_slprops  # noqa: E402

RNG_SEED = 20261213


def occt_props(s, uv):
    """Per point: K, H, kmax, kmin, normal (3), D1U, D1V, D2U, D2V, DUV (3 each)."""
    props = occ_slprops(s)
    out = []
    for u, v in uv:
        props.SetParameters(float(u), float(v))
        assert props.IsCurvatureDefined()  # also refreshes the curvature (OCCT 8.0.1)
        n = props.Normal()
        vecs = [props.D1U(), props.D1V(), props.D2U(), props.D2V(), props.DUV()]
        out.append([props.GaussianCurvature(), props.MeanCurvature(), props.MaxCurvature(),
                    props.MinCurvature(), n.X(), n.Y(), n.Z()]
                   + [c for vec in vecs for c in (vec.X(), vec.Y(), vec.Z())])
    a = np.array(out)
    return dict(K=a[:, 0], H=a[:, 1], kmax=a[:, 2], kmin=a[:, 3], n=a[:, 4:7], Su=a[:, 7:10],
                Sv=a[:, 10:13], Suu=a[:, 13:16], Svv=a[:, 16:19], Suv=a[:, 19:22])


def random_surface(rng, rational, orders=(4, 4), shape=(6, 7)):
    return random_splines.random_surface(rng, orders, shape, rational, knot_range=(0.05, 0.95),
                                         jitter=0.1, height=0.5, weight_range=(0.4, 2.5))


def rel(a, b, scale=None):
    scale = np.max(np.abs(b)) if scale is None else scale
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(scale, 1e-300))


def ours(s, pid, uv, **kw):
    values, undefined = P.build(pid, s, **kw).evaluate(uv[:, 0], uv[:, 1])
    assert not undefined.any()
    return values


SURFACES = [("rational bicubic", 0, True, (4, 4)), ("rational bicubic", 1, True, (4, 4)),
            ("rational biquadratic-quartic", 2, True, (3, 5)),
            ("polynomial bicubic", 3, False, (4, 4))]


@pytest.mark.parametrize("name,seed,rational,orders", SURFACES)
def test_curvatures_agree_with_occt(name, seed, rational, orders):
    rng = np.random.default_rng(RNG_SEED + seed)
    s = random_surface(rng, rational, orders)
    uv = rng.uniform(0.0, 1.0, size=(200, 2))
    ref = occt_props(s, uv)
    K = ours(s, "GAUSSIAN", uv)
    H = ours(s, "MEAN", uv)
    assert rel(K, ref["K"]) < 1e-9
    assert rel(H, ref["H"]) < 1e-9
    # principal curvatures from our H and K; max |κ| directly
    disc = np.sqrt(np.maximum(H * H - K, 0.0))
    kscale = np.max(np.abs([ref["kmax"], ref["kmin"]]))
    assert rel(H + disc, ref["kmax"], kscale) < 1e-7
    assert rel(H - disc, ref["kmin"], kscale) < 1e-7
    maxk = ours(s, "MAX_CURVATURE", uv)
    assert rel(maxk, np.maximum(np.abs(ref["kmax"]), np.abs(ref["kmin"])), kscale) < 1e-7
    rad = ours(s, "MIN_RADIUS", uv)
    assert rel(1.0 / rad, maxk) < 1e-12
    xi = ours(s, "CURVATURE_BOUND", uv)
    assert rel(xi, ref["kmax"] ** 2 + ref["kmin"] ** 2) < 1e-8
    psi = ours(s, "PSI", uv)
    assert rel(psi, (ref["kmax"] + ref["kmin"]) ** 2) < 1e-8
    phi = ours(s, "PHI", uv)
    assert rel(phi, (ref["kmax"] - ref["kmin"]) ** 2, np.max(psi)) < 1e-8


@pytest.mark.parametrize("name,seed,rational,orders", SURFACES[:2] + SURFACES[3:])
def test_first_order_and_twist_agree_with_occt(name, seed, rational, orders):
    rng = np.random.default_rng(RNG_SEED + 10 + seed)
    s = random_surface(rng, rational, orders)
    uv = rng.uniform(0.0, 1.0, size=(150, 2))
    ref = occt_props(s, uv)
    n = ref["n"]
    Su, Sv, Suu, Svv, Suv = ref["Su"], ref["Sv"], ref["Suu"], ref["Svv"], ref["Suv"]
    ku = np.einsum("ij,ij->i", n, Suu) / np.einsum("ij,ij->i", Su, Su)
    kv = np.einsum("ij,ij->i", n, Svv) / np.einsum("ij,ij->i", Sv, Sv)
    assert rel(ours(s, "NORMAL_CURVATURE_U", uv), ku) < 1e-9
    assert rel(ours(s, "NORMAL_CURVATURE_V", uv), kv) < 1e-9
    l12 = np.einsum("ij,ij->i", n, Suv)
    assert rel(ours(s, "TWIST_NORMAL", uv), l12) < 1e-9
    assert rel(ours(s, "TWIST", uv), np.linalg.norm(Suv, axis=1)) < 1e-9
    assert rel(ours(s, "TWIST_TANGENT", uv),
               np.linalg.norm(Suv - l12[:, None] * n, axis=1), np.max(np.abs(Suv))) < 1e-9
    assert rel(ours(s, "SPEED", uv), np.sqrt((Su ** 2).sum(1) + (Sv ** 2).sum(1))) < 1e-12
    up = np.array([0.3, -0.2, 0.9])
    up /= np.linalg.norm(up)
    slope = np.degrees(np.arccos(np.clip(np.abs(n @ up), 0.0, 1.0)))
    assert np.max(np.abs(ours(s, "STEEPNESS", uv, up=up) - slope)) < 1e-6


def test_wavy_sample_grid_against_occt():
    """The bundled 10×10 bicubic, on a tensor grid (the live path)."""
    s = samples.wavy_surface()
    us, vs = np.linspace(0, 1, 13), np.linspace(0, 1, 11)
    U, V = np.meshgrid(us, vs, indexing="ij")
    ref = occt_props(s, np.column_stack([U.ravel(), V.ravel()]))
    for pid, key in (("GAUSSIAN", "K"), ("MEAN", "H")):
        vals, und = P.build(pid, s).evaluate_grid(us, vs)
        assert not und.any()
        assert rel(vals.ravel(), ref[key]) < 1e-10, pid
