"""Symbolic spline algebra (thesis 2.1, 6.2): every operator returns an exact ``Spline``.

Public face: the operators below; ``product_knots`` (the minimal knot vector of a
product along one axis) and ``clear_caches`` (cold-start timings). Modules: ``operations``
(the operators), ``checks`` (operand validation), ``plans`` (knot plans, cached linear
maps), ``products`` (Bernstein products), ``composition`` (6.2) and
``composition_plans`` (its knot plans). Depends on ``core.spline`` only.
"""
from .operations import (add, clear_caches, component, compose, cross, derivative, divide,
                         dot, elevate, multiply, normal, product_knots, rational, scale,
                         subtract)

__all__ = ["derivative", "elevate", "add", "subtract", "scale", "multiply", "dot", "cross",
           "component", "divide", "rational", "compose", "normal", "product_knots",
           "clear_caches"]
