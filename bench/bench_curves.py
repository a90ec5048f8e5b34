"""Alg. 6.1 cubic approximation (core.curves): pieces and median time on the issue's
order-8 planar curve (16 control points P_k = (k/15, 0.5 + 0.3 sin(4 pi k / 15)),
clamped uniform knots), against the author's C library on this machine: 29 cubics at
tol 1e-4 and 17 at 1e-3 in 0.13 ms (span by span; 82 for its whole-curve variant).
Also the unit circle (9-point rational quadratic) at 1e-4 (at least 5 cubics needed).
Methods: "fewest" (the default: optimised speeds, reparametrised proof, fewer pieces)
and "fast" (polynomial curves span by span, closed-form speeds, parametric proof; the
circle, rational, takes the default route under it)."""
import os

import _common  # noqa: F401  (sys.path)
import numpy as np

from core import Spline
from core.samples import nurbs_circle
from core.curves import cubic_approximation

PEER = {1e-4: 29, 1e-3: 17}
TARGET_MS = 1.0   # the issue's target, and no more pieces than the C library


def issue_curve():
    k = np.arange(16)
    pts = np.stack([k / 15, 0.5 + 0.3 * np.sin(4 * np.pi * k / 15)], axis=1)
    order = 8
    knots = np.concatenate([np.zeros(order), np.linspace(0, 1, 16 - order + 2)[1:-1],
                            np.ones(order)])
    return Spline(knots, pts)


VARIANTS = [
    ("fewest: optimal speeds, reparametrised proof", dict(speeds="optimal")),
    ("fewest: source speeds, reparametrised proof", dict(speeds="source")),
    ("fewest: optimal speeds, plain parametric proof", dict(speeds="optimal",
                                                            reparametrize=False)),
    ("fewest: source speeds, plain parametric proof", dict(speeds="source",
                                                           reparametrize=False)),
    ("fewest: optimal speeds, whole-curve start", dict(speeds="optimal", start="chains")),
    ("fewest: subdivision only (fewer_pieces=False)", dict(fewer_pieces=False)),
    ("fast: least-squares speeds, span by span", dict(method="fast")),
    ("fast: source speeds (thesis), span by span", dict(method="fast", speeds="source")),
]
RUNS = 31   # warm runs per median


def main():
    curve = issue_curve()
    # the machine is shared: wall medians mean little above a load of about 1
    print(f"order-8 planar curve, 16 control points (load average "
          f"{os.getloadavg()[0]:.1f}); C library: {PEER[1e-4]} / {PEER[1e-3]} cubics at "
          f"1e-4 / 1e-3 in 0.13 ms; target: no more cubics in < {TARGET_MS:g} ms "
          f"(median of {RUNS} warm runs)")
    met = {}
    for label, kw in VARIANTS:
        for tol in (1e-4, 1e-3):
            ms, fit = _common.warm_median_ms(lambda: cubic_approximation(curve, tol, **kw), RUNS)
            verdict = "met" if ms < TARGET_MS and len(fit) <= PEER[tol] else "missed"
            met[label, tol] = verdict == "met"
            print(f"  {label:48s} tol {tol:.0e}: {len(fit):3d} cubics (C library "
                  f"{PEER[tol]:2d}), bound {fit.bound:.3g}, median {ms:6.2f} ms: {verdict}")
    for tol in (1e-4, 1e-3):
        which = [label for label, t in met if t == tol and met[label, t]]
        print(f"target at tol {tol:.0e}: " + (f"met ({'; '.join(which)})" if which
                                              else "missed"))
    for label, kw in VARIANTS[:4] + VARIANTS[6:]:
        fit = cubic_approximation(nurbs_circle(), 1e-4, **kw)
        print(f"unit circle tol 1e-4, {label}: {len(fit)} cubics (minimum 5), "
              f"bound {fit.bound:.3g}")


if __name__ == "__main__":
    main()
