"""Fold lines inside a flat piece: its interior triangle edges (the rulings and the quad
diagonals of the unrolled strip, Fig. 5.12) where the paper bends by at least a threshold
angle, each a mountain or a valley fold by the sign of the dihedral angle.

Signs are as seen from the printed side. A triangle's printed-side normal in 3-D is its
normal (b - a) × (c - a) times the sign of its orientation on paper (the page shows the
side whose normal points at the viewer). Across an interior edge of triangles T1, T2, the
fold is a *mountain* (the crease points at the viewer) when T2's far vertex lies behind
T1's plane, i.e. below it along T1's printed-side normal, and a *valley* when it lies in
front. The layout prints the side of the surface normal (``paper.print_along_normal``),
the outside of a model whose normals point out; a glue tab folds behind the neighbour it
is glued to, away from the printed side, so its hinge is a mountain fold (``TAB_FOLD``).
"""
import numpy as np

MOUNTAIN, VALLEY = "mountain", "valley"
TAB_FOLD = MOUNTAIN


def interior_edges(triangles):
    """``(edges (E, 2), t1 (E,), t2 (E,))``: the vertex pairs shared by two triangles and
    the two triangles of each."""
    tri = np.asarray(triangles)
    sides = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    owner = np.tile(np.arange(len(tri)), 3)
    key = np.sort(sides, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, owner = key[order], owner[order]
    twin = np.flatnonzero(np.all(key[1:] == key[:-1], axis=1))
    return key[twin], owner[twin], owner[twin + 1]


def crease_angles(points3d, points2d, triangles):
    """Interior edges with their signed fold angles (radians, > 0 mountain, < 0 valley,
    as seen from the printed side): ``(edges (E, 2), angles (E,))``."""
    edges, t1, t2 = interior_edges(triangles)
    tri = np.asarray(triangles)
    p3 = points3d[tri]
    p2 = points2d[tri]
    side = np.sign((p2[:, 1, 0] - p2[:, 0, 0]) * (p2[:, 2, 1] - p2[:, 0, 1])
                   - (p2[:, 1, 1] - p2[:, 0, 1]) * (p2[:, 2, 0] - p2[:, 0, 0]))
    normal = np.cross(p3[:, 1] - p3[:, 0], p3[:, 2] - p3[:, 0]) * side[:, None]
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    n1, n2 = normal[t1], normal[t2]
    angle = np.arctan2(np.linalg.norm(np.cross(n1, n2), axis=1), np.einsum("ij,ij->i", n1, n2))
    # far vertex of T2: the one not on the edge
    far = tri[t2][np.arange(len(t2)), np.argmax(_not_on_edge(tri[t2], edges), axis=1)]
    height = np.einsum("ij,ij->i", n1, points3d[far] - points3d[edges[:, 0]])
    return edges, np.where(height < 0, angle, -angle)


def _not_on_edge(tri, edges):
    """(E, 3) mask of the vertex of each triangle that is not an end of its edge."""
    return (tri != edges[:, :1]) & (tri != edges[:, 1:])


def creases(piece, threshold):
    """Fold lines of a FlatPiece bending by at least ``threshold`` radians:
    ``[(vertex pair (2,), style)]``."""
    if len(piece.triangles) < 2:
        return []
    edges, angles = crease_angles(piece.points3d, piece.points2d, piece.triangles)
    keep = np.abs(angles) >= threshold
    return [(e, MOUNTAIN if a > 0 else VALLEY) for e, a in zip(edges[keep], angles[keep])]
