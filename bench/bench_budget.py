"""How far past the work budget's time limit a run goes (issue 14): the overrun of the
sign regions (faces, holes, classification, surface areas), the curve self-intersection
solver and the offset, each under a deadline well inside its unlimited run time, with the
budget ticks and (for the first two) with their ticks switched off as the baseline they
had before. Prints medians; not a test.

Target (issue 14): "a 1 s limit stops within a small overrun".

    .venv/bin/python bench/bench_budget.py [--repeat N] [--limit S] [--only NAME]
"""
import argparse
import time
import types

import numpy as np

import _common  # noqa: F401  (puts the repository root on sys.path)
from core import Spline, basis, budget  # noqa: E402
from core.offset import offset  # noqa: E402
from core.solve import intersection, regions, self_intersections, sign_regions  # noqa: E402


def _wavy_field(n=8, seed=3):
    """A bicubic height field with many sign changes (many contour rings and holes),
    its 3-D geometry for the surface areas."""
    rng = np.random.default_rng(seed)
    ku = basis.uniform_knots(0.0, 1.0, 4, n)
    u = basis.greville(ku, 4)
    U, V = np.meshgrid(u, u, indexing="ij")
    z = rng.normal(0.0, 1.0, (n, n))
    field = Spline([ku, ku], z[..., None])
    geometry = Spline([ku, ku], np.stack([U, V, 0.05 * z], axis=-1))
    return field, geometry


def _wiggly_curve(n=260, seed=5):
    rng = np.random.default_rng(seed)
    k = basis.uniform_knots(0.0, 1.0, 4, n)
    t = np.linspace(0.0, 1.0, n)
    ctrl = np.stack([t * 10 + rng.normal(0, 0.4, n), rng.normal(0, 1.0, n)], axis=-1)
    return Spline([k], ctrl)


def _wavy_surface():
    k = basis.uniform_knots(0.0, 1.0, 4, 10)
    u = basis.greville(k, 4)
    U, V = np.meshgrid(u, u, indexing="ij")
    return Spline([k, k], np.stack([U, V, 0.15 * np.sin(7 * U) * np.cos(5 * V)], axis=-1))


CASES = {
    "sign regions + areas (8x8 random bicubic)":
        (lambda: _wavy_field(8), lambda a: sign_regions(a[0], 0.0, 1e-5, geometry=a[1]),
         regions),
    "self-intersections (600-point wiggly cubic)":
        (lambda: _wiggly_curve(600), lambda c: self_intersections(c, 1e-9), intersection),
    "offset (wavy bicubic, 0.1 at 1e-5)":
        (lambda: _wavy_surface(), lambda s: offset(s, 0.1, 1e-5), None),
}


def _no_ticks(module):
    """The module's ``budget`` with ``tick`` a no-op: the loops as they were unchecked."""
    return types.SimpleNamespace(tick=lambda what: None, check=budget.check)


def _time_to_stop(run, arg, limit):
    start = time.perf_counter()
    try:
        with budget.work_budget(seconds=limit):
            run(arg)
        stopped = False
    except budget.WorkBudgetExceeded:
        stopped = True
    return time.perf_counter() - start, stopped


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", default="", help="cases whose name contains this")
    parser.add_argument("--limit", type=float, default=None,
                        help="deadline in s (default: a quarter of the unlimited run)")
    args = parser.parse_args()
    print(f"{'case':<46}{'full s':>8}{'limit s':>9}{'overrun ms':>12}{'unticked':>10}")
    for name, (make, run, module) in CASES.items():
        if args.only not in name:
            continue
        arg = make()
        start = time.perf_counter()
        run(arg)
        full = time.perf_counter() - start
        limit = args.limit if args.limit is not None else 0.25 * full
        ticked = [_time_to_stop(run, arg, limit) for _ in range(args.repeat)]
        over = 1e3 * (float(np.median([t for t, _ in ticked])) - limit)
        note = "" if all(s for _, s in ticked) else " (finished first)"
        base = "-"
        if module is not None:
            saved = module.budget
            module.budget = _no_ticks(module)
            try:
                plain = [_time_to_stop(run, arg, limit) for _ in range(args.repeat)]
            finally:
                module.budget = saved
            base = f"{1e3 * (float(np.median([t for t, _ in plain])) - limit):.0f}"
        print(f"{name:<46}{full:>8.2f}{limit:>9.2f}{over:>12.0f}{base:>10}{note}")


if __name__ == "__main__":
    main()
