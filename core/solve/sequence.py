"""The one behaviour every public result type shares: it *is* the sequence it holds.

``Zeros`` (its ``roots``), ``Contours`` (its ``polylines``), ``Regions`` (its ``regions``),
``Intersections`` (its ``params``), ``Extrema`` and ``core.analysis.TrueRange`` (the
guaranteed enclosure ``(lo, hi)``) iterate, index, have a ``len`` and convert with
``np.asarray`` (a float array for numbers and parameter rows: ``Zeros``, ``Intersections``,
``Extrema``, ``TrueRange``; an object array with one entry per item for polylines and
regions, whatever their shapes: ``Contours``, ``Regions``); every other field is an attribute. ``bounds`` returns the
plain tuple ``(lo, hi)``. Listed in core/README.md ("Result types").
"""
import numpy as np


class SequenceResult:
    """Mixin: the result is the sequence ``self._sequence()`` (see the module docstring)."""

    _ragged = False   # items are polylines or regions: np.asarray gives an object array

    def _sequence(self):
        raise NotImplementedError

    def __len__(self):
        return len(self._sequence())

    def __iter__(self):
        return iter(self._sequence())

    def __getitem__(self, index):
        return self._sequence()[index]

    def __array__(self, dtype=None, copy=None):
        items = self._sequence()
        if not self._ragged:
            return np.array(items, dtype=dtype if dtype is not None else float)
        out = np.empty(len(items), dtype=object)
        for i, item in enumerate(items):   # one entry per item (polyline, region)
            out[i] = item
        return out
