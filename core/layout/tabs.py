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


# A tab keeping less than this share of its area after trimming is too narrow to glue:
# the other side of its seam is tried (``place_tabs``).
USEFUL_SHARE = 0.5
GONE_AREA = 1e-6  # mm²: a tab trimmed to less is gone (as on the page)


def _kept_shares(chains, width, section):
    """The tabs along ``chains`` of one piece (``tab_section``) and the share of each
    tab's area left after trimming it as the page will (``trim``: minus the piece and
    the piece's earlier tabs; other pieces never reach a tab, the packing keeps them off
    the piece with its tabs)."""
    raw = [tab_section(chain, width, section) for chain in chains]
    kept = trim([section], raw)
    full = [planar.non_zero([loop]).area() if loop is not None else 0.0
            for loop in (tab_polygon(chain, width) for chain in chains)]
    shares = [k.area() / f if f > 0 and k.area() > GONE_AREA else 0.0
              for k, f in zip(kept, full)]
    return raw, shares


def place_tabs(sides, chains, sections, width):
    """One tab per seam, moved to the seam's other side where trimming would leave it too
    narrow to glue (below ``USEFUL_SHARE`` of its area) and the other side keeps enough.
    ``sides``: SeamSide list, ``tab`` set (``seams.assign_tabs``), flipped here when a
    tab moves; ``chains[i]``: side i's polyline on its flat piece (mm, counter-clockwise
    along the piece); ``sections[p]``: piece p's CrossSection. A moved tab comes last on
    its new piece, so it is trimmed by that piece's tabs and takes nothing from them.
    Returns ``(tabs, moved, narrow)``: per piece the ``(side index, tab CrossSection)``
    pairs in trimming order, the labels of the seams whose tab moved, and those of the
    seams whose tab is too narrow on both sides (it stays where it was: e.g. the cut
    closing a cone that unrolls to nearly a full disc, both sides facing each other)."""
    order, mate = {}, {}
    by_seam = {}
    for i, side in enumerate(sides):
        by_seam.setdefault(side.seam, []).append(i)
        if side.tab:
            order.setdefault(side.piece, []).append(i)
    for pair in by_seam.values():
        if len(pair) == 2:
            mate[pair[0]], mate[pair[1]] = pair[1], pair[0]
    cache = {}

    def shares(piece, indices):
        key = (piece, tuple(indices))
        if key not in cache:
            raw, kept = _kept_shares([chains[i] for i in indices], width, sections[piece])
            cache[key] = (raw, dict(zip(indices, kept)))
        return cache[key]

    moved, narrow = [], []
    for seam in sorted(by_seam):
        tabbed = [i for i in by_seam[seam] if sides[i].tab]
        if len(tabbed) != 1 or tabbed[0] not in mate:
            continue
        i = tabbed[0]
        j, p = mate[i], sides[i].piece
        mine = shares(p, order[p])[1][i]
        if mine >= USEFUL_SHARE:
            continue
        q = sides[j].piece
        rest = [k for k in order[p] if k != i]
        trial = (rest if q == p else order.get(q, [])) + [j]
        if shares(q, trial)[1][j] >= USEFUL_SHARE:
            sides[i].tab, sides[j].tab = False, True
            order[p] = rest
            order[q] = trial
            moved.append(seam)
        else:
            narrow.append(seam)
    tabs = {}
    for piece, indices in order.items():
        if indices:
            tabs[piece] = list(zip(indices, shares(piece, indices)[0]))
    return tabs, moved, narrow
