"""The work budget (core.budget): estimates refuse before allocating, with a message that
says what was needed and what to change; the time limit stops refining loops."""
import time

import numpy as np
import pytest

from core import budget
from core.budget import WorkBudgetExceeded, work_budget
from core.offset import offset
from core.spline import Spline, basis, bezier


def _wavy(n=5):
    u = np.linspace(0.0, 1.0, n)
    g = np.stack(np.meshgrid(u, u, indexing="ij"), -1)
    z = 0.2 * np.sin(4 * g[..., 0]) * np.cos(3 * g[..., 1])
    k = basis.uniform_knots(0.0, 1.0, 4, n)
    return Spline([k, k], np.concatenate([g, z[..., None]], -1))


def test_default_cap_and_nesting():
    assert budget.limit() == budget.DEFAULT_BYTES == 1 << 30
    with work_budget(1 << 20):
        assert budget.limit() == 1 << 20
        with work_budget(1 << 10):
            assert budget.limit() == 1 << 10
        assert budget.limit() == 1 << 20
    assert budget.limit() == budget.DEFAULT_BYTES
    for bad in (0, -1, float("nan")):
        with pytest.raises(ValueError, match="work budget"):
            with work_budget(bad):
                pass


def test_check_message_names_size_cap_and_hint():
    with work_budget(1 << 20):
        with pytest.raises(WorkBudgetExceeded) as info:
            budget.check(8 << 30, "the thing", "do less")
    text = str(info.value)
    assert text == ("the thing would need about 8 GiB, above the work budget of 1 MiB; "
                    "do less")
    assert info.value.needed == 8 << 30 and info.value.limit == 1 << 20
    assert budget.check(100, "small") == 100


def test_product_is_estimated_before_allocating():
    rng = np.random.default_rng(0)
    P, Q = rng.random((1000, 4, 4, 3)), rng.random((1000, 4, 4, 3))
    form = rng.random((3, 3, 1))
    full = bezier.product(P, Q, form)
    with work_budget(1 << 20):
        with pytest.raises(WorkBudgetExceeded, match="Bernstein product of 1,000 pieces"):
            bezier.product(P, Q, form)
        with pytest.raises(WorkBudgetExceeded, match="Bernstein product"):
            bezier.multiply(P[..., 0], Q[..., 0])
    with work_budget(64 << 20):  # room enough: the same result
        assert np.array_equal(bezier.product(P, Q, form), full)


def test_refinement_and_basis_matrices_are_checked():
    k = basis.uniform_knots(0.0, 1.0, 4, 6)
    fine = basis.merge_knots(k, np.linspace(0.01, 0.99, 2000))
    with work_budget(1 << 16):
        with pytest.raises(WorkBudgetExceeded, match="knot refinement matrix of 2,006 x 6"):
            basis.refinement_matrix(k, 4, fine)
        with pytest.raises(WorkBudgetExceeded, match="basis matrix of 5,000 x 6"):
            basis.basis_matrix(k, 4, np.linspace(0, 1, 5000))


def test_offset_refuses_instead_of_growing():
    """A wavy bicubic at tolerance 1e-7 once refined to ~1.2 M pieces (4.7 GiB products);
    under a 64 MiB budget it refuses early and quickly."""
    started = time.perf_counter()
    with work_budget(64 << 20):
        with pytest.raises(WorkBudgetExceeded, match="above the work budget of 64 MiB"):
            offset(_wavy(), 0.1, 1e-7)


def test_time_limit_stops_a_refining_loop():
    with work_budget(seconds=1e-9):
        time.sleep(0.001)
        with pytest.raises(WorkBudgetExceeded, match="time limit"):
            offset(_wavy(), 0.1, 1e-3)
    assert offset(_wavy(), 0.1, 1e-3)[1] <= 1e-3  # no deadline outside


def test_forget_drops_tracebacks():
    import sys

    def fail():
        big = np.ones(1000)  # noqa: F841 (held by the frame)
        raise ValueError("inner")

    try:
        try:
            fail()
        except ValueError as inner:
            raise RuntimeError("outer") from inner
    except RuntimeError as error:
        sys.last_traceback = error.__traceback__
        budget.forget(error)
        assert error.__traceback__ is None and error.__cause__ is None
        assert error.__context__ is None
    assert sys.last_traceback is None


def test_time_limit_stops_the_toolpath_loops():
    """The finishing passes (per surface, per isocurve level, the drop-cutter batches of
    Ô), the roughing layers and the simulation's batches all tick the time limit."""
    from core.toolpath import finishing_passes, order_passes, rough_passes, simulate
    from tests.helpers.toolpath_surfaces import wavy_issue

    surface = wavy_issue()
    passes, info = finishing_passes([surface], 0.1, spacing=0.2)
    toolpath = order_passes(passes, info)
    runs = {"finishing passes": lambda: finishing_passes([surface], 0.1, spacing=0.2),
            "roughing": lambda: rough_passes([surface], 0.1, 0.1, 0.02),
            "milling simulation": lambda: simulate(toolpath, [surface], 0.02)}
    for what, run in runs.items():
        with work_budget(seconds=1e-9):
            time.sleep(0.001)
            with pytest.raises(WorkBudgetExceeded, match="time limit"):
                run()


def test_time_limit_stops_the_paper_layout():
    """The ruled strips' split levels, the unrolling, the page fitting and the packing
    tick the time limit."""
    from core.layout import paper_layout, ruled_approximation, sphere

    for run in (lambda: ruled_approximation(sphere(), 0.01),
                lambda: paper_layout([sphere()], 0.05, size=80.0)):
        with work_budget(seconds=1e-9):
            time.sleep(0.001)
            with pytest.raises(WorkBudgetExceeded, match="time limit"):
                run()


class _Clock:
    """``time.monotonic`` for core.budget that moves one second per reading: a deadline
    ``seconds`` away passes at the ``seconds``-th look at the clock after it was set."""

    def __init__(self):
        self.now = 0.0

    def monotonic(self):
        self.now += 1.0
        return self.now


def _ticks_of(monkeypatch, run, seconds=2.5):
    """Whether ``run`` looks at the time limit more than twice (a budget with a fake
    clock whose deadline passes at the third look)."""
    import types
    monkeypatch.setattr(budget, "time", types.SimpleNamespace(monotonic=_Clock().monotonic))
    with work_budget(seconds=seconds):
        try:
            run()
        except WorkBudgetExceeded:
            return True
    return False


def test_one_high_degree_step_looks_at_the_time_limit(monkeypatch):
    """The steps that alone outlasted the fuzz test's time limit by seconds tick inside:
    a knot refinement per degree round (a squared twist of order 133 took 12 s in one
    call, paper layout), its band applied per term, a large Bernstein product of surface
    pieces per chunk (offset error model)."""
    # order 40 onto ~440 coefficients: past the size whose weights are built all at once
    k = basis.uniform_knots(0.0, 1.0, 40, 240)
    fine = basis.merge_knots(k, np.linspace(0.001, 0.999, 200))
    assert len(fine) - 40 > basis.ALL_LEVELS_AT_ONCE / (39 * 40 // 2)
    assert _ticks_of(monkeypatch, lambda: basis.refinement_band(k, 40, fine))
    start, alpha = basis.refinement_band(k, 40, fine)
    assert _ticks_of(monkeypatch, lambda: basis.apply_band(start, alpha, np.ones((240, 3))))
    rows = bezier.MULTIPLY_CHUNK // 256
    f = np.random.default_rng(0).normal(size=(3 * rows + 1, 4, 4))
    assert _ticks_of(monkeypatch, lambda: bezier.multiply(f, f))


def test_chunked_product_is_the_one_product():
    """A surface batch past MULTIPLY_CHUNK is multiplied in chunks: the same values bit
    for bit (one matrix product per piece either way), the short last chunk too."""
    rng = np.random.default_rng(3)
    for fs, gs in (((4, 4), (4, 4)), ((3, 5), (4, 2))):
        rows = bezier.MULTIPLY_CHUNK // (np.prod(fs) * np.prod(gs))
        f, g = rng.normal(size=(2 * rows + 1,) + fs), rng.normal(size=(2 * rows + 1,) + gs)
        whole = np.concatenate([bezier.multiply(f[:1], g[:1]), bezier.multiply(f[-1:], g[-1:])])
        chunked = bezier.multiply(f, g)
        assert chunked.shape == (2 * rows + 1, fs[0] + gs[0] - 1, fs[1] + gs[1] - 1)
        assert np.array_equal(chunked[[0, -1]], whole)
        assert np.array_equal(chunked[rows:rows + 2],
                              bezier.multiply(f[rows:rows + 2], g[rows:rows + 2]))


def test_the_offsets_bezier_extraction_looks_at_the_time_limit_per_chunk(monkeypatch):
    """The second pass of an offset surface's Bézier extraction (one einsum over every
    piece: over a second on a fine grid, a fuzz offset 1.5 s past its limit) runs in
    chunks of u-spans with a tick between them, and the chunks give the same offset bit
    for bit."""
    from core.offset import pieces

    rng = np.random.default_rng(8)
    n = 14
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    net = np.stack([u, v, 0.05 * rng.normal(size=u.shape)], axis=-1)
    knots = basis.uniform_knots(0.0, 1.0, 4, n)
    surface = Spline((knots, knots), net)
    labels = []
    tick = budget.tick
    monkeypatch.setattr(budget, "tick", lambda label: (labels.append(label), tick(label)))
    whole, whole_bound = offset(surface, 0.1, 1e-3)
    whole_ticks = labels.count("the offset's Bezier pieces")
    labels.clear()
    monkeypatch.setattr(pieces, "EXTRACT_CHUNK", 64)
    chunked, chunked_bound = offset(surface, 0.1, 1e-3)
    assert np.array_equal(whole.coefs, chunked.coefs) and whole_bound == chunked_bound
    assert labels.count("the offset's Bezier pieces") > whole_ticks
