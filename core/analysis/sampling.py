"""Analysis sampling: the options of an analysis, the parameter grids it samples and the
property values on them (``SourceAnalysis``); pure numpy, written into Blender meshes
by ``operators/analysis_write.py``.

World space: the operators read sources with ``splines_from_object(obj, world=True)``: the object
transform is applied to the homogeneous control points *before* any property is built,
because curvature depends on scale (a sphere scaled by 2 has K/4). Values are in scene
units of that world geometry.

Sampling: per axis either ``resolution`` intervals in every non-empty knot span (SPAN,
the breakpoints are samples) or ``resolution`` samples over the whole spline (SPLINE).
Parameters are rounded to float32 before anything is evaluated, so that ``freeform_uv``
(a float32 attribute) holds the exact parameter every value was computed at.

Shapes: a spline's grid is ``us`` (n_u,) x ``vs`` (n_v,); points (n_u, n_v, 3), values and
the undefined mask (n_u, n_v); flattened in vertex order ``iu * n_v + iv`` (v fastest).
"""
import builtins
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from .. import budget
from ..spline import Spline
from ..spline import basis as _basis
from . import properties

# Memory bound of one analysis run. A vertex costs about 250 bytes while it is built
# (float64 work grids, Blender's vertex, loop, edge and attribute storage).
MAX_VERTICES = 2_000_000
BYTES_PER_VERTEX = 250
MAX_PER_AXIS = 16384

RANGE_TOL = 1e-3      # relative tolerance of the exact range (the enclosure is always safe)

RESOLUTION_MODES = ("SPAN", "SPLINE")
RANGE_MODES = ("AUTO", "USER", "TRUE")
UP_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


class AnalysisError(ValueError):
    """Input the analysis refuses (the message says why and what the bound is)."""


# ------------------------------------------------------------------ options
@dataclass
class Options:
    """What to compute and how to colour it (stored as JSON on the result for Live)."""
    property: str = "GAUSSIAN"
    resolution_mode: str = "SPAN"
    resolution: int = 12
    range_mode: str = "AUTO"
    range_min: float = 0.0
    range_max: float = 1.0
    up_axis: str = "Z"
    range_tol: float = RANGE_TOL
    slope_angles: list = field(default_factory=list)   # STEEPNESS: degrees to contour
    regions: bool = True                               # TRICHOTOMY: lines and pieces

    def check(self):
        if self.property not in properties.PROPERTIES:
            raise AnalysisError(f"unknown property {self.property!r}; known: "
                                f"{', '.join(properties.PROPERTIES)}")
        if self.resolution_mode not in RESOLUTION_MODES:
            raise AnalysisError(f"resolution mode must be one of {RESOLUTION_MODES}")
        if self.range_mode not in RANGE_MODES:
            raise AnalysisError(f"range mode must be one of {RANGE_MODES}")
        if self.up_axis not in UP_AXES:
            raise AnalysisError(f"up axis must be one of {tuple(UP_AXES)}")
        minimum = 2 if self.resolution_mode == "SPLINE" else 1
        if int(self.resolution) < minimum:
            raise AnalysisError(f"resolution must be at least {minimum}")
        bad = [a for a in self.slope_angles if not 0.0 < float(a) < 90.0]
        if bad:
            raise AnalysisError(f"slope angle {bad[0]:g}: must lie strictly between 0 and "
                                "90 degrees")
        bad = [a for a in [self.range_min, self.range_max, *self.slope_angles]
               if not np.isfinite(float(a))]
        if bad:
            raise AnalysisError(f"{bad[0]!r} is not a finite number (range or slope angle)")
        if self.range_mode == "USER" and not self.range_max > self.range_min:
            raise AnalysisError(f"user range needs min < max, got [{self.range_min:g}, "
                                f"{self.range_max:g}]")
        return self

    def to_json(self):
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text):
        data = json.loads(text)
        known = {k: v for k, v in data.items() if k in cls.__dataclass_fields__}
        return cls(**known)

    @builtins.property  # the field ``property`` shadows the builtin in this class body
    def spec(self):
        """The registry entry of ``property`` (``core.analysis.PROPERTIES``)."""
        return properties.PROPERTIES[self.property]

    def build_options(self):
        """Keyword options of ``properties.build`` for this property (the registry's
        ``options``: the up axis of the steepness)."""
        values = {"up": UP_AXES[self.up_axis]}
        return {name: values[name] for name in self.spec.options}


# ------------------------------------------------------------------ sampling
def _round32(t):
    return np.unique(np.asarray(t, dtype=np.float32).astype(float))


def sample_parameters(spline, mode, resolution):
    """(us, vs): SPAN: ``resolution`` intervals in every non-empty knot span (ends and
    breakpoints included); SPLINE: ``resolution`` samples over each whole direction.
    Rounded to float32 (see the module docstring)."""
    out = []
    for axis in range(2):
        knots, order = spline.knots[axis], spline.orders[axis]
        if mode == "SPAN":
            breaks = _basis.breakpoints(knots, order)
            steps = np.linspace(0.0, 1.0, int(resolution) + 1)[:-1]
            t = (breaks[:-1, None] + np.diff(breaks)[:, None] * steps).ravel()
            t = np.append(t, breaks[-1])
        else:
            lo, hi = spline.domain[axis]
            t = np.linspace(lo, hi, int(resolution))
        out.append(_round32(t))
    return tuple(out)


def sample_counts(spline, mode, resolution):
    """(n_u, n_v) that ``sample_parameters`` would give, without building them."""
    counts = []
    for axis in range(2):
        if mode == "SPAN":
            spans = len(_basis.breakpoints(spline.knots[axis], spline.orders[axis])) - 1
            counts.append(spans * int(resolution) + 1)
        else:
            counts.append(int(resolution))
    return tuple(counts)


def check_budget(splines, mode, resolution):
    """Refuse sample grids beyond the memory bound, stating the bound."""
    total = 0
    for spline in splines:
        nu, nv = sample_counts(spline, mode, resolution)
        if max(nu, nv) > MAX_PER_AXIS:
            raise AnalysisError(f"{max(nu, nv):,} samples along one direction requested; "
                                f"the bound is {MAX_PER_AXIS:,}; lower the resolution")
        total += nu * nv
    budget.check(float(total) * BYTES_PER_VERTEX, f"an analysis mesh of {total:,} vertices",
                 "lower the resolution")
    if total > MAX_VERTICES:
        raise AnalysisError(
            f"{total:,} vertices requested; the bound is {MAX_VERTICES:,} vertices per run "
            f"(about {MAX_VERTICES * BYTES_PER_VERTEX // 2**20} MB); lower the resolution")
    return total


class _Positions:
    """Surface points on a fixed grid through cached basis matrices (one matrix product
    per update)."""

    def __init__(self, spline, us, vs):
        self.bu = _basis.basis_matrix(spline.knots[0], spline.orders[0], us)
        self.bv = _basis.basis_matrix(spline.knots[1], spline.orders[1], vs)
        self.rational = spline.rational

    def __call__(self, spline):
        c = spline.coefs
        nu, nv, d = c.shape
        tmp = (self.bu @ c.reshape(nu, nv * d)).reshape(len(self.bu), nv, d)
        hom = np.matmul(tmp.transpose(0, 2, 1), self.bv.T).transpose(0, 2, 1)
        if self.rational:
            return hom[..., :3] / hom[..., 3:]
        return hom


@dataclass
class SplineSample:
    """One spline of a source: its world-space spline, property surface and grid."""
    spline: Spline
    prop: object
    us: np.ndarray
    vs: np.ndarray
    points: np.ndarray = None       # (n_u, n_v, 3)
    values: np.ndarray = None       # (n_u, n_v), NaN where undefined
    undefined: np.ndarray = None    # (n_u, n_v) bool
    positions: object = None

    @property
    def shape(self):
        return len(self.us), len(self.vs)

    def evaluate(self, points=True):
        """Values (and points) on the grid: one grid call per component spline."""
        self.values, self.undefined = self.prop.evaluate_grid(self.us, self.vs)
        if points:
            if self.positions is None:
                self.positions = _Positions(self.spline, self.us, self.vs)
            self.points = self.positions(self.spline)
        return self


@dataclass
class SourceAnalysis:
    """A property of every spline of one source object."""
    source: str
    options: Options
    samples: list
    true_range: tuple = (np.nan, np.nan)
    bounded: bool = True
    tight: bool = True
    excluded: bool = False
    verdicts: list = field(default_factory=list)   # DEVELOPABILITY: one per spline
    warnings: list = field(default_factory=list)
    degenerate: list = field(default_factory=list)  # indices of degenerate splines

    @property
    def prop_id(self):
        return self.options.property

    @property
    def spec(self):
        return properties.PROPERTIES[self.prop_id]

    @property
    def n_vertices(self):
        return sum(s.shape[0] * s.shape[1] for s in self.samples)

    def values(self):
        """(V,) raw values and (V,) undefined mask in mesh vertex order."""
        vals = np.concatenate([s.values.ravel() for s in self.samples])
        undef = np.concatenate([s.undefined.ravel() for s in self.samples])
        if vals.dtype.kind == "f":
            undef = undef | np.isnan(vals)
        return vals, undef

    def sampled_range(self):
        vals, undef = self.values()
        good = vals[~undef].astype(float)
        good = good[np.isfinite(good)]
        if good.size == 0:
            return (0.0, 0.0)
        return (float(good.min()), float(good.max()))

    def undefined_count(self):
        return int(self.values()[1].sum())

    def developable(self):
        if not self.verdicts:
            return None
        return all(v.developable for v in self.verdicts)


def build_samples(splines, options, forms_cache=None):
    """``SplineSample`` per spline (property surfaces built, not evaluated)."""
    out = []
    build_options = options.build_options()
    for i, spline in enumerate(splines):
        base = forms_cache[i] if forms_cache is not None else spline
        prop = properties.build(options.property, base, **build_options)
        us, vs = sample_parameters(spline, options.resolution_mode, options.resolution)
        out.append(SplineSample(spline, prop, us, vs))
    return out


def compute_true_range(analysis):
    """Union of the splines' guaranteed ranges (``PropertySurface.true_range``)."""
    los, his = [], []
    analysis.bounded = analysis.tight = True
    analysis.excluded = False
    for sample in analysis.samples:
        rng = sample.prop.true_range(analysis.options.range_tol)
        if rng.method == "undefined":  # a degenerate spline: its points are all undefined
            analysis.excluded = True
            continue
        los.append(rng.lo)
        his.append(rng.hi)
        analysis.bounded &= bool(rng.bounded)
        analysis.tight &= bool(rng.tight)
        analysis.excluded |= bool(rng.excluded)
    if not los:  # every spline degenerate: the range is undefined
        analysis.true_range = (float("nan"), float("nan"))
        analysis.bounded = analysis.tight = False
        return analysis.true_range
    analysis.true_range = (float(min(los)), float(max(his)))
    return analysis.true_range


def analyze_splines(source_name, splines, options, progress=None, true_range=True):
    """Build, evaluate and bound ``options.property`` on every spline of a source."""
    options.check()
    check_budget(splines, options.resolution_mode, options.resolution)
    samples = build_samples(splines, options)
    analysis = SourceAnalysis(source_name, options, samples)
    for i, sample in enumerate(samples):
        if sample.prop.degenerate:
            analysis.degenerate.append(i)
            analysis.warnings.append(f"{source_name}, spline {i}: {sample.prop.degenerate}; "
                                     f"{options.spec.label} is undefined on all its points")
        sample.evaluate()
        if progress is not None:
            progress.step(f"{source_name} spline {i}")
    if "developability_verdict" in options.spec.outputs:
        analysis.verdicts = [s.prop.verdict for s in samples if not s.prop.degenerate]
    if true_range:
        compute_true_range(analysis)
    return analysis
