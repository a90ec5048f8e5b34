"""Benchmark of the cross-boundary extensions (core/toolpath/extension, thesis 5.2.2):
the whole teapot (32 patches, r = 0.1, δ = 0.05, Ô) and the two-plane gap corner of
tests/core/test_toolpath_extension.py finished with and without ``extend``, interleaved in
one process (the machine is shared: medians), with the cost of the extension stages alone
(choosing the boundaries, their passes, the keep rule), the path lengths, the unreachable
share and the corner-ball distance.

Usage: python bench/bench_extension.py [--repeat N]
"""
import argparse
import time

import _common  # noqa: F401  (puts the repository root on sys.path)
import numpy as np

from core import samples
from core.toolpath import extension, finishing_passes
from tests.core.test_toolpath_extension import R, gap_corner_model, xz_distance


def timed_stages():
    """Wrap the extension stages to time them (their share of a run)."""
    spent = {}

    def wrap(module, name):
        inner = getattr(module, name)

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
        setattr(module, name, timed)

    import core.toolpath.finishing as finishing
    for name in ("find_extensions", "build_passes", "keep_extended"):
        wrap(finishing, name)
    return spent


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    spent = timed_stages()
    teapot = samples.teapot()
    corner_model, corner = gap_corner_model()
    cases = {"teapot": (teapot, dict(radius=0.1, spacing=0.05, side="normal")),
             "gap corner": (corner_model, dict(radius=R, spacing=0.02))}
    for label, (model, options) in cases.items():
        times = {False: [], True: []}
        stage = []
        for _ in range(args.repeat):
            for extend in (False, True):
                spent.clear()
                t = time.perf_counter()
                passes, info = finishing_passes(model, options["radius"],
                                                **{k: v for k, v in options.items()
                                                   if k != "radius"}, extend=extend)
                times[extend].append(time.perf_counter() - t)
                if extend:
                    stage.append(sum(spent.values()))
                length = sum(p.length for p in passes)
                result = (len(passes), length, info["unreachable_share"],
                          len(info["extensions"]), sum(info["extension_lengths"].values()))
                if label == "gap corner":
                    result += (xz_distance(passes, corner),)
                if _ == 0:
                    print(f"{label} extend={extend}: {result[0]} passes, cutting length "
                          f"{result[1]:.3f}, unreachable share {result[2]:.4f}, "
                          f"{result[3]} extensions kept {result[4]:.3f}"
                          + (f", corner-ball distance {result[5]:.2e} (r {R})"
                             if label == "gap corner" else ""))
        print(f"{label}: median {np.median(times[False]):.2f} s without, "
              f"{np.median(times[True]):.2f} s with the extension "
              f"(its stages {np.median(stage):.2f} s)")


if __name__ == "__main__":
    main()
