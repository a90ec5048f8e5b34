"""Analysis meshes: a property sampled on each spline's parameter grid, written into one
coloured mesh per source object; shared by ``freeform.analyze`` and the Live handler.

World space: sources are read with ``splines_from_object(obj, world=True)``: the object
transform is applied to the homogeneous control points *before* any property is built,
because curvature depends on scale (a sphere scaled by 2 has K/4). Values are in scene
units of that world geometry, and the analysis mesh holds world coordinates with an
identity transform (it does not follow the source; Live re-analyses on a move).

Sampling: per axis either ``resolution`` intervals in every non-empty knot span (SPAN,
the breakpoints are samples) or ``resolution`` samples over the whole spline (SPLINE).
Parameters are rounded to float32 before anything is evaluated, so that ``freeform_uv``
(a float32 attribute) holds the exact parameter every value was computed at.

Mesh layout (per spline, then concatenated): grid vertex ``iu * n_v + iv`` (v fastest, as
``convert.grid_faces``), quads between neighbours; cyclic directions keep their seam
vertices twice (each copy has its own parameter). POINT attributes:

- ``<property id lower>``: FLOAT, the raw value in scene units (INT class for TRICHOTOMY:
  0 flat, 1 convex, 2 concave, 3 saddle, -1 undefined); 0 at undefined points, ±FLT_MAX
  where the value is infinite (e.g. MIN_RADIUS on a plane); never NaN or inf;
- ``freeform_uv``: FLOAT2 (u, v) in Blender's own parameters of the spline;
- ``freeform_color``: FLOAT_COLOR (linear), active and render colour;
- ``freeform_undefined``: BOOLEAN, True where ‖n̂‖ = 0 (poles, collapsed edges);
- ``freeform_spline``: INT, index of the source spline.

Result object custom properties: ``freeform_source``, ``freeform_kind`` ("analysis"),
``freeform_property``, ``freeform_unit``, ``freeform_range`` ([lo, hi] of the exact
bounds over the whole surface, ±inf when unbounded; joined with the samples, see
``stored_range``), ``freeform_enclosure`` (the bare enclosure), ``freeform_range_bounded``,
``freeform_range_tight``, ``freeform_sampled_range`` (defined samples), ``freeform_color_range``
(what the colours span), ``freeform_range_mode``, ``freeform_undefined`` (count),
``freeform_options`` (JSON, for Live), and for DEVELOPABILITY ``freeform_developable``,
``freeform_developability_residual``. For TRICHOTOMY ``freeform_range`` is the range of
|L| (eq. 4.10), whose sign defines the classes.

The second half holds the contour and region helpers (zero sets lifted onto the surface,
region meshes cut along them) that analyze, tool_regions and silhouette share.
"""
import json
from dataclasses import asdict, dataclass, field

import numpy as np

import bpy

from ..core import basis as _basis
from ..core import bezier as _bezier
from ..core import colormap, properties
from ..core.spline import Spline
from . import convert, results

KIND = "analysis"
COLOR_ATTR = "freeform_color"
UV_ATTR = "freeform_uv"
UNDEFINED_ATTR = "freeform_undefined"
SPLINE_ATTR = "freeform_spline"
MATERIAL_NAME = "Freeform Analysis"

# Memory bound of one analysis run. A vertex costs about 250 bytes while it is built
# (float64 work grids, Blender's vertex, loop, edge and attribute storage).
MAX_VERTICES = 2_000_000
BYTES_PER_VERTEX = 250
MAX_PER_AXIS = 16384

RANGE_TOL = 1e-3      # relative tolerance of the exact range (the enclosure is always safe)
CONTOUR_TOL = 1e-4    # chord tolerance in (u, v), relative to the domain size
FLT_MAX = float(np.finfo(np.float32).max)

RESOLUTION_MODES = ("SPAN", "SPLINE")
RANGE_MODES = ("AUTO", "USER", "TRUE")
UP_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


class AnalysisError(ValueError):
    """Input the analysis refuses (the message says why and what the bound is)."""


def attribute_name(prop_id):
    return prop_id.lower()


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

    def build_options(self):
        """Keyword options of ``properties.build`` for this property."""
        if self.property == "STEEPNESS":
            return {"up": UP_AXES[self.up_axis]}
        return {}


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
        los.append(rng.lo)
        his.append(rng.hi)
        analysis.bounded &= bool(rng.bounded)
        analysis.tight &= bool(rng.tight)
        analysis.excluded |= bool(rng.excluded)
    analysis.true_range = (float(min(los)), float(max(his)))
    return analysis.true_range


def analyze_splines(source_name, splines, options, progress=None, true_range=True):
    """Build, evaluate and bound ``options.property`` on every spline of a source."""
    options.check()
    check_budget(splines, options.resolution_mode, options.resolution)
    samples = build_samples(splines, options)
    analysis = SourceAnalysis(source_name, options, samples)
    for i, sample in enumerate(samples):
        sample.evaluate()
        if progress is not None:
            progress.step(f"{source_name} spline {i}")
    if options.property == "DEVELOPABILITY":
        analysis.verdicts = [s.prop.verdict for s in samples]
    if true_range:
        compute_true_range(analysis)
    return analysis


# ------------------------------------------------------------------ colours
def color_range(analysis):
    """(lo, hi) of the colour map, or None for Auto (robust percentiles)."""
    mode = analysis.options.range_mode
    if analysis.spec.kind == "categorical" or mode == "AUTO":
        return None
    if mode == "USER":
        return (float(analysis.options.range_min), float(analysis.options.range_max))
    lo, hi = analysis.true_range
    if not (np.isfinite(lo) and np.isfinite(hi)):
        analysis.warnings.append(
            f"{analysis.source}: the exact range [{lo:g}, {hi:g}] is unbounded; colours "
            "use the sampled range")
        return analysis.sampled_range()
    return (lo, hi)


def colors(analysis):
    """``colormap.ColorResult`` for the analysis in mesh vertex order."""
    vals, undef = analysis.values()
    return colormap.map_values(vals, undef, analysis.spec.kind, color_range(analysis))


def attribute_values(analysis):
    """The property attribute: int32 classes or float32 values; 0 (-1 for classes) where
    undefined, ±FLT_MAX where infinite; never NaN or inf."""
    vals, undef = analysis.values()
    if analysis.spec.kind == "categorical":
        return np.where(undef, -1, vals).astype(np.int32)
    out = np.where(undef, 0.0, vals.astype(float))
    out = np.nan_to_num(out, nan=0.0, posinf=FLT_MAX, neginf=-FLT_MAX)
    return np.clip(out, -FLT_MAX, FLT_MAX).astype(np.float32)


def mesh_arrays(analysis):
    """Vertices (V, 3), quads (F, 4) and per-vertex attributes of the joined grids."""
    points, faces, uvs, index = [], [], [], []
    offset = 0
    for i, sample in enumerate(analysis.samples):
        nu, nv = sample.shape
        points.append(sample.points.reshape(-1, 3))
        if nu > 1 and nv > 1:
            faces.append(convert.grid_faces(nu, nv) + offset)
        U, V = np.meshgrid(sample.us, sample.vs, indexing="ij")
        uvs.append(np.stack([U.ravel(), V.ravel()], axis=-1))
        index.append(np.full(nu * nv, i, dtype=np.int32))
        offset += nu * nv
    faces = np.concatenate(faces) if faces else np.zeros((0, 4), dtype=np.int64)
    return np.concatenate(points), faces, np.concatenate(uvs), np.concatenate(index)


# ------------------------------------------------------------------ Blender mesh
def write_positions(me, vertices):
    """Vertex positions through the ``position`` attribute (a contiguous copy; about 100x
    faster than ``vertices.foreach_set("co")``)."""
    flat = np.ascontiguousarray(vertices, dtype=np.float32).ravel()
    position = me.attributes.get("position")
    if position is not None:
        position.data.foreach_set("vector", flat)
    else:  # pragma: no cover - Blender < 3.5
        me.vertices.foreach_set("co", flat)


def _new_mesh(name, vertices, faces):
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(vertices))
    write_positions(me, vertices)
    if len(faces):
        corners = faces.shape[1]
        me.loops.add(faces.size)
        me.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
        me.polygons.add(len(faces))
        me.polygons.foreach_set("loop_start", np.arange(0, faces.size, corners, dtype=np.int32))
    me.update(calc_edges=True)
    return me


def _set_attribute(me, name, data_type, values, field_name):
    attr = me.attributes.get(name)
    if attr is None or attr.data_type != data_type or attr.domain != 'POINT':
        if attr is not None:
            me.attributes.remove(attr)
        attr = me.attributes.new(name=name, type=data_type, domain='POINT')
    attr.data.foreach_set(field_name, values.ravel())
    return attr


def write_colors(me, rgba):
    """The ``freeform_color`` attribute, made the active and render colour."""
    rgba = np.ascontiguousarray(rgba, dtype=np.float32).reshape(-1, 4)
    attr = me.color_attributes.get(COLOR_ATTR)
    if attr is None:
        attr = me.color_attributes.new(name=COLOR_ATTR, type='FLOAT_COLOR', domain='POINT')
    attr.data.foreach_set("color", rgba.ravel())
    colors_ = me.color_attributes
    if colors_.active_color_name != COLOR_ATTR:
        colors_.active_color = attr
    index = colors_.find(COLOR_ATTR)
    if colors_.render_color_index != index:
        colors_.render_color_index = index
    return attr


def write_attributes(me, analysis, coloured, positions=None):
    """Every analysis attribute of ``me`` (same vertex count); ``positions`` (V, 3) are
    written too when given. ``foreach_set`` only."""
    if positions is not None:
        write_positions(me, positions)
    name = attribute_name(analysis.prop_id)
    values = attribute_values(analysis)
    data_type = 'INT' if values.dtype.kind == "i" else 'FLOAT'
    # a previous analysis of another property: drop its value attribute
    for other in list(properties.PROPERTIES):
        other_name = attribute_name(other)
        if other_name != name and me.attributes.get(other_name) is not None:
            me.attributes.remove(me.attributes[other_name])
    _set_attribute(me, name, data_type, values, "value")
    _, undef = analysis.values()
    _set_attribute(me, UNDEFINED_ATTR, 'BOOLEAN', undef.astype(bool), "value")
    write_colors(me, coloured.rgba)
    if positions is not None:
        me.update()


def stored_range(analysis):
    """``freeform_range``: the exact enclosure (``true_range``) joined with the sampled
    values. The enclosure and the pointwise evaluation round differently (a few ulps; up
    to ~1e-8 relative next to poles, see core.properties), so a sample may land an ulp
    outside; the join keeps the promise that the range holds every written value."""
    lo, hi = analysis.true_range
    if analysis.spec.kind == "categorical":
        return float(lo), float(hi)
    s_lo, s_hi = analysis.sampled_range()
    vals, undef = analysis.values()
    if np.any(~undef):
        lo, hi = min(lo, s_lo), max(hi, s_hi)
    return float(lo), float(hi)


def _set_range_properties(ob, analysis, coloured):
    lo, hi = stored_range(analysis)
    ob["freeform_enclosure"] = [float(x) for x in analysis.true_range]
    ob["freeform_property"] = analysis.prop_id
    ob["freeform_label"] = analysis.spec.label
    ob["freeform_unit"] = analysis.spec.unit
    ob["freeform_value_kind"] = analysis.spec.kind
    ob["freeform_range"] = [float(lo), float(hi)]
    ob["freeform_range_bounded"] = bool(analysis.bounded)
    ob["freeform_range_tight"] = bool(analysis.tight)
    ob["freeform_range_excludes_poles"] = bool(analysis.excluded)
    ob["freeform_range_stale"] = False
    ob["freeform_sampled_range"] = list(analysis.sampled_range())
    ob["freeform_color_range"] = [float(coloured.lo), float(coloured.hi)]
    ob["freeform_range_mode"] = analysis.options.range_mode
    ob["freeform_undefined"] = int(coloured.n_undefined)
    ob["freeform_options"] = analysis.options.to_json()
    verdict = analysis.developable()
    if verdict is not None:
        ob["freeform_developable"] = bool(verdict)
        ob["freeform_developability_residual"] = float(max(v.residual for v in analysis.verdicts))
    else:
        for key in ("freeform_developable", "freeform_developability_residual"):
            if key in ob:
                del ob[key]


def result_name(source_name):
    return f"{source_name} analysis"


def create_result(context, analysis):
    """A new analysis mesh object replacing the source's previous one (see
    ``results.replace_result``): attributes, colours, material and custom properties."""
    vertices, faces, uvs, index = mesh_arrays(analysis)
    coloured = colors(analysis)
    name = result_name(analysis.source)
    me = _new_mesh(name, vertices, faces)
    _set_attribute(me, UV_ATTR, 'FLOAT2', uvs.astype(np.float32), "vector")
    _set_attribute(me, SPLINE_ATTR, 'INT', index, "value")
    write_attributes(me, analysis, coloured)
    me.materials.append(analysis_material())
    ob = bpy.data.objects.new(name, me)
    results.result_collection(context.scene).objects.link(ob)
    results.replace_result(context.scene, analysis.source, KIND, ob)
    _set_range_properties(ob, analysis, coloured)
    return ob


def update_result(ob, analysis, positions=True):
    """Rewrite an existing analysis object in place (Live): attributes through
    ``foreach_set`` when the vertex count is unchanged, else a new mesh datablock."""
    coloured = colors(analysis)
    me = ob.data
    if len(me.vertices) != analysis.n_vertices:
        vertices, faces, uvs, index = mesh_arrays(analysis)
        new = _new_mesh(me.name, vertices, faces)
        _set_attribute(new, UV_ATTR, 'FLOAT2', uvs.astype(np.float32), "vector")
        _set_attribute(new, SPLINE_ATTR, 'INT', index, "value")
        write_attributes(new, analysis, coloured)
        new.materials.append(analysis_material())
        ob.data = new
        if me.users == 0:
            bpy.data.meshes.remove(me)
    else:
        pts = np.concatenate([s.points.reshape(-1, 3) for s in analysis.samples]) if positions else None
        write_attributes(me, analysis, coloured, pts)
    _set_range_properties(ob, analysis, coloured)
    return coloured


# ------------------------------------------------------------------ display
def analysis_material():
    """The shared material that renders ``freeform_color`` (ShaderNodeVertexColor ->
    Principled Base Color), for Cycles/EEVEE renders; Workbench uses the attribute
    directly (colour type Attribute)."""
    mat = bpy.data.materials.get(MATERIAL_NAME)
    if mat is not None and mat.get("freeform_material"):
        return mat
    mat = bpy.data.materials.new(MATERIAL_NAME)
    mat["freeform_material"] = True
    if mat.node_tree is None:  # Blender < 5.0 creates the tree on demand
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
    if bsdf is None:
        bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
        out = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"), None)
        if out is None:
            out = tree.nodes.new("ShaderNodeOutputMaterial")
        tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
    attr = tree.nodes.new("ShaderNodeVertexColor")
    attr.layer_name = COLOR_ATTR
    attr.location = (bsdf.location.x - 260, bsdf.location.y)
    tree.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    if "Roughness" in bsdf.inputs:
        bsdf.inputs["Roughness"].default_value = 0.6
    mat.diffuse_color = (0.8, 0.8, 0.8, 1.0)
    return mat


def show_attribute_colors(screens):
    """Solid shading colour type Attribute in every 3D viewport of ``screens``."""
    for screen in screens:
        for area in screen.areas:
            if area.type != 'VIEW_3D':
                continue
            for space in area.spaces:
                if space.type == 'VIEW_3D':
                    space.shading.color_type = 'VERTEX'


# ------------------------------------------------------------------ zero sets
# Numeric helpers on Bezier pieces (pure numpy). They belong in core next to
# core.contours; they live here because this module is where the analysis needs them.

def _piece_array(spline):
    """Scalar polynomial spline -> (S0, S1, k0, k1) Bezier pieces and breaks."""
    pieces, breaks = spline.bezier_pieces()
    return pieces[..., 0], breaks


def _deflate_side(c, axis, side, tol_abs):
    """Divide the pieces along one domain side by their local parameter s (side 0) or
    1 - s (side 1) while their row on that side vanishes (a collapsed edge: the normal and
    everything built on it vanish there identically). Bernstein identity
    s B_{i-1}^{n-1} = (i/n) B_i^n; the quotient is raised back to degree n, so the piece
    keeps its order. Inside the domain the factor is positive: the zero set is unchanged,
    and at the far side of the piece s = 1, so values stay continuous across knot lines."""
    k = c.shape[2 + axis]
    p = np.moveaxis(c, (axis, 2 + axis), (0, 1)).copy()   # (S_a, k_a, S_b, k_b)
    idx = 0 if side == 0 else -1
    e = p[idx]                                            # (k_a, S_b, k_b)
    done = 0
    while done < k - 1:
        row = e[0] if side == 0 else e[-1]
        if np.abs(row).max() > tol_abs:
            break
        n = k - 1
        i = np.arange(1, k) if side == 0 else np.arange(0, k - 1)
        factor = n / i if side == 0 else n / (n - i)
        g = (e[1:] if side == 0 else e[:-1]) * factor[:, None, None]
        e = np.tensordot(_bezier.elevation_matrix(k - 1, 1), g, axes=([1], [0]))
        done += 1
    p[idx] = e
    return np.moveaxis(p, (0, 1), (axis, 2 + axis)), done


def zero_set_function(pieces, breaks, noise=0.0, sides=None):
    """A polynomial scalar Spline with the same zero set and sign as the pieces inside the
    domain: pieces whose coefficients are all within ``noise`` become exactly 0 (flat:
    rounding of an identically vanishing function), then boundary rows that vanish
    identically are divided out (``_deflate_side``). ``sides``, a list, receives the
    (axis, side) of every domain side along which the function vanished: a zero line on
    the boundary that the contours of the result no longer show (``boundary_zero_lines``
    puts the real ones back)."""
    c = np.array(pieces, dtype=float)
    if noise > 0:
        flat = np.abs(c).reshape(c.shape[:2] + (-1,)).max(axis=-1) <= noise
        c[flat] = 0.0
    scale = float(np.abs(c).max()) if c.size else 0.0
    if scale > 0:
        tol_abs = max(1e-12 * scale, noise)
        for _ in range(2):
            changed = 0
            for axis in (0, 1):
                for side in (0, 1):
                    c, done = _deflate_side(c, axis, side, tol_abs)
                    changed += done
                    if done and sides is not None and (axis, side) not in sides:
                        sides.append((axis, side))
            if not changed:
                break
    return Spline.from_bezier_pieces(c[..., None], breaks)


def boundary_zero_lines(spline, sides, samples=65):
    """(u, v) polylines of the domain sides along which a zero-set function vanished
    (see ``zero_set_function``), except collapsed edges (poles: the normal is undefined
    there, the zero is not real) and the second copy of a closed seam."""
    ctrl = spline.cartesian_coefs()
    size = model_size(spline)
    (u0, u1), (v0, v1) = spline.domain
    out = []
    kept = set()
    for axis, side in sorted(sides):
        row = np.take(ctrl, 0 if side == 0 else -1, axis=axis)
        if np.ptp(row, axis=0).max() <= 1e-9 * size:
            continue  # collapsed edge
        other = np.take(ctrl, -1 if side == 0 else 0, axis=axis)
        if (axis, 1 - side) in kept and np.abs(row - other).max() <= 1e-9 * size:
            continue  # the seam of a closed direction, already there
        t = np.linspace(*(spline.domain[1 - axis]), samples)
        fixed = np.full(samples, (u0, u1)[side] if axis == 0 else (v0, v1)[side])
        out.append(np.stack([fixed, t] if axis == 0 else [t, fixed], axis=-1))
        kept.add((axis, side))
    return out


def level_function(scalar, level=0.0, noise_rel=0.0, sides=None):
    """Zero-set function of ``scalar - level`` (rational: numerator - level·denominator,
    positive weights), see ``zero_set_function``. ``noise_rel`` is relative to the largest
    coefficient magnitude of the terms."""
    pieces, breaks = scalar.bezier_pieces()
    if scalar.rational:
        c = pieces[..., 0] - level * pieces[..., 1]
        scale = max(float(np.abs(pieces[..., 0]).max()),
                    abs(level) * float(np.abs(pieces[..., 1]).max()))
    else:
        c = pieces[..., 0] - level
        scale = max(float(np.abs(pieces[..., 0]).max()), abs(level))
    return zero_set_function(c, breaks, noise_rel * scale, sides)


def contour_tolerance(spline, rel=CONTOUR_TOL):
    (u0, u1), (v0, v1) = spline.domain
    return rel * max(u1 - u0, v1 - v0)


def zero_contours(fn, tol):
    """``core.contours`` of a zero-set function at 0."""
    from ..core import contours
    return contours(fn, 0.0, tol)


def zero_regions(fn, tol):
    """``core.regions.sign_regions`` of a zero-set function at 0, (u, v) polygons only:
    surface areas are integrated over the region meshes (``region_mesh``), whose
    triangles never cross a knot line."""
    from ..core import sign_regions
    return sign_regions(fn, 0.0, tol)


def lift(spline, uv):
    """Points (k, 3) of a surface at (k, 2) parameters."""
    uv = np.asarray(uv, dtype=float)
    return np.asarray(spline(uv[:, 0], uv[:, 1]), dtype=float).reshape(-1, 3)


LIFT_TOL = 2e-4  # chord deviation of lifted polylines, relative to the model size


def _densify(spline, uv, tol3, max_passes=16):
    """Insert (u, v) midpoints until every 3-D chord is within ``tol3`` of the lifted
    midpoint (a straight (u, v) segment is a curve on the surface)."""
    xyz = lift(spline, uv)
    for _ in range(max_passes):
        if len(uv) < 2:
            break
        mid = 0.5 * (uv[1:] + uv[:-1])
        pm = lift(spline, mid)
        dev = np.linalg.norm(pm - 0.5 * (xyz[1:] + xyz[:-1]), axis=1)
        split = dev > tol3
        if not split.any():
            break
        n = len(uv)
        order = np.concatenate([np.arange(n) * 2, np.flatnonzero(split) * 2 + 1])
        uv = np.concatenate([uv, mid[split]])[np.argsort(order, kind="stable")]
        xyz = np.concatenate([xyz, pm[split]])[np.argsort(order, kind="stable")]
    return uv, xyz


def model_size(spline):
    pts = spline.cartesian_coefs().reshape(-1, spline.dim)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0


def lifted_polylines(spline, contours_, rel_tol=LIFT_TOL, extra=()):
    """3-D polylines and closed flags of a Contours object (plus ``extra`` open (u, v)
    polylines), densified so that the 3-D chords stay within ``rel_tol`` x model size of
    the surface curve (closed loops lose their repeated end point: cyclic POLY splines
    close themselves)."""
    lines, closed = [], []
    tol3 = rel_tol * model_size(spline)
    polys = list(contours_.polylines) + list(extra)
    flags = list(contours_.closed) + [False] * len(extra)
    for poly, is_closed in zip(polys, flags):
        poly = np.asarray(poly, dtype=float)
        if len(poly) < 2:
            continue
        _, xyz = _densify(spline, poly, tol3)
        if is_closed and len(xyz) > 2 and np.array_equal(poly[0], poly[-1]):
            xyz = xyz[:-1]
        lines.append(xyz)
        closed.append(bool(is_closed))
    return lines, closed


def remove_results(scene, source_name, kind_prefix):
    """Remove earlier results of ``source_name`` whose kind starts with ``kind_prefix``
    (with their data when orphaned)."""
    for ob in results.find_results(scene, source_name):
        kind = ob.get(results.KIND_KEY, "")
        if ob.name == source_name or not str(kind).startswith(kind_prefix):
            continue
        data = ob.data
        bpy.data.objects.remove(ob, do_unlink=True)
        if data is not None and data.users == 0:
            if isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
            elif isinstance(data, bpy.types.Curve):
                bpy.data.curves.remove(data)


def curve_result(scene, name, lines, closed, source_name, kind):
    """Polyline curve object of lifted contours, replacing the previous result of
    ``kind``; none (and the old one removed) when there are no lines."""
    remove_results(scene, source_name, kind)
    if not lines:
        return None
    return convert.polyline_curve_object(name, lines, closed, source=source_name, kind=kind)


# ------------------------------------------------------------------ region meshes
def _cross_section(outer, holes):
    import manifold3d

    loops = [np.asarray(outer, dtype=float)[:-1]] + [np.asarray(h, dtype=float)[:-1]
                                                    for h in holes]
    loops = [l for l in loops if len(l) >= 3]
    return manifold3d.CrossSection(loops, manifold3d.FillRule.EvenOdd)


def region_cross_section(regions):
    """Union (manifold3d CrossSection) of ``core.regions.Region`` polygons in (u, v)."""
    import manifold3d

    parts = [_cross_section(r.outer, r.holes) for r in regions]
    if not parts:
        return manifold3d.CrossSection()
    return manifold3d.CrossSection.batch_boolean(parts, manifold3d.OpType.Add)


def triangulate(section, us, vs):
    """Triangles of a (u, v) CrossSection that follow its boundary exactly and the sample
    grid ``us × vs`` inside: grid cells fully inside stay quads (two triangles), cells the
    boundary crosses are clipped against the region (quadtree of manifold3d
    intersections) and their pieces triangulated. Returns (uv (P, 2), triangles (T, 3)),
    counter-clockwise in (u, v)."""
    import manifold3d

    us, vs = np.asarray(us, dtype=float), np.asarray(vs, dtype=float)
    nu, nv = len(us), len(vs)
    full_cells = []
    pieces = []
    if section.is_empty() or nu < 2 or nv < 2:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)

    def block(i0, i1, j0, j1):
        w, h = us[i1] - us[i0], vs[j1] - vs[j0]
        return manifold3d.CrossSection.square((w, h)).translate((us[i0], vs[j0]))

    stack = [(section, 0, nu - 1, 0, nv - 1)]
    while stack:
        parent, i0, i1, j0, j1 = stack.pop()
        piece = parent ^ block(i0, i1, j0, j1)
        if piece.is_empty():
            continue
        cell_area = (us[i1] - us[i0]) * (vs[j1] - vs[j0])
        area = piece.area()
        if area <= 1e-14 * cell_area:
            continue
        if abs(area - cell_area) <= 1e-10 * cell_area and piece.num_vert() == 4:
            full_cells.append((i0, i1, j0, j1))
            continue
        if i1 - i0 == 1 and j1 - j0 == 1:
            pieces.append(piece)
            continue
        im = (i0 + i1) // 2 if i1 - i0 > 1 else None
        jm = (j0 + j1) // 2 if j1 - j0 > 1 else None
        for a, b in ((i0, im), (im, i1)) if im is not None else ((i0, i1),):
            for c, d in ((j0, jm), (jm, j1)) if jm is not None else ((j0, j1),):
                stack.append((piece, a, b, c, d))
    pts, tris = [], []
    count = 0
    # interior cells: quads on the grid nodes
    for i0, i1, j0, j1 in full_cells:
        I, J = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        I, J = I.ravel(), J.ravel()
        corners = np.stack([np.stack([us[I], vs[J]], -1), np.stack([us[I + 1], vs[J]], -1),
                            np.stack([us[I + 1], vs[J + 1]], -1), np.stack([us[I], vs[J + 1]], -1)],
                           axis=1)  # (n, 4, 2) counter-clockwise
        n = len(I)
        pts.append(corners.reshape(-1, 2))
        base = count + 4 * np.arange(n)[:, None]
        tris.append(np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]))
        count += 4 * n
    # boundary cells: clipped pieces
    for piece in pieces:
        polys = [np.asarray(p, dtype=float) for p in piece.to_polygons()]
        polys = [p for p in polys if len(p) >= 3]
        if not polys:
            continue
        t = np.asarray(manifold3d.triangulate(polys), dtype=np.int64).reshape(-1, 3)
        flat = np.concatenate(polys)
        pts.append(flat)
        tris.append(t + count)
        count += len(flat)
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    uv = np.concatenate(pts)
    tri = np.concatenate(tris)
    # manifold3d rounds boolean results to 1e-8 (absolute): put points that belong on a
    # grid line back on it exactly, then merge coincident vertices (cells share corners
    # and boundary crossings)
    span = max(us[-1] - us[0], vs[-1] - vs[0])
    for axis, grid in ((0, us), (1, vs)):
        x = uv[:, axis]
        k = np.clip(np.searchsorted(grid, x), 1, len(grid) - 1)
        nearest = np.where(np.abs(grid[k] - x) < np.abs(grid[k - 1] - x), grid[k], grid[k - 1])
        snap = np.abs(nearest - x) <= 1e-7 * max(span, 1.0)
        uv[snap, axis] = nearest[snap]
    key = np.round((uv - [us[0], vs[0]]) / (span * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    uv = uv[first]
    tri = inverse.ravel()[tri]
    good = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    return uv, tri[good]


def triangle_mesh_object(name, vertices, triangles, attributes, source_name, kind,
                         scene=None):
    """A triangle mesh result with POINT attributes ((V,) float/int/bool, (V, 2) FLOAT2,
    (V, 4) FLOAT_COLOR), replacing the previous result of ``kind``."""
    scene = scene or bpy.context.scene
    # (u, v) counter-clockwise triangles -> Blender's surface winding (normals along
    # dS/dv x dS/du, as its own tessellation and convert.grid_faces)
    me = _new_mesh(name, vertices, np.asarray(triangles, dtype=np.int64)[:, ::-1])
    for key, values in attributes.items():
        values = np.asarray(values)
        if values.ndim == 2 and values.shape[1] == 4:
            write_colors(me, values)
        elif values.ndim == 2 and values.shape[1] == 2:
            _set_attribute(me, key, 'FLOAT2', values.astype(np.float32), "vector")
        elif values.dtype.kind == "b":
            _set_attribute(me, key, 'BOOLEAN', values, "value")
        elif values.dtype.kind in "iu":
            _set_attribute(me, key, 'INT', values.astype(np.int32), "value")
        else:
            _set_attribute(me, key, 'FLOAT', values.astype(np.float32), "value")
    me.materials.append(analysis_material())
    ob = bpy.data.objects.new(name, me)
    results.result_collection(scene).objects.link(ob)
    results.replace_result(scene, source_name, kind, ob)
    return ob


AREA_ORDER = 8  # Gauss points per direction of the collapsed-square triangle rule


def _triangle_rule(order=AREA_ORDER):
    """Points (n, 2) and weights (n,) on the triangle (0,0), (1,0), (0,1) (Duffy: the
    square's Gauss-Legendre product rule collapsed; exact for polynomials of degree
    2 order - 2)."""
    x, w = np.polynomial.legendre.leggauss(order)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    X, Y = np.meshgrid(x, x, indexing="ij")
    W = np.outer(w, w) * (1.0 - X)
    return np.stack([X.ravel(), (Y * (1.0 - X)).ravel()], axis=-1), W.ravel()


def surface_area(forms, uv, triangles, order=AREA_ORDER):
    """Integral of the area element ‖S_u × S_v‖ = sqrt(nn) / w³ (core.forms) over (u, v)
    triangles, by the collapsed Gauss rule on every triangle; triangles inside one Bezier
    piece (``triangulate`` on a grid holding the breakpoints) see a smooth integrand, so
    the error is that of the polygon (the contour chord tolerance), not of the rule."""
    if len(triangles) == 0:
        return 0.0
    pts, wts = _triangle_rule(order)
    a, b, c = uv[triangles[:, 0]], uv[triangles[:, 1]], uv[triangles[:, 2]]
    jac = np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    q = a[:, None, :] + pts[None, :, 0, None] * (b - a)[:, None, :] + pts[None, :, 1, None] * (c - a)[:, None, :]
    u, v = q[..., 0].ravel(), q[..., 1].ravel()
    nn = np.ravel(forms.nn(u, v))
    dens = np.sqrt(np.maximum(nn, 0.0))
    if forms.rational:
        dens = dens / np.ravel(forms.w(u, v)) ** 3
    return float(np.einsum("tn,n,t->", dens.reshape(len(triangles), -1), wts, jac))


def _with_breaks(t, spline, axis):
    return np.union1d(t, _basis.breakpoints(spline.knots[axis], spline.orders[axis]))


def region_mesh(scene, name, parts, rgba, source_name, kind):
    """One mesh of several splines' regions: ``parts`` is a list of (spline index,
    spline, forms, CrossSection, us, vs); every region is triangulated along its boundary
    (on the sample grid plus the knot lines), lifted onto its spline, and its surface
    area integrated. Returns (object or None when empty (the old result removed), area)."""
    verts, tris, uvs, index = [], [], [], []
    count = 0
    area = 0.0
    for i, spline, forms, section, us, vs in parts:
        uv, tri = triangulate(section, _with_breaks(us, spline, 0), _with_breaks(vs, spline, 1))
        if len(tri) == 0:
            continue
        area += surface_area(forms, uv, tri)
        verts.append(lift(spline, uv))
        tris.append(tri + count)
        uvs.append(uv)
        index.append(np.full(len(uv), i, dtype=np.int32))
        count += len(uv)
    remove_results(scene, source_name, kind)
    if not tris:
        return None, 0.0
    uv = np.concatenate(uvs)
    colour = np.broadcast_to(np.asarray(rgba, dtype=np.float32), (len(uv), 4))
    ob = triangle_mesh_object(name, np.concatenate(verts), np.concatenate(tris),
                              {UV_ATTR: uv, SPLINE_ATTR: np.concatenate(index),
                               COLOR_ATTR: colour}, source_name, kind, scene)
    ob["freeform_area"] = area
    return ob, area
