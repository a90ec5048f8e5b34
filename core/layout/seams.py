"""Seams between flat pieces: stretches of piece boundaries that are one curve in 3-D.

Neighbouring strips of one surface share their rail vertices exactly (``refine_rails``),
but neighbouring *patches* only share their boundary curve: one patch may meet it with a
refined rail, the other with the straight ends of its rulings. So boundary edges are
matched geometrically (Fig. 5.14 needs a tab and a label on every seam): an edge of
piece p lies on piece q's boundary when its five test points (ends, quarters, middle)
are all within d_p + d_q of q's boundary polyline and it runs along the nearest edge
there (|cos| ≥ ``PARALLEL``, either direction: patches need not agree on orientation).
d_p = strip bound + chord bound of piece p: the piece's boundary polyline is within its
chord bound of the strip and the strip within its bound of the surface, so two
polylines of one 3-D boundary curve are within d_p + d_q of each other.

An edge may lie along another piece for part of its length only: a long straight
ruling end of p against a refined rail of q covering a stretch of it, or against the
ruling ends of two pieces of q's surface split at other parameters. Such an edge (no
partner, the projections of q's parallel edges onto it covering a stretch longer than
d_p + d_q) is cut at the ends of that stretch, tentatively; a cut that then separates
stretches matched to different pieces (or a matched one from a free one) becomes a new
outline vertex (``FlatPiece.insert_outline_vertex``: its 3-D and flat points the same
affine combination of the straight edge's ends, so both parts keep their lengths
exactly) and the edges are matched again. The ends of the stretch are projections of
q's vertices, which lie on the shared 3-D curve, so both sides of the seam have equal
length up to the chords' deviation from it. Where nothing is cut the pieces and the
seams are those of the plain matching.

Candidates come from a grid hash of points sampled along every boundary edge (spacing
h, cells of d_max + h: an edge within d of a test point has a sample in one of the 27
neighbouring cells); all of it is vectorised. Consecutive edges of a piece with the same
partner piece form one seam side; two sides are one seam when each holds the other's
nearest edges. A closed surface's strip meets itself where vertices coincide (to 1e-9 of
the model): such self-seams are matched only exactly, so the two rails of a strip
converging at a pole are not taken for a seam.
"""
import numpy as np

from .. import budget

PARALLEL = 0.7  # |cos| between matched edges (≈ 45°)
TESTS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])  # test points along each edge
MIDDLE = 2  # index of the middle test point
EXACT = 1e-9  # relative to the model size: coincident vertices (self-seams)


class SeamSide:
    """One side of a seam: ``piece`` index, ``vertices`` (indices into the piece's
    points, in outline order), ``seam`` label number, ``tab`` True on the tabbed side."""

    def __init__(self, piece, vertices, seam, tab=False):
        self.piece, self.vertices, self.seam, self.tab = piece, vertices, seam, tab

    def length(self, pieces):
        chain = pieces[self.piece].points3d[self.vertices]
        return float(np.linalg.norm(np.diff(chain, axis=0), axis=1).sum())


class _Edges:
    """Every boundary edge of every piece: ends ``a``, ``b`` (E, 3), ``piece``, ``index``
    (position in its outline), ``first`` (offset of each piece's edges), ``reach``
    (d_p per edge)."""

    def __init__(self, pieces):
        a, b, piece, index, reach, first = [], [], [], [], [], [0]
        for p, fp in enumerate(pieces):
            loop = fp.points3d[fp.outline]
            a.append(loop)
            b.append(np.roll(loop, -1, axis=0))
            piece.append(np.full(len(loop), p))
            index.append(np.arange(len(loop)))
            reach.append(np.full(len(loop), fp.strip.bound + fp.chord_bound))
            first.append(first[-1] + len(loop))
        self.a, self.b = np.concatenate(a), np.concatenate(b)
        self.piece, self.index = np.concatenate(piece), np.concatenate(index)
        self.reach, self.first = np.concatenate(reach), np.array(first)


def _point_segment(points, a, b):
    """Distances from points (n, 3) to segments a-b (n, 3), row by row."""
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", points - a, d) / np.maximum(dd, 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - a - t[:, None] * d, axis=1)


def _candidates(edges, h, cell):
    """Unique edge pairs (e, f), e != f, with a sample of f within one cell of a sample
    of e (samples every ≤ h along each edge)."""
    length = np.linalg.norm(edges.b - edges.a, axis=1)
    count = np.ceil(length / h).astype(np.int64) + 1
    budget.check(int(count.sum()) * 27 * 64, "matching seams between pieces",
                 "raise the tolerance")
    owner = np.repeat(np.arange(len(length)), count)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    t = (np.arange(owner.size) - start[owner]) / np.maximum(count[owner] - 1, 1)
    pts = edges.a[owner] + t[:, None] * (edges.b - edges.a)[owner]
    ijk = np.floor(pts / cell).astype(np.int64)
    ijk -= ijk.min(axis=0)
    span = ijk.max(axis=0) + 3
    key = (ijk[:, 0] * span[1] + ijk[:, 1]) * span[2] + ijk[:, 2]
    order = np.argsort(key, kind="stable")
    sorted_key, sorted_owner = key[order], owner[order]
    pairs = []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                # each neighbour cell is one pass over every sample (seconds on a fine
                # model: a fuzz layout ran 3.5 s past its limit here)
                budget.tick("matching seams between pieces")
                want = key + (dx * span[1] + dy) * span[2] + dz
                lo = np.searchsorted(sorted_key, want, "left")
                hi = np.searchsorted(sorted_key, want, "right")
                n = hi - lo
                rows = np.repeat(np.arange(key.size), n)
                offs = np.arange(rows.size) - np.repeat(np.cumsum(n) - n, n)
                f = sorted_owner[lo[rows] + offs]
                pairs.append(np.unique(owner[rows] * len(length) + f))
    code = np.unique(np.concatenate(pairs))
    e, f = code // len(length), code % len(length)
    keep = e != f
    return e[keep], f[keep]


def _pairs(edges, size):
    """Candidate edge pairs (e, f) with their matching distance ``limit`` (d_p + d_q;
    coincidence for a piece meeting itself), ``same`` piece flags, directions de, df and
    the cosine between them."""
    reach_max = float(edges.reach.max())
    lengths = np.linalg.norm(edges.b - edges.a, axis=1)
    eps = EXACT * max(size, 1e-300)
    h = max(reach_max, 0.5 * float(np.median(lengths)), eps)
    e, f = _candidates(edges, h, reach_max + h + eps)
    same = edges.piece[e] == edges.piece[f]
    limit = np.where(same, eps, edges.reach[e] + edges.reach[f] + eps)
    de, df = edges.b[e] - edges.a[e], edges.b[f] - edges.a[f]
    cos = np.einsum("ij,ij->i", de, df) / np.maximum(
        np.linalg.norm(de, axis=1) * np.linalg.norm(df, axis=1), 1e-300)
    return e, f, same, limit, de, df, cos


def _partners(edges, pairs):
    """Per edge: the partner piece (-1: none) and the partner edge (global index) nearest
    to its middle; ``pairs`` from ``_pairs``."""
    lengths = np.linalg.norm(edges.b - edges.a, axis=1)
    e, f, same, limit, de, df, cos = pairs
    # (test point, candidate) distances: a test point is covered by piece q when some
    # candidate edge of q is within the limit
    dist = np.stack([_point_segment(edges.a[e] + t * de, edges.a[f], edges.b[f])
                     for t in TESTS], axis=1)
    ok_dir = np.where(same, cos <= -PARALLEL, np.abs(cos) >= PARALLEL)
    # per (e, q): every test point covered, the middle one by a parallel edge
    q = edges.piece[f]
    n_pieces = int(edges.piece.max()) + 1
    group = e * n_pieces + q
    uniq, inverse = np.unique(group, return_inverse=True)
    covered = np.zeros((uniq.size, len(TESTS)), dtype=bool)
    np.logical_or.at(covered, inverse, dist <= limit[:, None])
    # the middle test point must be covered by an edge running along e
    mid = np.where(ok_dir & (dist[:, MIDDLE] <= limit), dist[:, MIDDLE], np.inf)
    best_mid = np.full(uniq.size, np.inf)
    np.minimum.at(best_mid, inverse, mid)
    # how far q's boundary is from e: the max over test points of the nearest candidate
    nearest = np.full((uniq.size, len(TESTS)), np.inf)
    np.minimum.at(nearest, inverse, dist)
    worst = nearest.max(axis=1)
    good = covered.all(axis=1) & np.isfinite(best_mid)
    # per edge: the matching piece whose boundary is nearest
    partner_piece = np.full(len(lengths), -1)
    partner_edge = np.full(len(lengths), -1)
    ge, gq = uniq // n_pieces, uniq % n_pieces
    score = np.where(good, worst, np.inf)
    order = np.lexsort((score, ge))
    first = order[np.r_[True, ge[order][1:] != ge[order][:-1]]]
    first = first[np.isfinite(score[first])]
    partner_piece[ge[first]] = gq[first]
    # the nearest parallel edge at the middle: the seam's partner edge
    chosen = np.isin(group, uniq[first]) & (mid == best_mid[inverse])
    partner_edge[e[chosen]] = f[chosen]
    return partner_piece, partner_edge


def _overlap_cuts(edges, pairs, partner_piece):
    """Where edges only partly along another piece should be cut: ``(edge, t)`` arrays,
    t the fraction along the edge, sorted by edge then t.

    For an edge e of piece p without a partner and an edge f of a piece q ≠ p running
    along it (|cos| ≥ ``PARALLEL``): their overlap is the projection of f onto e clipped
    to e, where both its ends on e are within the limit of f (the distance to a segment
    is convex along e, so all of it is). Over q, the overlap runs from the first such
    start to the last such end: its ends are e's ends or projections of q's vertices,
    points of the same 3-D boundary curve. An overlap longer than the limit is cut off at
    its ends inside e (each cut more than the limit from e's ends and from the previous
    cut); ``find_seams`` keeps a cut only where it separates stretches matched
    differently."""
    e, f, same, limit, de, df, cos = pairs
    keep = ~same & (partner_piece[e] < 0) & (np.abs(cos) >= PARALLEL)
    e, f, limit, de = e[keep], f[keep], limit[keep], de[keep]
    if e.size == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    a_e = edges.a[e]
    dd = np.maximum(np.einsum("ij,ij->i", de, de), 1e-300)
    ta = np.einsum("ij,ij->i", edges.a[f] - a_e, de) / dd
    tb = np.einsum("ij,ij->i", edges.b[f] - a_e, de) / dd
    t_lo = np.clip(np.minimum(ta, tb), 0.0, 1.0)
    t_hi = np.clip(np.maximum(ta, tb), 0.0, 1.0)
    along = ((_point_segment(a_e + t_lo[:, None] * de, edges.a[f], edges.b[f]) <= limit)
             & (_point_segment(a_e + t_hi[:, None] * de, edges.a[f], edges.b[f]) <= limit)
             & (t_hi > t_lo))
    t_lo, t_hi = np.where(along, t_lo, np.inf), np.where(along, t_hi, -np.inf)
    q = edges.piece[f]
    n_pieces = int(edges.piece.max()) + 1
    uniq, inverse = np.unique(e * n_pieces + q, return_inverse=True)
    lo, hi = np.full(uniq.size, np.inf), np.full(uniq.size, -np.inf)
    np.minimum.at(lo, inverse, t_lo)
    np.maximum.at(hi, inverse, t_hi)
    reach = np.zeros(uniq.size)
    np.maximum.at(reach, inverse, limit)
    edge = uniq // n_pieces
    length = np.linalg.norm(edges.b[edge] - edges.a[edge], axis=1)
    margin = reach / np.maximum(length, 1e-300)  # the limit as a fraction of the edge
    stretch = np.isfinite(lo) & np.isfinite(hi) & (hi - lo > margin)
    cut_edge = np.concatenate([edge[stretch], edge[stretch]])
    cut_t = np.concatenate([lo[stretch], hi[stretch]])
    cut_margin = np.concatenate([margin[stretch], margin[stretch]])
    inside = (cut_t > cut_margin) & (cut_t < 1.0 - cut_margin)
    cut_edge, cut_t, cut_margin = cut_edge[inside], cut_t[inside], cut_margin[inside]
    if cut_edge.size == 0:
        return cut_edge, cut_t
    order = np.lexsort((cut_t, cut_edge))
    cut_edge, cut_t, cut_margin = cut_edge[order], cut_t[order], cut_margin[order]
    # cuts of one edge closer than the limit are one cut (the first)
    apart = np.r_[True, (cut_edge[1:] != cut_edge[:-1])
                  | (cut_t[1:] - cut_t[:-1] > cut_margin[1:])]
    return cut_edge[apart], cut_t[apart]


class _CutEdges:
    """``edges`` with edge ``cut_edge[k]`` cut at fraction ``cut_t[k]`` (sorted by edge,
    then t): the same fields as ``_Edges`` for matching, and ``parent`` (the edge each
    sub-edge is part of)."""

    def __init__(self, edges, cut_edge, cut_t):
        n = len(edges.a)
        count = np.bincount(cut_edge, minlength=n) + 1
        self.parent = np.repeat(np.arange(n), count)
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        # the breakpoints 0, cuts..., 1 of every edge, in order
        breaks = np.zeros(len(self.parent) + n)
        slot = start + np.arange(n)  # where each edge's 0 goes
        breaks[slot + count] = 1.0
        first_cut = np.searchsorted(cut_edge, np.arange(n), "left")
        rank = np.arange(len(cut_edge)) - first_cut[cut_edge]
        breaks[slot[cut_edge] + 1 + rank] = cut_t
        sub = np.arange(len(self.parent)) - start[self.parent]
        t0 = breaks[slot[self.parent] + sub]
        t1 = breaks[slot[self.parent] + sub + 1]
        a, b = edges.a[self.parent], edges.b[self.parent]
        self.a = a + t0[:, None] * (b - a)
        self.b = a + t1[:, None] * (b - a)
        self.piece, self.reach = edges.piece[self.parent], edges.reach[self.parent]
        self.first_sub = start


def _useful_cuts(edges, size, cut_edge, cut_t):
    """The cuts that separate stretches matched to different pieces (tentatively matched
    with every cut made): a boolean per cut."""
    cut = _CutEdges(edges, cut_edge, cut_t)
    partner, _ = _partners(cut, _pairs(cut, size))
    first_cut = np.searchsorted(cut_edge, np.arange(len(edges.a)), "left")
    rank = np.arange(len(cut_edge)) - first_cut[cut_edge]
    before = cut.first_sub[cut_edge] + rank  # the sub-edge ending at the cut
    return partner[before] != partner[before + 1]


def _cut_partly_shared(pieces, edges, size, pairs, partner_piece):
    """Split the outline edges that lie only partly along another piece at the ends of
    the overlap (``FlatPiece.insert_outline_vertex``), so that the shared stretch can be
    a seam side; True when a piece changed."""
    cut_edge, cut_t = _overlap_cuts(edges, pairs, partner_piece)
    if cut_edge.size == 0:
        return False
    useful = _useful_cuts(edges, size, cut_edge, cut_t)
    cut_edge, cut_t = cut_edge[useful], cut_t[useful]
    changed = False
    # last edge first, last cut first, so that the outline positions still to cut stay
    # valid; after a cut at t' the part left to cut is the edge's [0, t']
    for k in range(len(cut_edge) - 1, -1, -1):
        e = int(cut_edge[k])
        later = k + 1 < len(cut_edge) and int(cut_edge[k + 1]) == e
        t = cut_t[k] / cut_t[k + 1] if later else cut_t[k]
        piece = pieces[int(edges.piece[e])]
        changed |= piece.insert_outline_vertex(int(edges.index[e]), float(t)) is not None
    return changed


def _runs(flags):
    """Maximal runs of consecutive True positions in a cyclic boolean array: list of
    index arrays (a run may wrap around the end)."""
    n = len(flags)
    if flags.all():
        return [np.arange(n)]
    start = int(np.argmin(flags))  # a False position: runs cannot wrap past it
    order = (np.arange(n) + start) % n
    runs, current = [], []
    for i in order:
        if flags[i]:
            current.append(i)
        elif current:
            runs.append(np.array(current)), current.clear()
    if current:
        runs.append(np.array(current))
    return runs


def _split_self(run, partner_edges):
    """A run of a piece meeting itself split where it reaches an edge that is the
    partner of one already in it (the two sides of a closing seam)."""
    parts, current, mine = [], [run[0]], {int(partner_edges[0])}
    for edge, partner in zip(run[1:], partner_edges[1:]):
        if int(edge) in mine:
            parts.append(np.array(current))
            current, mine = [], set()
        current.append(edge)
        mine.add(int(partner))
    parts.append(np.array(current))
    return parts


def find_seams(pieces, size):
    """Seam sides of ``pieces`` (FlatPiece list); ``size`` is the model's extent. Returns
    a list of SeamSide, two per seam, with the same label; ``tab`` is not set yet
    (``assign_tabs``). Edges lying only partly along another piece get new outline
    vertices at the ends of the shared stretch (the pieces are changed in place; a second
    call finds nothing more to cut)."""
    if not pieces:
        return []
    edges = _Edges(pieces)
    pairs = _pairs(edges, size)
    partner_piece, partner_edge = _partners(edges, pairs)
    if _cut_partly_shared(pieces, edges, size, pairs, partner_piece):
        edges = _Edges(pieces)
        partner_piece, partner_edge = _partners(edges, _pairs(edges, size))
    runs = []  # (piece, partner piece, local edge indices, global partner edges)
    for p in range(len(pieces)):
        lo, hi = edges.first[p], edges.first[p + 1]
        mine, theirs = partner_piece[lo:hi], partner_edge[lo:hi]
        for q in np.unique(mine[mine >= 0]):
            for run in _runs(mine == q):
                parts = _split_self(run, theirs[run] - lo) if q == p else [run]
                for part in parts:
                    runs.append((p, int(q), part, theirs[part]))
    # a run's mate: the run on its partner piece holding most of its partner edges
    # whose own partner edges are in this run (mutual)
    holder = {}
    for r, (p, q, part, theirs) in enumerate(runs):
        for edge in edges.first[p] + part:
            holder[int(edge)] = r
    sides, label = [], 0
    done = set()
    for r, (p, q, part, theirs) in enumerate(runs):
        if r in done:
            continue
        votes = [holder.get(int(f), -1) for f in theirs]
        votes = [v for v in votes if v >= 0 and v != r and runs[v][1] == p]
        if not votes:
            continue
        mate = max(set(votes), key=votes.count)
        back = [holder.get(int(f), -1) for f in runs[mate][3]]
        if mate in done or r not in back:
            continue
        done.update((r, mate))
        label += 1
        for side in (r, mate):
            piece, _, local, _ = runs[side]
            loop = pieces[piece].outline
            vertices = np.concatenate([loop[local], loop[(local[-1:] + 1) % len(loop)]])
            sides.append(SeamSide(piece, vertices, label))
    return sides


def assign_tabs(sides, pieces):
    """One tab per seam, balanced over the pieces: seams longest first, each tab to the
    side whose piece has so far the smaller tabbed share of its seam length (ties: the
    later piece in assembly order), so that along a piece's boundary tabs and tab-free
    seams alternate rather than one piece getting all tabs and its neighbour none; then
    single flips repair the pieces still left with all tabs or none where they can."""
    total, tabbed = {}, {}
    length = [side.length(pieces) for side in sides]
    for side, ell in zip(sides, length):
        total[side.piece] = total.get(side.piece, 0.0) + ell
    by_seam = {}
    for i, side in enumerate(sides):
        by_seam.setdefault(side.seam, []).append(i)
    order = sorted(by_seam, key=lambda s: (-max(length[i] for i in by_seam[s]), s))
    for seam in order:
        pair = by_seam[seam]

        def share(i):
            piece = sides[i].piece
            return tabbed.get(piece, 0.0) / max(total[piece], 1e-300)

        pick = min(pair, key=lambda i: (round(share(i), 9), -sides[i].piece, -i))
        for i in pair:
            sides[i].tab = i == pick
        tabbed[sides[pick].piece] = tabbed.get(sides[pick].piece, 0.0) + length[pick]
    _repair(sides, by_seam)
    return sides


def _lopsided(tabs):
    return len(tabs) >= 2 and (all(tabs) or not any(tabs))


def _repair(sides, by_seam):
    """Flip single seams of pieces left with all tabs or none, where the flip leaves
    neither piece lopsided (each flip removes at least one lopsided piece and adds none,
    so the loop ends)."""
    of_piece = {}
    for i, side in enumerate(sides):
        of_piece.setdefault(side.piece, []).append(i)

    def tabs(piece):
        return [sides[i].tab for i in of_piece[piece]]

    changed = True
    while changed:
        changed = False
        for piece, own in of_piece.items():
            if not _lopsided(tabs(piece)):
                continue
            for i in own:
                pair = by_seam[sides[i].seam]
                other = next(j for j in pair if j != i)
                partner = sides[other].piece
                if partner == piece:
                    continue
                before = _lopsided(tabs(partner))
                sides[i].tab, sides[other].tab = sides[other].tab, sides[i].tab
                if not _lopsided(tabs(piece)) and (before or not _lopsided(tabs(partner))):
                    changed = True
                    break
                sides[i].tab, sides[other].tab = sides[other].tab, sides[i].tab
