"""Packing flat pieces onto pages by their shapes, not their bounding boxes.

Each unit (a piece with its tabs) is rasterised conservatively: the cells whose centres lie
inside the unit grown by half the gap plus a cell diagonal (``core.planar.offset``) cover
every cell the unit touches, so two units whose rasters do not meet are at least the gap
apart. Placement is bottom-left fill: for each unit (largest first) and each of four
rotations (the minimum-area bounding rectangle's angle plus quarter turns), the
lowest, then leftmost free position in the page's printable raster is found
for all positions at once by one FFT cross-correlation of the occupancy with the unit's
raster; a unit that fits no open page opens a new one.

Units are lists of loops (k, 2) in mm; results are rigid motions (angle, offset).
"""
import math

import numpy as np

from .. import budget, planar

PAGE_SIZES = {"A4": (210.0, 297.0), "LETTER": (215.9, 279.4), "A3": (297.0, 420.0)}


def page_size(page):
    """(width, height) in mm of 'A4', 'Letter', 'A3' or a (width, height) pair."""
    if isinstance(page, str):
        key = page.upper()
        if key not in PAGE_SIZES:
            raise ValueError(f"page must be A4, Letter, A3 or (width, height) mm, got {page!r}")
        return PAGE_SIZES[key]
    try:
        width, height = (float(x) for x in page)
    except (TypeError, ValueError):
        raise ValueError(f"page must be A4, Letter, A3 or (width, height) mm, got {page!r}")
    if not (width > 0 and height > 0):
        raise ValueError(f"page size must be positive, got {page!r}")
    return width, height


def _fast_length(n):
    """The smallest 2^a 3^b 5^c >= n (sizes the FFT handles fastest)."""
    best = 1 << max(0, int(n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p = p35
            while p < n:
                p *= 2
            best = min(best, p)
            p35 *= 3
        p5 *= 5
    return best


def rotate(points, angle):
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]])


def min_area_angle(points):
    """Angle that turns the points' minimum-area bounding rectangle axis-aligned (one of
    the convex hull's edge directions)."""
    hull = planar.CrossSection.hull_points(np.asarray(points, dtype=float))
    loops = planar.polygons(hull)
    if not loops:
        return 0.0
    ring = loops[0]
    edges = np.roll(ring, -1, axis=0) - ring
    angles = np.arctan2(edges[:, 1], edges[:, 0])
    best, best_area = 0.0, math.inf
    for angle in angles:
        r = rotate(ring, -angle)
        area = float(np.prod(np.ptp(r, axis=0)))
        if area < best_area:
            best, best_area = -angle, area
    return best


def scanline_fill(loops, xs, ys):
    """Even-odd inside test of the grid of cell centres xs (C,) × ys (R,): mask (R, C).
    Per row the crossings of every edge with the row's line (vectorised over rows and
    edges), then one searchsorted over all rows at once (rows offset apart)."""
    p = np.concatenate(loops)
    q = np.concatenate([np.roll(loop, -1, axis=0) for loop in loops])
    y = ys[:, None]
    crosses = (p[None, :, 1] > y) != (q[None, :, 1] > y)  # (R, E)
    dy = np.where(q[:, 1] == p[:, 1], 1.0, q[:, 1] - p[:, 1])
    x = p[None, :, 0] + (y - p[None, :, 1]) * ((q[:, 0] - p[:, 0]) / dy)[None, :]
    span = float(max(np.ptp(xs), np.ptp(x[crosses]) if crosses.any() else 0.0)) + 1.0
    lo = min(float(xs.min()), float(x[crosses].min()) if crosses.any() else 0.0)
    rows = np.arange(len(ys))[:, None] * (4.0 * span)
    keys = np.sort(((x - lo) + rows)[crosses])
    probe = (xs[None, :] - lo) + rows  # (R, C)
    before = np.searchsorted(keys, probe.ravel()).reshape(probe.shape)
    row_start = np.searchsorted(keys, rows[:, 0])[:, None]
    return ((before - row_start) % 2).astype(bool)


def raster(section, cell):
    """Conservative raster of a CrossSection: (mask (rows, cols) bool, origin (x0, y0)),
    row 0 at the lowest y."""
    # manifold3d's round offset cannot be interrupted: bound its output first (at most one
    # arc of the 16 segments per outline vertex, a few dozen bytes a point in its work)
    vertices = sum(len(loop) for loop in planar.polygons(section))
    budget.check(vertices * 17 * 64, f"a packing raster's round offset of {vertices:,} "
                 "outline vertices", "a larger Tolerance or Chord Tolerance (fewer vertices)")
    grown = planar.offset(section, cell * math.sqrt(0.5) * 1.01, "round", 16)
    x0, y0, x1, y1 = grown.bounds()
    # the scanline fill holds a few numbers per cell and per (row, edge): refuse a piece
    # too large (or unbounded) for the work budget before allocating
    rows_f, cols_f = (y1 - y0) / cell, (x1 - x0) / cell
    edges = sum(len(loop) for loop in planar.polygons(grown))
    needed = 8.0 * (rows_f + 1) * (3 * (cols_f + 1) + 2 * edges)
    budget.check(needed if math.isfinite(needed) else math.inf,
                 f"a packing raster of {rows_f:,.0f} x {cols_f:,.0f} cells of {cell:g} mm",
                 "a smaller Size or Scale (mm), or a larger Tolerance (fewer, shorter strips)")
    cols = max(1, int(math.ceil((x1 - x0) / cell)))
    rows = max(1, int(math.ceil((y1 - y0) / cell)))
    xs = x0 + (np.arange(cols) + 0.5) * cell
    ys = y0 + (np.arange(rows) + 0.5) * cell
    return scanline_fill(planar.polygons(grown), xs, ys), (x0, y0)


class Packer:
    """Pages of a printable area (width, height) in mm, filled unit by unit."""

    def __init__(self, width, height, gap=2.0, cell=2.0):
        if not (width > 0 and height > 0):
            raise ValueError(f"printable area must be positive, got {width} x {height} mm")
        self.width, self.height, self.gap, self.cell = width, height, gap, cell
        self.rows, self.cols = int(height // cell), int(width // cell)
        self.fft_shape = (_fast_length(2 * self.rows), _fast_length(2 * self.cols))
        self.pages = []
        self._page_fft = []

    def _options(self, section):
        loops = planar.polygons(section)
        base = min_area_angle(np.concatenate(loops)) if loops else 0.0
        out = []
        for k in range(4):
            angle = base + k * math.pi / 2
            turned = section.rotate(math.degrees(angle))
            x0, y0, x1, y1 = turned.bounds()
            if y1 - y0 + self.gap > self.rows * self.cell or \
                    x1 - x0 + self.gap > self.cols * self.cell:
                continue  # its raster could not fit the page: skip growing and filling it
            mask, origin = raster(planar.offset(turned, 0.5 * self.gap, "round", 16), self.cell)
            if mask.shape[0] <= self.rows and mask.shape[1] <= self.cols:
                out.append((angle, mask, origin))
        return out

    def fits_empty(self, section):
        """True when the section fits an empty page in one of the packer's rotations."""
        return bool(self._options(section))

    def _overlap(self, page, mask, fm):
        """overlap[r, c]: occupied cells under the mask with its lower left at (r, c);
        ``fm`` is the FFT of the flipped mask."""
        mr, mc = mask.shape
        full = np.fft.irfft2(self._page_fft[page] * fm, self.fft_shape)
        return full[mr - 1:self.rows, mc - 1:self.cols]

    def place(self, section):
        """Place a unit: ``(page index, angle, (dx, dy))`` such that the unit rotated by
        ``angle`` about the origin and moved by (dx, dy) lies in the printable area
        (origin at its lower left corner); None when it fits no empty page."""
        options = self._options(section)
        if not options:
            return None
        spectra = [np.fft.rfft2(mask[::-1, ::-1].astype(float), self.fft_shape)
                   for _, mask, _ in options]
        for index in range(len(self.pages) + 1):
            if index == len(self.pages):
                self.pages.append(np.zeros((self.rows, self.cols), dtype=bool))
                self._page_fft.append(np.zeros((self.fft_shape[0], self.fft_shape[1] // 2 + 1),
                                               dtype=complex))
            best = None
            for (angle, mask, origin), fm in zip(options, spectra):
                free = np.argwhere(self._overlap(index, mask, fm) < 0.5)
                if not len(free):
                    continue
                # bottom-left fill: the lowest row, then the leftmost column
                r, c = free[np.lexsort((free[:, 1], free[:, 0]))[0]]
                key = (r + mask.shape[0], c)
                if best is None or key < best[0]:
                    best = (key, angle, mask, origin, r, c)
            if best is None:
                continue
            _, angle, mask, origin, r, c = best
            occupied = self.pages[index]
            occupied[r:r + mask.shape[0], c:c + mask.shape[1]] |= mask
            self._page_fft[index] = np.fft.rfft2(occupied.astype(float), self.fft_shape)
            return index, angle, (c * self.cell - origin[0], r * self.cell - origin[1])
        return None
