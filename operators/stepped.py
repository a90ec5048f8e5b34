"""Long operators run in steps, cancellable with Esc (issue 14).

Core calls are synchronous, so an operator cannot be interrupted inside one; instead its
work is a generator that yields after each step (an object, a spline, a tool radius) and
returns, when everything is computed, a ``finish(context)`` that writes the results and
reports (its return value is the operator's: ``{'FINISHED'}`` or ``{'CANCELLED'}``).
Nothing is written before ``finish``, so stopping between steps leaves the scene as it
was.

In the UI, ``invoke`` starts the run as a modal operator: a window timer drives one step
per timer event, the window manager's progress cursor counts the steps, and Esc or a
right click stops the generator, writes nothing and returns ``{'CANCELLED'}`` (no undo
step), reporting "cancelled". Esc is seen between steps: a step runs to its end (or to
the work budget's time limit) first. In background mode (``bpy.app.background``) and from
``execute`` (scripts, ``exec_default``, the redo panel) the same steps run at once.

An operator mixes in :class:`SteppedOperator` and defines

- ``plan(self, context)`` -> :class:`Plan` (title, step count, the work generator
  function taking the :class:`~operators.progress.Progress`); it may raise a refusal;
- ``refusals`` (the error types whose message is the report) and ``budget_label`` (what
  a work-budget refusal names), read by the default ``refusal(self, error)``;
- optionally ``defaults(self, context)``: copy the panel's settings into unset properties
  before an interactive run.

Every step runs inside the work budget (``limits.run_budget``) with one deadline fixed
when the run starts, so the time limit counts the whole run, not each step.
"""
from dataclasses import dataclass
from typing import Callable

import bpy

from ..core.steps import run_to_end
from . import limits
from .progress import Progress

CANCEL_EVENTS = {'ESC', 'RIGHTMOUSE'}
TIMER_SECONDS = 0.01


@dataclass
class Plan:
    title: str
    total: int
    work: Callable   # work(progress) -> generator yielding per step, returning finish


class SteppedRun:
    """One run of a plan, driven step by step (``advance``) until it finishes, fails or
    is cancelled. ``outcome`` is None while running, else the operator's return set."""

    def __init__(self, operator, context, plan):
        self.operator = operator
        self.title = plan.title
        self.until = limits.deadline(context)
        self.progress = Progress(plan.title, plan.total, context).__enter__()
        self.steps = plan.work(self.progress)
        self.outcome = None

    def advance(self, context):
        """Run one step (or the finish once every step is done); returns the outcome
        when the run ended, else None."""
        try:
            with limits.run_budget(context, until=self.until):
                try:
                    next(self.steps)
                    return None
                except StopIteration as stop:
                    finish = stop.value
                outcome = finish(context)
            self._close()
            return self._end(outcome)
        except Exception as error:  # noqa: BLE001 (refusals reported, bugs re-raised)
            self._close()
            message = self.operator.refusal(error)
            if message is None:
                raise
            self.operator.report({'ERROR'}, message)
            return self._end({'CANCELLED'})

    def cancel(self, context=None):
        """Stop between steps: nothing computed so far is written."""
        if self.outcome is not None:
            return self.outcome
        self.steps.close()
        self._close()
        self.operator.report({'WARNING'}, f"{self.title}: cancelled, nothing written")
        return self._end({'CANCELLED'})

    def run_all(self, context):
        """Every step at once (background mode, ``execute``)."""
        while self.outcome is None:
            self.advance(context)
        return self.outcome

    def _end(self, outcome):
        self.outcome = outcome
        return outcome

    def _close(self):
        if self.progress is not None:
            self.progress.__exit__(None, None, None)
            self.progress = None


drain = run_to_end  # a step generator run to its end (returns its ``finish``)


def _start(operator, context):
    """A SteppedRun of the operator's plan, or the outcome of a refused plan."""
    try:
        plan = operator.plan(context)
    except Exception as error:  # noqa: BLE001
        message = operator.refusal(error)
        if message is None:
            raise
        operator.report({'ERROR'}, message)
        return {'CANCELLED'}
    return SteppedRun(operator, context, plan)


def interactive(context):
    """Whether invoke should run modal: a window to put the timer on, not background."""
    return not bpy.app.background and getattr(context, "window", None) is not None


class SteppedOperator:
    """Mixin: ``execute`` runs every step at once; ``invoke`` runs them from a modal
    timer in the UI (Esc cancels), at once in background mode."""

    refusals = ()      # error types whose message is the report (expected failures)
    budget_label = ""  # what a work-budget refusal names ("offset", "toolpath", ...)

    def defaults(self, context):
        """Copy the panel's settings into unset properties (interactive runs)."""

    def refusal(self, error):
        """The one-line report of an expected failure, or None for a bug (re-raised)."""
        if isinstance(error, self.refusals):
            return str(error)
        if isinstance(error, limits.WorkBudgetExceeded):
            return limits.refusal(error, self.budget_label)
        return None

    def execute(self, context):
        run = _start(self, context)
        return run if isinstance(run, set) else run.run_all(context)

    def invoke(self, context, event):
        self.defaults(context)
        if not interactive(context):
            return self.execute(context)
        run = _start(self, context)
        if isinstance(run, set):
            return run
        self._run = run
        window_manager = context.window_manager
        self._timer = window_manager.event_timer_add(TIMER_SECONDS, window=context.window)
        window_manager.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        run = self._run
        if event.type in CANCEL_EVENTS and event.value == 'PRESS':
            outcome = run.cancel(context)
        elif event.type == 'TIMER':
            outcome = run.advance(context)
        else:
            return {'RUNNING_MODAL'}  # the scene stays as read until the run ends
        if outcome is None:
            return {'RUNNING_MODAL'}
        self._remove_timer(context)
        return outcome

    def cancel(self, context):
        """Blender ends the modal run (window closed, file loaded): write nothing."""
        run = getattr(self, "_run", None)
        if run is not None:
            run.cancel(context)
        self._remove_timer(context)

    def _remove_timer(self, context):
        timer = getattr(self, "_timer", None)
        if timer is not None:
            context.window_manager.event_timer_remove(timer)
            self._timer = None
