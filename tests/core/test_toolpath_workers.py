"""The per-surface thread pool (core/toolpath/workers.py): results in input order, the
work budget (byte cap and deadline) seen by the worker threads, the first failing item
in input order reported with its own message, and the finishing passes and the
drop-cutter bit for bit those of a plain loop."""
import threading
import time

import numpy as np
import pytest

from core import budget, samples
from core.toolpath import finishing_passes, finishing_steps, workers
from core.toolpath.dropcutter import MeshGrid, blocked


@pytest.fixture
def four_workers(monkeypatch):
    monkeypatch.setattr(workers, "worker_count", lambda items: max(1, min(items, 4)))


def test_results_in_input_order_from_several_threads(four_workers):
    names = set()

    def slow_square(x):
        names.add(threading.current_thread().name)
        time.sleep(0.002 * (10 - x))  # later items finish first
        return x * x

    assert list(workers.ordered_map(slow_square, range(10))) == [x * x for x in range(10)]
    assert any(name.startswith("freeform") for name in names)


def test_budget_reaches_the_workers(four_workers):
    with budget.work_budget(12345, seconds=1000):
        limits = list(workers.ordered_map(lambda _: budget.limit(), range(6)))
    assert limits == [12345.0] * 6
    with budget.work_budget(1 << 20, until=time.monotonic() - 1.0):  # deadline passed
        with pytest.raises(budget.WorkBudgetExceeded, match="surface 3 ran past"):
            list(workers.ordered_map(lambda i: budget.tick(f"surface {i}"), [3, 4, 5]))


def test_first_error_in_input_order(four_workers):
    def fail_odd(x):
        time.sleep(0.002 * (6 - x))
        if x % 2:
            raise ValueError(f"item {x} is odd")
        return x

    with pytest.raises(ValueError, match="^item 1 is odd$"):
        list(workers.ordered_map(fail_odd, range(6)))


def test_closing_early_cancels_the_rest(four_workers):
    done = []
    results = workers.ordered_map(lambda x: done.append(x) or time.sleep(0.01), range(50))
    next(results)
    results.close()
    time.sleep(0.3)  # a pool left to run would have done all 50 (0.125 s on 4 threads)
    assert len(done) <= 10


def _passes(patches, **options):
    passes, info = finishing_passes(patches, 0.1, spacing=0.1, side="normal", **options)
    return [(p.surface, p.fixed, p.span, p.tips, p.params) for p in passes], info


def test_finishing_passes_identical_to_a_plain_loop(monkeypatch):
    patches = samples.teapot()[:6]
    monkeypatch.setattr(workers, "worker_count", lambda items: 1)
    loop, loop_info = _passes(patches, manufacturing=False)
    monkeypatch.setattr(workers, "worker_count", lambda items: max(1, min(items, 3)))
    pool, pool_info = _passes(patches, manufacturing=False)
    assert len(loop) == len(pool) > 0
    for a, b in zip(loop, pool):
        assert a[:3] == b[:3]
        assert np.array_equal(a[3], b[3]) and np.array_equal(a[4], b[4])
    assert loop_info["offset_bound"] == pool_info["offset_bound"]
    assert loop_info["directions"] == pool_info["directions"]


def test_blocked_identical_to_a_plain_loop(monkeypatch):
    rng = np.random.default_rng(7)
    tris = rng.uniform(0, 1, (400, 3, 3))
    grid = MeshGrid(tris, 0.1)
    xy = rng.uniform(-0.1, 1.1, (5000, 2))
    z = rng.uniform(0.0, 1.3, 5000)
    monkeypatch.setattr(workers, "worker_count", lambda items: 1)
    loop = blocked(grid, xy, z, batch=256)
    monkeypatch.setattr(workers, "worker_count", lambda items: max(1, min(items, 4)))
    pool = blocked(grid, xy, z, batch=256)
    assert 0 < loop.sum() < len(loop)
    assert np.array_equal(loop, pool)


def test_floating_point_handling_reaches_the_workers(four_workers):
    with np.errstate(divide="raise"):
        with pytest.raises(FloatingPointError):
            list(workers.ordered_map(lambda x: np.float64(x) / np.float64(0.0), [1, 2, 3]))
    with np.errstate(divide="ignore"):
        assert list(workers.ordered_map(lambda x: np.float64(x) / 0.0, [1, 2])) == \
            [np.inf, np.inf]


def test_finishing_stopped_between_surfaces(four_workers):
    steps = finishing_steps(samples.teapot()[:8], 0.1, spacing=0.1, side="normal",
                            manufacturing=False)
    assert next(steps) == ("surface", 0)
    steps.close()  # the modal operator cancelled: no error, the rest is cancelled

    def pool_threads():
        return [t for t in threading.enumerate()
                if t.name.startswith("freeform") and t.is_alive()]

    deadline = time.monotonic() + 20.0  # the surfaces already running end on their own
    while pool_threads() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not pool_threads()
