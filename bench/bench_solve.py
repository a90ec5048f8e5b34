"""Benchmarks of the section-2.2 solvers (prints medians; not a test).

Targets (issue 4): the zero set of the |L̂| property surface (degree 14x14, from an 8x8
bicubic) in under 50 ms; all roots of a degree-30 scalar curve in under 1 ms. Both are
compared with dense sampling of the same accuracy: marching squares on a grid, linear
interpolation on grid edges, timed and measured against the exact contour.

    .venv/bin/python bench/bench_solve.py [--repeat N]
"""
import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core import Spline, basis  # noqa: E402
from core.spline.bezier import bernstein  # noqa: E402
from core.solve import contours, zeros  # noqa: E402
from tests.helpers.bernstein_roots import bernstein_from_roots  # noqa: E402
from bench._common import versus  # noqa: E402

# issue 15: the author's C library on this machine (it misses double roots); the target
C_LIBRARY_MS = {"12 roots in [0,1] + 18 outside": 0.175}


def median_ms(fn, repeat):
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


# ------------------------------------------------------------------- test inputs
def bezier_curve(c):
    k = len(c)
    return Spline([np.r_[np.zeros(k), np.ones(k)]], c)


def lhat_surface(seed=0):
    """|L̂| numerator of a random 8x8 bicubic (degree 14x14, 5x5 pieces): from core.forms
    when the symbolic algebra is there, else a random degree-14 spline of that shape."""
    rng = np.random.default_rng(seed)
    k = basis.uniform_knots(0.0, 1.0, 4, 8)
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 8), np.linspace(0, 1, 8), indexing="ij")
                    + [np.zeros((8, 8))], axis=-1)
    surf = Spline([k, k], grid + rng.normal(size=(8, 8, 3)) * [0.05, 0.05, 0.3])
    try:
        from core.analysis import SurfaceForms
        return SurfaceForms(surf).Lh, "|L^| of a random 8x8 bicubic (core.forms)"
    except (ImportError, AttributeError):
        kk = basis.clamped_knots(0, 1, 15, np.repeat(np.arange(1, 5) / 5, 12))
        n = len(kk) - 15
        return Spline([kk, kk], rng.normal(size=(n, n))), "random degree-14 C1 spline"


# ------------------------------------------------------------- marching squares
def marching_squares(f, n):
    """Crossing points of the level 0 on the edges of an n x n sample grid (linear
    interpolation), the vertices marching squares would output."""
    us = np.linspace(*f.domain[0], n)
    vs = np.linspace(*f.domain[1], n)
    g = f.grid(us, vs)[..., 0]
    pts = []
    s = g > 0
    i, j = np.nonzero(s[1:, :] != s[:-1, :])
    t = g[i, j] / (g[i, j] - g[i + 1, j])
    pts.append(np.stack([us[i] + t * (us[i + 1] - us[i]), vs[j]], axis=1))
    i, j = np.nonzero(s[:, 1:] != s[:, :-1])
    t = g[i, j] / (g[i, j] - g[i, j + 1])
    pts.append(np.stack([us[i], vs[j] + t * (vs[j + 1] - vs[j])], axis=1))
    return np.concatenate(pts)


def distance_to_level(f, pts, fu, fv):
    """First-order distance |f| / |grad f| of points to the level set."""
    val = f(pts[:, 0], pts[:, 1])[:, 0]
    gu = fu(pts[:, 0], pts[:, 1])[:, 0]
    gv = fv(pts[:, 0], pts[:, 1])[:, 0]
    return np.abs(val) / np.maximum(np.hypot(gu, gv), 1e-300)


def partial(f, axis):
    """Partial derivative of a polynomial scalar spline (own code: no core.algebra)."""
    k = f.knots[axis]
    o = f.orders[axis]
    n = f.shape[axis]
    c = np.moveaxis(f.coefs, axis, 0)
    denom = (k[o:n + o - 1] - k[1:n])[:, None, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(denom > 0, (o - 1) * (c[1:] - c[:-1]) / np.where(denom > 0, denom, 1), 0)
    knots = list(f.knots)
    knots[axis] = k[1:-1]
    return Spline(knots, np.moveaxis(d, 0, axis))


# ------------------------------------------------------------------------ main
def bench_zeros(repeat):
    rng = np.random.default_rng(1)

    # products of linear factors are scaled to coefficients of order 1 (tol is absolute)
    def unit(c):
        return c / np.abs(c).max()

    cases = {
        "random coefficients": rng.normal(size=31),
        "12 roots in [0,1] + 18 outside": unit(bernstein_from_roots(np.r_[
            np.linspace(0.04, 0.96, 12) + rng.uniform(-0.01, 0.01, 12),
            rng.uniform(-2, -0.2, 9), rng.uniform(1.2, 3, 9)])),
        "30 roots in [0,1] (Chebyshev)": unit(bernstein_from_roots(
            0.5 - 0.5 * np.cos((2 * np.arange(30) + 1) / 60 * np.pi))),
    }
    print("zeros of a degree-30 scalar curve (target < 1 ms)")
    figures = {}
    for name, c in cases.items():
        curve = bezier_curve(c)
        z = zeros(curve)
        ms = median_ms(lambda: zeros(curve), repeat * 20)
        figures[name] = ms
        # dense sampling: sign changes on a uniform grid, then a secant on each
        n = 100_001
        ts = np.linspace(0.0, 1.0, n)

        basis_matrix = bernstein(31, ts)  # the fastest exact evaluation there is

        def dense():
            v = basis_matrix @ c
            i = np.flatnonzero(v[1:] * v[:-1] < 0)
            return ts[i] - v[i] * (ts[i + 1] - ts[i]) / (v[i + 1] - v[i])

        found = dense()
        ms_dense = median_ms(dense, repeat)
        err = np.abs(found[:, None] - z.roots[None, :]).min(axis=1).max() if found.size else 0.0
        print(f"  {name:32s} {len(z.roots):3d} roots {ms:6.3f} ms | dense sampling, "
              f"{n - 1:,} steps + secant: {ms_dense:5.2f} ms, {found.size} roots, "
              f"error {err:.0e}")
    print("  (dense sampling misses double roots and pairs closer than its step)")
    for name, ms in figures.items():
        versus(f"degree 30, {name}", ms, C_LIBRARY_MS.get(name), 1.0)
    # the batched engine: a thousand degree-6 problems in one call, against one by one
    rows = rng.normal(size=(1000, 7))
    ms_batch = median_ms(lambda: zeros(rows), repeat * 2)
    singles = [bezier_curve(r) for r in rows]
    ms_single = median_ms(lambda: [zeros(s) for s in singles], max(3, repeat // 5))
    print(f"  1000 degree-6 curves: one batched call {ms_batch:.2f} ms, one by one "
          f"{ms_single:.1f} ms ({ms_single / ms_batch:.0f}x); same results bit for bit "
          f"(tests/core/test_zeros_batch.py)")


def bench_contours(repeat):
    f, label = lhat_surface()
    fu, fv = partial(f, 0), partial(f, 1)
    print(f"zero set of {label}: orders {f.orders}, {f.shape} coefs (target < 50 ms)")
    exact_err = 0.0
    for tol in (1e-4, 1e-5, 1e-6):
        res = contours(f, 0.0, tol)
        ms = median_ms(lambda: contours(f, 0.0, tol), repeat)
        verts = np.concatenate(res.polylines)
        err = distance_to_level(f, verts, fu, fv).max()
        exact_err = max(exact_err, err)
        print(f"  tol {tol:.0e}: {ms:7.1f} ms, {len(res.polylines)} polylines "
              f"({int(res.closed.sum())} closed), {len(verts)} vertices, "
              f"vertex distance to the level <= {err:.1e}, chords within {tol:.0e}")
    print("  marching squares on an n x n grid (vertices by linear interpolation):")
    errs = []
    for n in (100, 200, 400, 800, 1600):
        pts = marching_squares(f, n)
        ms = median_ms(lambda: marching_squares(f, n), max(3, repeat // 2))
        err = distance_to_level(f, pts, fu, fv).max()
        errs.append((n, err))
        print(f"    n = {n:5d}: {ms:8.1f} ms, vertex distance to the level <= {err:.1e}")
    # vertex error of linear interpolation falls like h^2: grid needed for our accuracy
    (n1, e1), (n2, e2) = errs[-2], errs[-1]
    rate = math.log(e1 / e2) / math.log(n2 / n1)
    for target in (1e-6, 1e-9):
        need = n2 * (e2 / target) ** (1.0 / rate)
        print(f"    to reach {target:.0e} (rate h^{rate:.1f}): n ~ {need:,.0f} "
              f"({need * need:.1e} samples)")
    print(f"    the exact contour's vertices: within {exact_err:.0e} of the level set")
    print("    (a grid also misses loops smaller than its spacing and joins or splits "
          "contours at saddles; the exact contour does neither)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"(wall-clock medians; load average {load:.1f} on {os.cpu_count()} cpus)")
    bench_zeros(args.repeat)
    bench_contours(args.repeat)


if __name__ == "__main__":
    main()
