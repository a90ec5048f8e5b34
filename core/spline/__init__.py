"""Splines: the B-spline basis (``basis``), the batched Bernstein kernels on Bezier pieces
(``bezier``, one convention: kernels take the order k and a parameter axis) and the
tensor-product ``Spline`` type (thesis ch. 2.1).

Public face: ``Spline``, the modules ``basis`` and ``bezier``. Nothing here imports another
core package at module level (the operator sugar on ``Spline`` calls ``core.algebra``
when used; see ``spline.py``).
"""
from . import basis, bezier
from .spline import Spline

__all__ = ["Spline", "basis", "bezier"]
