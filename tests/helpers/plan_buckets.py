"""Plan-view buckets of sample points for the toolpath tests (an oracle helper,
independent of core.toolpath.dropcutter): the sample points whose plan distance to a query
may be below the cell size."""
import numpy as np


class PlanBuckets:
    """Points (N, 3) hashed on a plan grid of cell ``cell``."""

    def __init__(self, points, cell):
        self.points, self.cell = np.asarray(points, float), float(cell)
        ij = np.floor(self.points[:, :2] / self.cell).astype(np.int64)
        self.lo = ij.min(0) - 1
        ij -= self.lo
        self.width = int(ij[:, 1].max()) + 3
        key = ij[:, 0] * self.width + ij[:, 1]
        self.order = np.argsort(key, kind="stable")
        self.keys = key[self.order]

    def near(self, xy):
        """(query index, point index) of every sample in the 3×3 cells around each query:
        all samples within plan distance ``cell``, and some more."""
        ij = np.floor(np.asarray(xy, float) / self.cell).astype(np.int64) - self.lo
        queries, hits = [], []
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                key = (ij[:, 0] + di) * self.width + ij[:, 1] + dj
                a = np.searchsorted(self.keys, key, "left")
                n = np.searchsorted(self.keys, key, "right") - a
                q = np.repeat(np.arange(len(key)), n)
                k = np.arange(len(q)) - np.repeat(np.cumsum(n) - n, n)
                queries.append(q)
                hits.append(self.order[np.repeat(a, n) + k])
        return np.concatenate(queries), np.concatenate(hits)
