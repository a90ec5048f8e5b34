"""Passes ordered into a zig-zag with links (thesis 5.2, Def. 5.2 counts cutting motion
only; links and retractions are reported beside it).

Passes are taken per surface in order of their fixed parameter, each travelled in the
direction whose start is nearer the previous end (alternating on full-width passes).
Two consecutive passes of one surface that end and start at the same running parameter
are joined on the surface: along the offset's cross isocurve at that parameter (a feed
move on the tool-centre surface, so as safe as the passes; with the manufacturing offset
Ô the link is checked against the whole model like a pass and replaced by a retract when
it fails). Otherwise the tool retracts
to the safe height, moves there at rapid, and plunges at the plunge feed.
"""
import numpy as np

from .flatten import flatten_isocurves
from .spacing import RunningNet


class Move:
    """``kind``: 'cut' (a pass), 'link' (feed along the surface), 'retract' and 'rapid'
    (G0), 'plunge' (feed down); ``points`` (n, 3) tool-tip positions, the first being
    the previous move's last; ``cut``: the :class:`Pass` of a 'cut' move (as travelled)."""

    def __init__(self, kind, points, cut=None):
        self.kind, self.points, self.cut = kind, np.asarray(points, float), cut

    @property
    def length(self):
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


class Toolpath:
    """Ordered moves with lengths and a time estimate at the feeds."""

    def __init__(self, moves, safe_height, feed, plunge_feed, rapid, info):
        self.moves, self.safe_height = moves, float(safe_height)
        self.feed, self.plunge_feed, self.rapid = feed, plunge_feed, rapid
        self.info = info

    def length(self, *kinds):
        return float(sum(m.length for m in self.moves if m.kind in kinds))

    @property
    def cutting_length(self):
        return self.length("cut", "link")

    @property
    def air_length(self):
        return self.length("retract", "rapid", "plunge")

    @property
    def time(self):
        """Estimated seconds (lengths in scene units, feeds in scene units per minute)."""
        return 60.0 * (self.cutting_length / self.feed + self.length("plunge") / self.plunge_feed
                       + self.length("retract", "rapid") / self.rapid)

    @property
    def retracts(self):
        return sum(m.kind == "retract" for m in self.moves)


def _surface_links(requests, r, up, chord_tol):
    """Tip polylines of the surface links ``(offset, fixed_axis, t, s0, s1)``: each the
    offset's cross isocurve at running parameter t (the other parameter runs) from the
    fixed value s0 to s1, flattened in one batch per offset and axis."""
    groups = {}
    for i, (offset, fixed_axis, *_) in enumerate(requests):
        groups.setdefault((id(offset), fixed_axis), []).append(i)
    links = [None] * len(requests)
    for index in groups.values():
        offset, fixed_axis = requests[index[0]][:2]
        t, s0, s1 = (np.array([requests[i][k] for i in index]) for k in (2, 3, 4))
        # the cross isocurves run along the passes' fixed parameter
        net = RunningNet(offset, fixed_axis, fixed_bezier=False)
        flat = flatten_isocurves(net, t, np.minimum(s0, s1), np.maximum(s0, s1), chord_tol)
        for i, (centres, _) in zip(index, flat):
            _, _, _, a, b = requests[i]
            links[i] = (centres[::-1] if a > b else centres) - r * up
    return links


def _links_clear(links, r, up, info):
    """Per surface link: it keeps the passes' guarantee. With the manufacturing offset
    (``info['clearance']``) all links are checked like passes in one batch; otherwise they
    ride the same offset as the passes."""
    clearance = info.get("clearance")
    if clearance is None or not links:
        return [True] * len(links)
    counts = np.array([len(link) for link in links])
    group = np.repeat(np.arange(len(links)), counts)
    dense, seg, _ = clearance.densify(np.concatenate(links) + r * up, group)
    ok = clearance.clear(dense)
    return (np.bincount(group[seg][~ok], minlength=len(links)) == 0).tolist()


def order_passes(passes, info, safe_height=None, feed=1.0, plunge_feed=None, rapid=None):
    """Zig-zag order and links of ``finishing_passes`` output. Feeds in scene units per
    minute; ``safe_height`` (tip z for rapids) defaults to the highest tip plus the tool
    radius."""
    if not passes:
        raise ValueError("no passes to order")
    r, up = info["radius"], info["up"]
    top = max(float((p.tips @ up).max()) for p in passes)
    clearance = info.get("clearance")
    if clearance is not None:  # rapids also pass over what the passes do not reach
        top = max(top, clearance.top)
    safe = top + r if safe_height is None else float(safe_height)
    if safe < top:
        raise ValueError(f"safe height {safe:g} is below the highest tool tip or model "
                         f"point {top:g}")
    feed = float(feed)
    plunge_feed = feed if plunge_feed is None else float(plunge_feed)
    rapid = 10.0 * feed if rapid is None else float(rapid)
    if min(feed, plunge_feed, rapid) <= 0:
        raise ValueError("feeds must be positive")
    ordered = sorted(passes, key=lambda p: (p.surface, p.fixed, min(p.span)))

    def lift(point):
        return point + (safe - float(point @ up)) * up

    # the travel direction of each pass, and the surface links the zig-zag may use
    travelled, links = [], {}
    prev = None
    for p in ordered:
        if prev is not None and np.linalg.norm(p.tips[-1] - prev.tips[-1]) < \
                np.linalg.norm(p.tips[0] - prev.tips[-1]):
            p = p.reversed()
        if prev is not None and prev.surface == p.surface and prev.span[1] == p.span[0]:
            links[len(travelled)] = (info["offsets"][p.surface],
                                     1 if p.direction == "u" else 0, p.span[0],
                                     prev.fixed, p.fixed)
        travelled.append(p)
        prev = p
    links = dict(zip(links, _surface_links(list(links.values()), r, up, info["chord_tol"])))
    usable = dict(zip(links, _links_clear(list(links.values()), r, up, info)))
    moves = []
    prev = None
    for k, p in enumerate(travelled):
        if prev is None:
            start = lift(p.tips[0])
            moves.append(Move("rapid", [start, start]))
            moves.append(Move("plunge", [start, p.tips[0]]))
        elif usable.get(k, False):
            moves.append(Move("link", links[k]))
        else:
            a, b = lift(prev.tips[-1]), lift(p.tips[0])
            moves += [Move("retract", [prev.tips[-1], a]), Move("rapid", [a, b]),
                      Move("plunge", [b, p.tips[0]])]
        moves.append(Move("cut", p.tips, p))
        prev = p
    end = lift(prev.tips[-1])
    moves.append(Move("retract", [prev.tips[-1], end]))
    return Toolpath(moves, safe, feed, plunge_feed, rapid, info)
