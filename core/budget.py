"""The work budget: a cap on the memory one allocation may take and, optionally, on the
wall time of a run, so that no input and no tolerance can make a run grow without bound.

Every place whose allocation grows with the input or shrinks with the tolerance (knot
refinement matrices, basis matrices, Bernstein products, sample grids) estimates its size
first and calls :func:`check`; every refining loop calls :func:`tick` once per round.
Either raises :class:`WorkBudgetExceeded`, whose message says what would have been needed
and what to change, before anything large is allocated.

The cap is a context (``contextvars``: per thread, restored on exit), set by the caller:

    with work_budget(256 << 20, seconds=60):
        offset(spline, 0.1, 1e-9)

Default: :data:`DEFAULT_BYTES` (1 GiB), no time limit. The Blender operators and the CLI
set it from the add-on preferences.
"""
import contextlib
import contextvars
import sys
import time

DEFAULT_BYTES = 1 << 30

_BYTES = contextvars.ContextVar("freeform_work_budget_bytes", default=DEFAULT_BYTES)
_DEADLINE = contextvars.ContextVar("freeform_work_budget_deadline", default=None)


class WorkBudgetExceeded(MemoryError):
    """A step would exceed the work budget; nothing large was allocated. ``needed`` is
    the estimated size in bytes (None for the time limit), ``limit`` the cap."""

    def __init__(self, message, needed=None, limit=None):
        super().__init__(message)
        self.needed = needed
        self.limit = limit


def format_bytes(n):
    """1536 -> '1.5 KiB', 8 << 30 -> '8 GiB'."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024.0
    return f"{n:.3g} PiB"  # pragma: no cover


def limit():
    """The current cap in bytes."""
    return _BYTES.get()


@contextlib.contextmanager
def work_budget(nbytes=DEFAULT_BYTES, seconds=None, until=None):
    """Run the body with a cap of ``nbytes`` per allocation and, when ``seconds`` is a
    positive number, a deadline that many seconds from now; ``until`` is an absolute
    deadline (``time.monotonic()``) instead, for a run done in steps (a modal operator
    enters its budget once per step, with the deadline fixed at its start). Nested
    budgets keep the earlier deadline."""
    nbytes = float(nbytes)
    if not nbytes > 0 or nbytes != nbytes:
        raise ValueError(f"work budget must be a positive number of bytes, got {nbytes!r}")
    deadline = _DEADLINE.get()
    if seconds is not None and seconds > 0:
        mine = time.monotonic() + float(seconds)
        deadline = mine if deadline is None else min(deadline, mine)
    if until is not None:
        deadline = float(until) if deadline is None else min(deadline, float(until))
    tokens = (_BYTES.set(nbytes), _DEADLINE.set(deadline))
    try:
        yield
    finally:
        _DEADLINE.reset(tokens[1])
        _BYTES.reset(tokens[0])


def check(nbytes, what, hint=""):
    """Refuse ``what`` (e.g. "a Bernstein product of 1,230,075 pieces") when its estimated
    size ``nbytes`` exceeds the cap; ``hint`` says what to change. Returns ``nbytes``."""
    cap = _BYTES.get()
    if nbytes > cap:
        text = (f"{what} would need about {format_bytes(nbytes)}, above the work budget of "
                f"{format_bytes(cap)}")
        raise WorkBudgetExceeded(text + (f"; {hint}" if hint else ""), nbytes, cap)
    return nbytes


def tick(what):
    """Called once per round of a refining loop: refuse when the deadline has passed."""
    deadline = _DEADLINE.get()
    if deadline is not None and time.monotonic() > deadline:
        raise WorkBudgetExceeded(f"{what} ran past the time limit of the work budget; "
                                 "raise the tolerance or the time limit")


def deadline_after(seconds):
    """The absolute deadline (``time.monotonic()``) ``seconds`` from now, or None when
    ``seconds`` is not a positive number (no time limit)."""
    if seconds is None or not seconds > 0:
        return None
    return time.monotonic() + float(seconds)


def forget(error=None):
    """After a failure: drop what would keep the failed call's frames (and the arrays they
    hold) alive: the traceback and context chain of ``error`` and ``sys.last_*``."""
    seen = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        nxt = error.__cause__ or error.__context__
        error.__traceback__ = None
        error.__cause__ = error.__context__ = None
        error = nxt
    for name in ("last_traceback", "last_value", "last_type", "last_exc"):
        if hasattr(sys, name):
            setattr(sys, name, None)
