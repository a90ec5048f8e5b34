"""Benchmark of the spline algebra (core/algebra.py, core/bezier.py): median times.

Surface: bicubic 8 x 8 control points (uniform knots, 5 x 5 Bezier patches), as in the
targets measured with the author's C library (IRIT 11, gcc -O3) on this machine. Every
property is timed from the surface S itself (derivatives, n^, ... included):

    n^ = S_u x S_v, l^_ij = <S_ij, n^>, |L^| = l^11 l^22 - l^12^2, g_ij = <S_i, S_j>,
    |G| = g11 g22 - g12^2 = ||n^||^2, K = |L^| / (||n^||^2 |G|) (rational scalar),
    xi = k1^2 + k2^2 = 4H^2 - 2K = (H~^2 - 2 |G| |L^|) / (|G|^2 ||n^||^2) (eq. 4.14) with
    H~ = g11 l^22 + l^11 g22 - 2 g12 l^12, and n_z^2 / ||n^||^2;
    composition S(u(t), v(t)) of a cubic 6-point uv-curve crossing the knot lines.

"warm" = knot plans cached (repeated structure, like IRIT's cached alpha matrices);
"cold" = ``core.algebra.clear_caches()`` before each timed call (untimed): every cached
knot plan of core.algebra (products, sums, elevation, composition: knot structure,
extraction, reduction) and every degree table of core.spline.bezier (split, power,
product and composition matrices) dropped, only the binomial rows kept; the first call
after it builds them all again. ``minimal`` = minimal knot vectors (2.1.3),
``bezier`` = ``minimal=False`` (C0 Bezier-form results, what IRIT's fast path returns).
Also: products by interpolation at Greville nodes (the alternative of 2.1.3, for the
method choice) and bspy (pure-Python peer, polynomial only) when it is installed.

Usage: python bench/bench_algebra.py [--repeat N]
"""
import argparse
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core import Spline, basis  # noqa: E402
from core import algebra as A  # noqa: E402
from bench._common import versus  # noqa: E402

TARGETS_MS = {  # IRIT 11 on this machine (anchors.md)
    "|L^| numerator": 1.94,
    "K": 2.22,
    "k1^2 + k2^2": 5.17,
    "n_z^2 / ||n^||^2": 0.74,
    "compose cubic uv-curve": 0.18,
}


def surface():
    rng = np.random.default_rng(7)
    knots = basis.uniform_knots(0.0, 1.0, 4, 8)
    g = basis.greville(knots, 4)
    x, y = np.meshgrid(g, g, indexing="ij")
    z = 0.3 * np.sin(3 * x) * np.cos(2 * y) + 0.05 * rng.normal(size=x.shape)
    return Spline([knots, knots], np.stack([x, y, z], axis=-1))


def uv_curve():
    knots = basis.uniform_knots(0.0, 1.0, 4, 6)
    pts = np.array([[0.05, 0.1], [0.3, 0.9], [0.5, 0.05], [0.7, 0.95], [0.85, 0.2],
                    [0.95, 0.6]])
    return Spline([knots], pts)


# ----------------------------------------------------------------- pipelines
def first(S, minimal):
    su, sv = A.derivative(S, 0), A.derivative(S, 1)
    n = A.cross(su, sv, minimal)
    return su, sv, n


def second(S, su, sv, n, minimal):
    suu, suv, svv = A.derivative(su, 0), A.derivative(su, 1), A.derivative(sv, 1)
    return A.dot(suu, n, minimal), A.dot(suv, n, minimal), A.dot(svv, n, minimal)


def det_l(l11, l12, l22, minimal):
    return A.subtract(A.multiply(l11, l22, minimal), A.multiply(l12, l12, minimal))


def lhat(S, minimal=True):
    su, sv, n = first(S, minimal)
    return det_l(*second(S, su, sv, n, minimal), minimal)


def gauss(S, minimal=True):
    su, sv, n = first(S, minimal)
    L = det_l(*second(S, su, sv, n, minimal), minimal)
    nn = A.dot(n, n, minimal)  # ||n^||^2 = |G|
    return A.rational(L, A.multiply(nn, nn, minimal))


def xi(S, minimal=True):
    su, sv, n = first(S, minimal)
    l11, l12, l22 = second(S, su, sv, n, minimal)
    L = det_l(l11, l12, l22, minimal)
    g11, g12, g22 = A.dot(su, su, minimal), A.dot(su, sv, minimal), A.dot(sv, sv, minimal)
    nn = A.dot(n, n, minimal)
    h = A.subtract(A.add(A.multiply(g11, l22, minimal), A.multiply(l11, g22, minimal)),
                   A.scale(A.multiply(g12, l12, minimal), 2.0))
    num = A.subtract(A.multiply(h, h, minimal), A.scale(A.multiply(nn, L, minimal), 2.0))
    den = A.multiply(A.multiply(nn, nn, minimal), nn, minimal)
    return A.rational(num, den)


def steep(S, minimal=True):
    su, sv, n = first(S, minimal)
    nz = n[2]
    return A.rational(A.multiply(nz, nz, minimal), A.dot(n, n, minimal))


def compose(S, C, minimal=True):
    return A.compose(S, C, minimal)


# ----------------------------------------------------------------- alternative
@lru_cache(maxsize=256)
def _collocation(kb, order, nodes_b):
    """Basis matrix of a knot vector at nodes (cached, as the algebra caches its plans)."""
    return basis.basis_matrix(np.frombuffer(kb), order, np.frombuffer(nodes_b))


@lru_cache(maxsize=256)
def _inverse(kb, order):
    knots = np.frombuffer(kb)
    nodes = basis.greville(knots, order)
    return np.linalg.inv(basis.basis_matrix(knots, order, nodes)), nodes.tobytes()


def product_by_interpolation(s, t):
    """Scalar product on the minimal knot vector by interpolation at its Greville nodes
    (2.1.3's suggestion): evaluate both factors at the node grid, multiply, solve one
    collocation system per axis; every knot-dependent matrix cached (inverses included)."""
    kv = [A.product_knots(ks, os, kt, ot)
          for ks, os, kt, ot in zip(s.knots, s.orders, t.knots, t.orders)]
    orders = [os + ot - 1 for os, ot in zip(s.orders, t.orders)]
    inv, nodes = zip(*[_inverse(k.tobytes(), o) for k, o in zip(kv, orders)])
    def grid(f):
        Bu = _collocation(f.knots[0].tobytes(), f.orders[0], nodes[0])
        Bv = _collocation(f.knots[1].tobytes(), f.orders[1], nodes[1])
        return Bu @ f.coefs[..., 0] @ Bv.T
    vals = grid(s) * grid(t)
    coefs = inv[0] @ vals @ inv[1].T
    return Spline(kv, coefs[..., None])


def lhat_interp(S):
    su, sv = A.derivative(S, 0), A.derivative(S, 1)
    suu, suv, svv = A.derivative(su, 0), A.derivative(su, 1), A.derivative(sv, 1)
    P = product_by_interpolation
    n = [A.subtract(P(su[a], sv[b]), P(su[b], sv[a])) for a, b in ((1, 2), (2, 0), (0, 1))]
    def dotp(x):
        out = P(x[0], n[0])
        for c in (1, 2):
            out = A.add(out, P(x[c], n[c]))
        return out
    l11, l12, l22 = dotp(suu), dotp(suv), dotp(svv)
    return A.subtract(P(l11, l22), P(l12, l12))


# ----------------------------------------------------------------- timing
def median_ms(fn, repeat, cold=False, before=None):
    fn()
    times = []
    for _ in range(repeat):
        if cold:
            A.clear_caches()
        if before is not None:
            before()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def _churn():
    """Allocate and free 2000 small arrays: evicts the CPU caches as rebuilding the
    plans does, without touching any plan (for the cold figure's split)."""
    junk = [np.ones(i % 50 + 1) for i in range(2000)]
    del junk


def check(S, C):
    """Sanity: the benchmarked results are right (pointwise, 200 random points)."""
    rng = np.random.default_rng(1)
    u, v = rng.uniform(0, 1, 200), rng.uniform(0, 1, 200)
    d = {k: S.derivative(a) for k, a in (("u", 0), ("v", 1))}
    su, sv = d["u"](u, v), d["v"](u, v)
    suu = d["u"].derivative(0)(u, v)
    suv = d["u"].derivative(1)(u, v)
    svv = d["v"].derivative(1)(u, v)
    n = np.cross(su, sv)
    l11, l12, l22 = (np.sum(x * n, axis=1) for x in (suu, suv, svv))
    L = l11 * l22 - l12 ** 2
    nn = np.sum(n * n, axis=1)
    g11, g12, g22 = (np.sum(a * b, axis=1) for a, b in ((su, su), (su, sv), (sv, sv)))
    h = g11 * l22 + l11 * g22 - 2 * g12 * l12
    want = {"|L^| numerator": L, "K": L / nn ** 2, "k1^2 + k2^2": (h * h - 2 * nn * L) / nn ** 3,
            "n_z^2 / ||n^||^2": n[:, 2] ** 2 / nn}
    got = {"|L^| numerator": lhat(S), "K": gauss(S), "k1^2 + k2^2": xi(S),
           "n_z^2 / ||n^||^2": steep(S)}
    for key, spline in got.items():
        err = np.max(np.abs(spline(u, v)[:, 0] - want[key])) / np.max(np.abs(want[key]))
        print(f"  check {key:<24} orders {spline.orders} shape {spline.shape} "
              f"rel. error {err:.1e}")
    t = rng.uniform(0, 1, 200)
    uv = C(t)
    comp = compose(S, C)
    err = np.max(np.abs(comp(t) - S(uv[:, 0], uv[:, 1])))
    print(f"  check {'compose':<24} orders {comp.orders} shape {comp.shape} abs. error {err:.1e}")
    Li = lhat_interp(S)
    err_i = np.max(np.abs(Li(u, v)[:, 0] - L)) / np.max(np.abs(L))
    err_b = np.max(np.abs(lhat(S)(u, v)[:, 0] - L)) / np.max(np.abs(L))
    print(f"  |L^| by interpolation: rel. error {err_i:.1e} (Bernstein route {err_b:.1e})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    S, C = surface(), uv_curve()
    print("bench_algebra: bicubic 8x8 surface, median of", args.repeat, "runs, ms")
    check(S, C)
    cases = {
        "n^ = S_u x S_v": lambda m: A.normal(S, m),
        "|L^| numerator": lambda m: lhat(S, m),
        "K": lambda m: gauss(S, m),
        "k1^2 + k2^2": lambda m: xi(S, m),
        "n_z^2 / ||n^||^2": lambda m: steep(S, m),
        "compose cubic uv-curve": lambda m: compose(S, C, m),
    }
    print(f"  {'property':<24}{'minimal':>9}{'bezier':>9}{'cold min.':>10}{'cold bez.':>10}"
          f"{'target':>8}{'ratio':>7}  verdict")
    for name, fn in cases.items():
        warm_min = median_ms(lambda: fn(True), args.repeat)
        warm_bez = median_ms(lambda: fn(False), args.repeat)
        cold_min = median_ms(lambda: fn(True), max(5, args.repeat // 3), cold=True)
        cold_bez = median_ms(lambda: fn(False), max(5, args.repeat // 3), cold=True)
        target = TARGETS_MS.get(name)
        tgt = (f"{target:8.2f}{warm_bez / target:7.2f}  "
               f"{'met' if warm_bez < target else 'missed'}") if target else ""
        print(f"  {name:<24}{warm_min:9.2f}{warm_bez:9.2f}{cold_min:10.2f}{cold_bez:10.2f}{tgt}")
    print("  (ratio = bezier / target, verdict: bezier < target; warm = knot plans cached, "
          "cold = clear_caches() before each call)")
    # issue 15: composition at the C library's pace (0.18 ms), warm < 0.18 ms, cold < 0.5
    # (minimal knots; cold: clear_caches() before each of the >= 30 timed calls)
    warm = median_ms(lambda: compose(S, C, True), max(30, args.repeat))
    cold = median_ms(lambda: compose(S, C, True), max(30, args.repeat), cold=True)
    versus("compose cubic uv-curve, warm (issue 15)", warm, 0.18, 0.18)
    versus("compose cubic uv-curve, cold (issue 15)", cold, 0.18, 0.5)
    # what the cold figure holds besides rebuilding plans: the same warm call with the CPU
    # caches cold (2000 small arrays allocated and freed before each call, untimed)
    churned = median_ms(lambda: compose(S, C, True), max(30, args.repeat), before=_churn)
    print(f"  compose, plans cached, CPU caches churned before each call: {churned:.3f} ms "
          f"(cold minus this = the plans' own cost)")
    interp = median_ms(lambda: lhat_interp(S), max(5, args.repeat // 3))
    print(f"  method choice, |L^| chain with every product by interpolation at Greville nodes"
          f" (matrices cached): {interp:.2f} ms; Bernstein route, minimal knots: "
          f"{median_ms(lambda: lhat(S), args.repeat):.2f} ms")
    su, sv, n = first(S, True)
    l11, l12, l22 = second(S, su, sv, n, True)
    rng = np.random.default_rng(2)
    u, v = rng.uniform(0, 1, 400), rng.uniform(0, 1, 400)
    want = l11(u, v)[:, 0] * l22(u, v)[:, 0]
    for name, fn in (("interpolation", product_by_interpolation),
                     ("Bernstein", lambda a, b: A.multiply(a, b))):
        ms = median_ms(lambda: fn(l11, l22), args.repeat)
        err = np.max(np.abs(fn(l11, l22)(u, v)[:, 0] - want)) / np.max(np.abs(want))
        print(f"  method choice, l^11 * l^22 by {name:<13}: {ms:.3f} ms, rel. error {err:.1e}")
    bench_bspy(S, args.repeat)


def bench_bspy(S, repeat):
    try:
        import bspy
    except ImportError:
        print("  bspy not installed (pip install bspy): peer ratios skipped")
        return
    def to_bspy(s):
        return bspy.Spline(s.nvar, s.dim, s.orders, s.shape, s.knots,
                           np.moveaxis(s.coefs, -1, 0))
    su, sv, n = first(S, True)
    l11, l12, l22 = second(S, su, sv, n, True)
    b11, b22 = to_bspy(l11), to_bspy(l22)
    bS = to_bspy(S)
    ours_p = median_ms(lambda: A.multiply(l11, l22), repeat)
    ours_pb = median_ms(lambda: A.multiply(l11, l22, False), repeat)
    peer_p = median_ms(lambda: b11 * b22, max(3, repeat // 10))
    ours_n = median_ms(lambda: A.normal(S), repeat)
    peer_n = median_ms(lambda: bS.normal_spline(), max(3, repeat // 10))
    rng = np.random.default_rng(3)
    u, v = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50)
    prod = b11 * b22
    err = np.max(np.abs(np.array([prod(a, b)[0] for a, b in zip(u, v)])
                        - A.multiply(l11, l22)(u, v)[:, 0]))
    print(f"  bspy {getattr(bspy, '__version__', '')}: product l^11 * l^22 (orders "
          f"{l11.orders} x {l22.orders}): bspy {peer_p:.2f} ms, ours {ours_p:.2f} ms "
          f"(ratio {peer_p / ours_p:.0f}x; bezier form {ours_pb:.2f} ms), same knots: "
          f"{prod.nCoef == A.multiply(l11, l22).shape}, max diff {err:.1e}")
    print(f"  bspy normal_spline: {peer_n:.2f} ms, ours {ours_n:.2f} ms "
          f"(ratio {peer_n / ours_n:.0f}x)")


if __name__ == "__main__":
    main()
