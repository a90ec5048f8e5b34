"""The work budget of an operator or CLI run (``core.budget``), taken from the add-on
preferences (Work Budget, Time Limit), and the clean-up after a failure.

    with limits.run_budget(context):
        ...                       # core calls refuse with WorkBudgetExceeded

``refusal(error)`` is the one-line message for a refused run (the budget's own message
plus where to raise it), and drops the failure's frames (``core.budget.forget``), so a
refused gigabyte-sized step keeps nothing alive.
"""
from ..core import budget
from ..core.budget import WorkBudgetExceeded  # noqa: F401 (re-exported for the actions)
from ..ui import preferences

WHERE = "Preferences > Add-ons > Freeform > Work Budget"


def run_budget(context=None, until=None):
    """``core.budget.work_budget`` with the preferences' cap and time limit; ``until``
    (from :func:`deadline`) instead of the time limit for a run done in steps."""
    prefs = preferences.get(context)
    nbytes = int(prefs.work_budget_mib) << 20
    if until is not None:
        return budget.work_budget(nbytes, until=until)
    seconds = float(prefs.time_limit or 0.0)
    return budget.work_budget(nbytes, seconds or None)


def deadline(context=None):
    """The absolute deadline of a run starting now (None without a time limit)."""
    return budget.deadline_after(float(preferences.get(context).time_limit or 0.0))


def refusal(error, label="", more=""):
    """The message of a refused run (``label: error; more (where the budget is set)``),
    after dropping what the failure held."""
    budget.forget(error)
    text = f"{label}: {error}" if label else str(error)
    return f"{text}{more} ({WHERE})"
