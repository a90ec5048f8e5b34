"""Progress reporting for long work.

In the UI: the window manager's progress cursor (``progress_begin/update/end``) and a
status-bar line. In background mode (``blender -b``, the pip ``bpy`` module): one line per
step on stdout instead, e.g. ``freeform: demo [2/5] teapot``.

    with Progress("offset", total=len(patches)) as progress:
        for patch in patches:
            ...
            progress.step(patch.name)
"""
import sys
import time

import bpy


class Progress:
    """Context manager over ``total`` steps; call :meth:`step` after each one."""

    def __init__(self, title, total, context=None, stream=None):
        self.title = title
        self.total = max(int(total), 1)
        self.done = 0
        self.context = context or bpy.context
        self.stream = stream or sys.stdout
        self.background = bpy.app.background
        self.started = None

    def __enter__(self):
        self.started = time.perf_counter()
        if self.background:
            self._print(f"{self.title}: {self.total} step(s)")
        else:
            window_manager = self.context.window_manager
            if window_manager is not None:
                window_manager.progress_begin(0, self.total)
            self._status(f"Freeform: {self.title}…")
        return self

    def step(self, label="", amount=1):
        """Mark ``amount`` more steps done; ``label`` names what was just finished."""
        self.done = min(self.done + amount, self.total)
        if self.background:
            suffix = f" {label}" if label else ""
            self._print(f"{self.title} [{self.done}/{self.total}]{suffix}")
            return
        window_manager = self.context.window_manager
        if window_manager is not None:
            window_manager.progress_update(self.done)
        self._status(f"Freeform: {self.title} {self.done}/{self.total} {label}".rstrip())

    def add_steps(self, amount):
        """Grow the total once more work is known (e.g. one render per view)."""
        self.total += max(int(amount), 0)
        if not self.background and self.context.window_manager is not None:
            self.context.window_manager.progress_begin(0, self.total)
            self.context.window_manager.progress_update(self.done)

    @property
    def elapsed(self):
        return 0.0 if self.started is None else time.perf_counter() - self.started

    def __exit__(self, exc_type, exc, tb):
        if self.background:
            outcome = "failed" if exc_type else "done"
            self._print(f"{self.title}: {outcome} in {self.elapsed:.1f} s")
        else:
            window_manager = self.context.window_manager
            if window_manager is not None:
                window_manager.progress_end()
            self._status(None)
        return False

    def _print(self, line):
        print(f"freeform: {line}", file=self.stream, flush=True)

    def _status(self, text):
        workspace = getattr(self.context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(text)
