"""Alg. 6.1 cubic approximation (core.curves): pieces and median time on the issue's
order-8 planar curve (16 control points P_k = (k/15, 0.5 + 0.3 sin(4 pi k / 15)),
clamped uniform knots), against the author's C library on this machine: 29 cubics at
tol 1e-4 and 17 at 1e-3 in 0.13 ms (span by span; 82 for its whole-curve variant).
Also the unit circle (9-point rational quadratic) at 1e-4 (at least 5 cubics needed)."""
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
    ("optimal speeds, reparametrised proof", dict(speeds="optimal")),
    ("source speeds, reparametrised proof", dict(speeds="source")),
    ("optimal speeds, plain parametric proof", dict(speeds="optimal", reparametrize=False)),
    ("source speeds, plain parametric proof (thesis)", dict(speeds="source",
                                                            reparametrize=False)),
    ("optimal speeds, whole-curve start", dict(speeds="optimal", start="chains")),
    ("optimal speeds, subdivision only (fewer_pieces=False)", dict(fewer_pieces=False)),
]


def main():
    curve = issue_curve()
    # the machine is shared: wall medians mean little above a load of about 1
    print(f"order-8 planar curve, 16 control points (load average "
          f"{os.getloadavg()[0]:.1f})")
    for label, kw in VARIANTS:
        for tol in (1e-4, 1e-3):
            fit = cubic_approximation(curve, tol, **kw)
            ms = _common.median_ms(lambda: cubic_approximation(curve, tol, **kw), 15)
            verdict = "met" if ms < TARGET_MS and len(fit) <= PEER[tol] else "missed"
            print(f"  {label:54s} tol {tol:.0e}: {len(fit):3d} cubics (C library "
                  f"{PEER[tol]}), bound {fit.bound:.3g}, median {ms:7.2f} ms "
                  f"(C library 0.13 ms, target < {TARGET_MS:g} ms: {verdict})")
    for label, kw in VARIANTS[:4]:
        fit = cubic_approximation(nurbs_circle(), 1e-4, **kw)
        print(f"unit circle tol 1e-4, {label}: {len(fit)} cubics (minimum 5), "
              f"bound {fit.bound:.3g}")


if __name__ == "__main__":
    main()
