"""Independent per-surface work on a thread pool, results in input order.

The finishing passes of one surface (its adaptive isocurves, its offset by the tool
radius, their flattening) depend on that surface alone, so they run side by side: numpy
releases the GIL in its kernels (matrix products, einsum, ufunc loops), so the threads
overlap where the time goes. Each task runs in a copy of the caller's ``contextvars``
context, so the work budget (``core.budget``: its byte cap and deadline are context
variables) holds in the workers exactly as in the caller; a task's exception (a
``WorkBudgetExceeded`` past the deadline, a ``ValueError`` naming bad input) is re-raised
unchanged in the caller when its result is reached, in input order, so the first failing
item in that order is the one reported, as in a plain loop. numpy's floating-point error
handling (``np.errstate``: thread-local in numpy 1.x) is the caller's in every task too.

Every task computes what it would compute in a loop (the same operations on the same
arrays, nothing shared is written), so the results are the loop's bit for bit.
"""
import contextvars
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

# Threads beyond the cores only contend for the GIL; one worker means a plain loop.
_MAX_WORKERS = 8


def worker_count(items):
    """Threads used for ``items`` tasks: at most the cores, at most ``_MAX_WORKERS``."""
    return max(1, min(items, os.cpu_count() or 1, _MAX_WORKERS))


def ordered_map(function, items):
    """A generator of ``function(item)`` for every item, in the items' order, computed on
    up to :func:`worker_count` threads ahead of the consumer. Closing the generator early
    cancels the tasks not started yet (the running ones end on their own)."""
    items = list(items)
    workers = worker_count(len(items))
    if workers == 1:
        for item in items:
            yield function(item)
        return
    errors = np.geterr()

    def task(item):
        with np.errstate(**errors):
            return function(item)

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="freeform")
    try:
        futures = [pool.submit(contextvars.copy_context().run, task, item)
                   for item in items]
        for future in futures:
            yield future.result()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
