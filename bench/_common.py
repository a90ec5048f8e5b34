"""Set-up shared by the bench scripts (not a bench itself: ``./run bench`` skips
``bench/_*.py``).

Importing it puts the repository root on ``sys.path`` (for ``core`` and the test-only
OpenCASCADE oracle ``tests.helpers.occ``) and ``tools/`` (for ``headless``).
"""
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for _path in (ROOT / "tools", ROOT):
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))


def median_ms(fn, repeat, setup=None):
    """Median wall time of ``fn()`` over ``repeat`` runs, in ms; ``setup()`` (untimed)
    before each run."""
    times = []
    for _ in range(repeat):
        if setup is not None:
            setup()
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def warm_median_ms(fn, repeat):
    """``fn()`` once to warm caches, then the median wall time of ``repeat`` runs in ms,
    with the last run's result: ``(ms, result)``."""
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)) * 1e3, out


def occt_slprops(surface, weights=None):
    """OpenCASCADE's ``GeomLProp_SLProps`` on ``surface`` as a ``Geom_BSplineSurface``
    (see ``tests.helpers.occ.occ_surface`` for ``weights``), or None without
    cadquery-ocp."""
    try:
        import OCP.GeomLProp  # noqa: F401
    except ImportError:
        return None
    from tests.helpers.occ import occ_slprops
    return occ_slprops(surface, weights)


def versus(label, ms, peer_ms, target_ms, peer="C library", extra_ok=True):
    """One line: our median beside the peer's figure and the target, with "met" or
    "missed" (``extra_ok``: a further condition of the target, e.g. a point count)."""
    peer_txt = f"{peer} {peer_ms:.3f} ms" if peer_ms is not None else f"{peer} n/a"
    verdict = "met" if ms < target_ms and extra_ok else "missed"
    print(f"  {label:<44} {ms:8.3f} ms | {peer_txt} | target < {target_ms:g} ms: {verdict}")
