"""Knot lines of the level-set computation (section 2.2.1): step 4 of ``core.solve.contours``.

Across knot lines (Bezier piece boundaries) the function may jump (a biquadratic
surface's |L| is discontinuous there): each knot line is treated as a thin strip where
the two sides' values are blended, whose contour runs along the line wherever the two
sides disagree; where they agree the strip only joins the crossings of both sides.

Pieces are indexed ``(i, j)`` on the ``S0 x S1`` piece grid (flat index i * S1 + j).
"""
import numpy as np

from .contour_cells import BOTTOM, LEFT, RIGHT, TOP


# -------------------------------------------------------------------------- strips
def _strips(seg, nodes, graph, geo, S0, S1):
    """Knot lines between Bezier pieces as thin strips (``core.solve.contours``, step 4)."""
    full = np.int64(1) << geo.D
    s = nodes.seg
    # piece-boundary nodes: (piece, side of the piece, position along the side)
    onb = seg.other[s] < 0
    bnodes = np.flatnonzero(onb)
    code = seg.code[s[bnodes]]
    pid = seg.pid[s[bnodes]]
    pi, pj = np.divmod(pid, S1)
    pos = nodes.pos[bnodes] / float(full)
    # strip id: vertical strips (u = const) between (i-1, j) and (i, j): 'V', i, j
    # horizontal strips (v = const) between (i, j-1) and (i, j): 'H', i, j
    # A side = the lower/left piece, B side = the upper/right piece
    vert = (code == LEFT) | (code == RIGHT)
    si = np.where(code == LEFT, pi, np.where(code == RIGHT, pi + 1, pi))
    sj = np.where(code == BOTTOM, pj, np.where(code == TOP, pj + 1, pj))
    inner = np.where(vert, (si > 0) & (si < S0), (sj > 0) & (sj < S1))
    bnodes, vert, si, sj, pos = bnodes[inner], vert[inner], si[inner], sj[inner], pos[inner]
    # vertex values at piece corners: from the segments that end there
    corner = _piece_corner_values(seg, full, S0, S1)
    # strip ends: a crossing where the two sides' corner values disagree
    end_nodes = {}
    strips = []  # (kind, i, j)
    for i in range(1, S0):
        for j in range(S1):
            strips.append((1, i, j))
    for i in range(S0):
        for j in range(1, S1):
            strips.append((0, i, j))
    end_uv, end_key = [], []
    for vt, i, j in strips:
        if vt:  # u = bu[i], v from bv[j] to bv[j+1]; A = piece (i-1, j), B = (i, j)
            a_lo, a_hi = corner[(i - 1, j)][1, 0], corner[(i - 1, j)][1, 1]
            b_lo, b_hi = corner[(i, j)][0, 0], corner[(i, j)][0, 1]
            p_lo, p_hi = (geo.bu[i], geo.bv[j]), (geo.bu[i], geo.bv[j + 1])
        else:   # v = bv[j], u from bu[i] to bu[i+1]; A = (i, j-1), B = (i, j)
            a_lo, a_hi = corner[(i, j - 1)][0, 1], corner[(i, j - 1)][1, 1]
            b_lo, b_hi = corner[(i, j)][0, 0], corner[(i, j)][1, 0]
            p_lo, p_hi = (geo.bu[i], geo.bv[j]), (geo.bu[i + 1], geo.bv[j])
        for end, (va, vb, p) in enumerate(((a_lo, b_lo, p_lo), (a_hi, b_hi, p_hi))):
            if (va > 0) != (vb > 0):
                end_key.append((vt, i, j, end))
                end_uv.append(p)
    ids = graph.add_nodes(np.array(end_uv).reshape(-1, 2))
    for key, nid in zip(end_key, ids.tolist()):
        end_nodes[key] = nid
    # pair along each strip: events sorted along it, the strip's own ends first/last
    sid_all = np.where(vert, si * (S1 + 1) + sj, (S0 + 1) * (S1 + 1) + si * (S1 + 1) + sj)
    order = np.lexsort((pos, sid_all))
    bn, sid = bnodes[order], sid_all[order]
    groups = {}
    if bn.size:
        cuts = np.flatnonzero(np.r_[True, sid[1:] != sid[:-1]])
        for s0, s1 in zip(cuts, np.r_[cuts[1:], bn.size]):
            groups[int(sid[s0])] = bn[s0:s1].tolist()
    pa, pb = [], []
    for vt, i, j in strips:
        key = i * (S1 + 1) + j if vt else (S0 + 1) * (S1 + 1) + i * (S1 + 1) + j
        ev = groups.get(key, [])
        lo_end = end_nodes.get((vt, i, j, 0))
        hi_end = end_nodes.get((vt, i, j, 1))
        seq = ([lo_end] if lo_end is not None else []) + ev + (
            [hi_end] if hi_end is not None else [])
        for a, b in zip(seq[0::2], seq[1::2]):
            pa.append(a)
            pb.append(b)
    graph.connect(pa, pb)
    # corners where four pieces meet: pair the strip ends around the vertex
    ca, cb = [], []
    for i in range(1, S0):
        for j in range(1, S1):
            # pieces counter-clockwise: SW, SE, NE, NW and their values at this vertex
            vals = [corner[(i - 1, j - 1)][1, 1], corner[(i, j - 1)][0, 1],
                    corner[(i, j)][0, 0], corner[(i - 1, j)][1, 0]]
            # strips between consecutive pieces: S (vertical below), E (horizontal
            # right), N (vertical above), W (horizontal left), with their end at the vertex
            ends = [end_nodes.get((1, i, j - 1, 1)), end_nodes.get((0, i, j, 0)),
                    end_nodes.get((1, i, j, 0)), end_nodes.get((0, i - 1, j, 1))]
            present = [e for e in ends if e is not None]
            if len(present) == 2:
                ca.append(present[0])
                cb.append(present[1])
            elif len(present) == 4:
                # cut off the positive pieces: pair the two strips beside each of them
                if vals[0] > 0:   # SW and NE positive: (W, S) and (E, N)
                    ca += [ends[3], ends[1]]
                    cb += [ends[0], ends[2]]
                else:             # SE and NW positive: (S, E) and (N, W)
                    ca += [ends[0], ends[2]]
                    cb += [ends[1], ends[3]]
    graph.connect(ca, cb)


def _piece_corner_values(seg, full, S0, S1):
    """{(i, j): 2x2 array of the piece's values at its corners [u-end, v-end]} from the
    canonical segment end values."""
    out = {}
    pi, pj = np.divmod(seg.pid, S1)
    horiz = seg.orient == 0
    for which, val in ((0, seg.val0), (1, seg.val1)):
        U = np.where(horiz, seg.lo if which == 0 else seg.hi, seg.line)
        V = np.where(horiz, seg.line, seg.lo if which == 0 else seg.hi)
        cu = (U == 0) | (U == full)
        cv = (V == 0) | (V == full)
        sel = np.flatnonzero(cu & cv)
        for k in sel.tolist():
            key = (int(pi[k]), int(pj[k]))
            arr = out.setdefault(key, np.zeros((2, 2)))
            arr[int(U[k] == full), int(V[k] == full)] = val[k]
    for i in range(S0):
        for j in range(S1):
            out.setdefault((i, j), np.zeros((2, 2)))
    return out

