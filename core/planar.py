"""Planar regions as manifold3d ``CrossSection`` objects: the one place that knows how its
API differs between major versions.

Inside Blender another extension may already have loaded either major version of the
shared manifold3d wheel, so both are supported and told apart by feature, not by number:

- fill rules: 3.x takes ``CrossSection(loops, FillRule.EvenOdd)``; 4.x dropped ``FillRule``
  for the constructors ``CrossSection.even_odd(loops)`` / ``CrossSection.non_zero(loops)``;
- circle and offset resolution: 3.x takes ``circular_segments: int``, 4.x a
  ``quality: CircularQuality | int`` in the same position, so an int passed positionally
  means the segment count in both.

Everything else used here (``square``, ``translate``, ``batch_boolean``, ``OpType`` (Add,
Subtract),
``to_polygons``, ``area``, ``triangulate``) is the same in both. Loops are (k, 2) arrays of
(x, y) points, not closed (no repeated end point).
"""
import numpy as np

import manifold3d

CrossSection = manifold3d.CrossSection

#: True when manifold3d has the 4.x fill-rule constructors.
HAS_FILL_RULE_CONSTRUCTORS = hasattr(CrossSection, "even_odd")

_JOINS = {"round": manifold3d.JoinType.Round, "square": manifold3d.JoinType.Square,
          "miter": manifold3d.JoinType.Miter, "bevel": manifold3d.JoinType.Bevel}


def major_version():
    """manifold3d's major version: 4.x reports it, 3.x (which has no version call) is told
    by its ``FillRule`` enum."""
    version = getattr(manifold3d, "version", None)
    if callable(version):
        return int(version()[0])
    return 3 if hasattr(manifold3d, "FillRule") else 2


def _loops(loops):
    loops = [np.asarray(loop, dtype=float).reshape(-1, 2) for loop in loops]
    return [loop for loop in loops if len(loop) >= 3]


def even_odd(loops):
    """The region the loops enclose by the even-odd rule (an outer loop and its holes, in
    any orientation)."""
    loops = _loops(loops)
    if not loops:
        return CrossSection()
    if HAS_FILL_RULE_CONSTRUCTORS:
        return CrossSection.even_odd(loops)
    return CrossSection(loops, manifold3d.FillRule.EvenOdd)


def non_zero(loops):
    """The region where the loops' winding number is not zero."""
    loops = _loops(loops)
    if not loops:
        return CrossSection()
    if HAS_FILL_RULE_CONSTRUCTORS:
        return CrossSection.non_zero(loops)
    return CrossSection(loops, manifold3d.FillRule.NonZero)


def empty():
    return CrossSection()


def rectangle(x0, y0, x1, y1):
    """The axis-aligned rectangle [x0, x1] × [y0, y1]."""
    return CrossSection.square((x1 - x0, y1 - y0)).translate((x0, y0))


def circle(radius, segments):
    """A regular ``segments``-gon inscribed in the circle of ``radius`` about the origin."""
    return CrossSection.circle(float(radius), int(segments))


def union(parts):
    """The union of CrossSections (empty for none)."""
    parts = list(parts)
    if not parts:
        return CrossSection()
    return CrossSection.batch_boolean(parts, manifold3d.OpType.Add)


def offset(section, delta, join="round", segments=0, miter_limit=2.0):
    """``section`` grown by ``delta`` (shrunk where negative) with ``join`` corners
    ("round", "square", "miter", "bevel"); ``segments`` per full circle for round joins
    (0: manifold3d's default)."""
    return section.offset(float(delta), _JOINS[join], float(miter_limit), int(segments))


def difference(a, b):
    """The part of ``a`` outside ``b``."""
    return CrossSection.batch_boolean([a, b], manifold3d.OpType.Subtract)


def covering_offset(section, delta, segments=64):
    """``section`` grown by ``delta`` > 0 with round joins whose polygon *contains* the
    exact Minkowski sum with the disc of radius ``delta``: manifold3d inscribes its arcs
    (chords inside the circle), so the radius is raised to ``delta / cos(π / segments)``,
    which puts every chord's midpoint on the exact circle or outside it. Returns
    (section, radius used)."""
    segments = max(int(segments), 8)
    radius = float(delta) / np.cos(np.pi / segments)
    return offset(section, radius, "round", segments), radius


def polygons(section):
    """The section's boundary loops as (k, 2) arrays."""
    return [np.asarray(p, dtype=float).reshape(-1, 2) for p in section.to_polygons()]


def triangulate(loops):
    """Triangles (T, 3) indexing the concatenated points of ``loops`` (an outer loop and
    its holes, as ``polygons`` gives them)."""
    loops = _loops(loops)
    if not loops:
        return np.zeros((0, 3), dtype=np.int64)
    return np.asarray(manifold3d.triangulate(loops), dtype=np.int64).reshape(-1, 3)
