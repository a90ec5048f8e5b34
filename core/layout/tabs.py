"""Glue tabs (the stubs of thesis Fig. 5.14) along seams, by offsetting the planar
boundary: a tab is the band between a seam's polyline and the polyline moved outwards by
the tab width (vertex normals, mitre-limited), its ends pulled in by the width along the
seam (45° trapezoid ends), filled by the non-zero rule (``core.planar``). Tabs are then
trimmed on their page (``trim``) so that no tab overlaps any piece or any other tab.
"""
import numpy as np

from .. import planar


def _normals(chain):
    """Outward unit normals at the vertices of a chain running counter-clockwise along
    its piece (the outside is on the right)."""
    d = np.diff(chain, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    edge_n = np.stack([d[:, 1], -d[:, 0]], 1)
    n = np.concatenate([edge_n[:1], edge_n[:-1] + edge_n[1:], edge_n[-1:]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    # mitre: keep the offset of each edge at the width, up to a limit of 2
    cos_half = np.einsum("ij,ij->i", n[1:-1], edge_n[1:])
    n[1:-1] /= np.clip(cos_half, 0.5, 1.0)[:, None]
    return n


def tab_polygon(chain, width):
    """Tab loop along ``chain`` (k, 2), outside on its right, ``width`` wide."""
    chain = np.asarray(chain, dtype=float)
    seg = np.linalg.norm(np.diff(chain, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    total = arc[-1]
    if total <= 0:
        return None
    inset = min(width, total / 3.0)
    normals = _normals(chain)
    s = np.clip(arc, inset, total - inset)
    base = np.stack([np.interp(s, arc, chain[:, 0]), np.interp(s, arc, chain[:, 1])], 1)
    nrm = np.stack([np.interp(s, arc, normals[:, 0]), np.interp(s, arc, normals[:, 1])], 1)
    outer = base + width * nrm
    return np.concatenate([chain, outer[::-1]])


def tab_section(chain, width, piece_section):
    """The tab along ``chain`` as a CrossSection, minus its own piece."""
    loop = tab_polygon(chain, width)
    if loop is None:
        return planar.empty()
    return planar.non_zero([loop]) - piece_section


def trim(pieces, tabs):
    """Tabs trimmed so that none overlaps any piece or an earlier tab: ``pieces`` and
    ``tabs`` are CrossSections in page coordinates; returns the trimmed tabs."""
    occupied = planar.union(pieces)
    out = []
    for tab in tabs:
        kept = tab - occupied
        out.append(kept)
        occupied = planar.union([occupied, kept])
    return out
