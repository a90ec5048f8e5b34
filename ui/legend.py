"""The analysis legend: colour bar, tick values and unit of an analysis result.

- Viewport: a ``SpaceView3D`` POST_PIXEL draw handler (gpu + blf) showing the legend of
  the active object's analysis (the active analysis mesh, or the analysis of the active
  source), bottom left, when ``scene.freeform_analysis.show_legend`` is on. It is never
  added in background mode, and the callback does nothing there. ``viewport_layout``
  computes what is drawn (pure, testable headless); ``draw_viewport_legend`` only draws it.
- Batch: ``legend_raster`` (``core.colormap.legend_raster`` with the result's range, map,
  unit and title) written as its own PNG and composited into a render PNG
  (``composite_png``).

Colours: the colour maps are linear (what the mesh attribute holds); the viewport
overlay draws display (sRGB) values, like Blender's theme colours.
"""
import numpy as np

import bpy

from ..core import colormap

KIND = "analysis"
SOURCE_KEY = "freeform_source"
KIND_KEY = "freeform_kind"

draw_handle = None


# ------------------------------------------------------------------ what to show
def legend_spec(ob):
    """Legend of an analysis result object: dict(lo, hi, kind, unit, title, exact,
    undefined), or None when ``ob`` is not one."""
    if ob is None or ob.get(KIND_KEY) != KIND or "freeform_color_range" not in ob:
        return None
    lo, hi = (float(x) for x in ob["freeform_color_range"])
    exact = [float(x) for x in ob.get("freeform_range", (np.nan, np.nan))]
    return {
        "lo": lo, "hi": hi,
        "kind": str(ob.get("freeform_value_kind", "sequential")),
        "unit": str(ob.get("freeform_unit", "")),
        "title": str(ob.get("freeform_label", ob.get("freeform_property", ""))),
        "exact": exact,
        "stale": bool(ob.get("freeform_range_stale", False)),
        "undefined": int(ob.get("freeform_undefined", 0)),
        "mode": str(ob.get("freeform_range_mode", "AUTO")),
    }


def legend_object(context):
    """The analysis result the viewport legend describes, or None."""
    ob = getattr(context, "active_object", None)
    if ob is None:
        return None
    if ob.get(KIND_KEY) == KIND:
        return ob
    scene = getattr(context, "scene", None)
    if scene is None:
        return None
    for other in scene.objects:
        if other.get(KIND_KEY) == KIND and other.get(SOURCE_KEY) == ob.name:
            return other
    return None


def _exact_text(spec):
    lo, hi = spec["exact"]
    unit = colormap.unit_label(spec["unit"])
    text = f"exact [{colormap.format_value(lo)}, {colormap.format_value(hi)}]{unit}"
    if spec["stale"]:
        text += " (updating)"
    return text


# ------------------------------------------------------------------ batch
def legend_raster(spec, scale=2, width=None):
    """RGBA float raster (H, W, 4), linear, row 0 at the top, on a translucent dark
    background so that it reads on any render."""
    width = width or (150 if spec["kind"] == "categorical" else 240) * scale
    title = spec["title"]
    if spec["kind"] != "categorical" and spec["mode"] == "TRUE":
        title += " exact range"
    return colormap.legend_raster(spec["lo"], spec["hi"], spec["kind"], spec["unit"], title,
                                  width=width, bar_height=10 * scale, scale=scale,
                                  background=(0.0, 0.0, 0.0, 0.6))


def _read_png(path):
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        width, height = image.size
        channels = image.channels
        pixels = np.empty(width * height * channels, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    pixels = pixels.reshape(height, width, channels)[::-1]  # Blender rows go bottom-up
    if channels == 3:
        pixels = np.concatenate([pixels, np.ones((height, width, 1), np.float32)], axis=-1)
    return np.round(np.clip(pixels, 0.0, 1.0) * 255.0).astype(np.uint8)


def composite_png(path, raster, margin=16):
    """Paint ``raster`` (linear RGBA, see ``legend_raster``) into the PNG at ``path``,
    bottom left, alpha over; rewrites the file. 8-bit PNG pixels are sRGB values, so the
    legend is encoded first and blended in that space, as image editors do."""
    image = _read_png(path).astype(float)
    legend = colormap.to_srgb8(raster).astype(float)
    H, W = image.shape[:2]
    h, w = legend.shape[:2]
    top, left = max(H - h - margin, 0), margin
    h, w = min(h, H - top), min(w, W - left)
    if h > 0 and w > 0:
        region = image[top:top + h, left:left + w]
        alpha = legend[:h, :w, 3:] / 255.0
        region[..., :3] = legend[:h, :w, :3] * alpha + region[..., :3] * (1.0 - alpha)
        region[..., 3:] = np.maximum(region[..., 3:], legend[:h, :w, 3:])
    colormap.write_png(path, np.round(image).astype(np.uint8))
    return path


# ------------------------------------------------------------------ viewport
def viewport_layout(spec, ui_scale=1.0, origin=(20.0, 40.0), width=260.0):
    """What the overlay draws, in region pixels from the bottom left: a list of
    ("quad", (x0, y0, x1, y1), (rgba_left, rgba_right)) and ("text", (x, y), text, size).
    Colours are display (sRGB) RGBA."""
    s = float(ui_scale)
    x, y = origin[0] * s, origin[1] * s
    width *= s
    size = 11.0 * s
    line = 15.0 * s
    items = []

    def srgb(rgba):
        rgb = colormap.linear_to_srgb(np.asarray(rgba[:3], dtype=float))
        return (float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0)

    if spec["kind"] == "categorical":
        rows = colormap.legend_ticks(0.0, 3.0, "categorical")
        for _, label, rgba in reversed(rows):
            if label == "undefined" and not spec["undefined"]:
                continue
            text = label if label != "undefined" else f"undefined ({spec['undefined']})"
            items.append(("quad", (x, y, x + 2 * size, y + size), (srgb(rgba), srgb(rgba))))
            items.append(("text", (x + 2.6 * size, y), text, size))
            y += line
        items.append(("text", (x, y + 0.2 * line), _exact_text(spec), size))
        items.append(("text", (x, y + 1.2 * line), spec["title"], size * 1.1))
        return items
    lo, hi = spec["lo"], spec["hi"]
    unit = colormap.unit_label(spec["unit"])
    # tick labels below the bar, then the bar, the exact range and the title above
    ticks = colormap.legend_ticks(lo, hi, spec["kind"], spec["unit"])
    bar_y = y + line
    for value, label, _ in ticks:
        frac = (value - lo) / (hi - lo) if hi > lo else 0.5
        tx = x + frac * width
        items.append(("quad", (tx - 0.5 * s, bar_y - 4 * s, tx + 0.5 * s, bar_y),
                      ((1, 1, 1, 1), (1, 1, 1, 1))))
        items.append(("text", (tx - 0.3 * size * len(label), y), label, size))
    n = 48
    t = np.linspace(0.0, 1.0, n + 1)
    colours = colormap.ramp(t, spec["kind"])
    bar_h = 12.0 * s
    for i in range(n):
        x0, x1 = x + t[i] * width, x + t[i + 1] * width
        items.append(("quad", (x0, bar_y, x1, bar_y + bar_h),
                      (srgb(colours[i]), srgb(colours[i + 1]))))
    top = bar_y + bar_h + 0.4 * line
    info = _exact_text(spec)
    if spec["undefined"]:
        info += f", {spec['undefined']} undefined"
    items.append(("text", (x, top), info, size))
    title = spec["title"] + (f" ({unit})" if unit else "")
    items.append(("text", (x, top + line), title, size * 1.1))
    return items


def draw_viewport_legend():
    """POST_PIXEL callback: draws ``viewport_layout`` of the active analysis."""
    if bpy.app.background:
        return
    context = bpy.context
    scene = getattr(context, "scene", None)
    settings = getattr(scene, "freeform_analysis", None)
    if settings is None or not settings.show_legend:
        return
    spec = legend_spec(legend_object(context))
    if spec is None:
        return
    import blf
    import gpu
    from gpu_extras.batch import batch_for_shader

    items = viewport_layout(spec, context.preferences.system.ui_scale)
    quads = [item for item in items if item[0] == "quad"]
    if quads:
        pos, col, idx = [], [], []
        for k, (_, (x0, y0, x1, y1), (left, right)) in enumerate(quads):
            pos += [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            col += [left, right, right, left]
            b = 4 * k
            idx += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
        shader = gpu.shader.from_builtin('SMOOTH_COLOR')
        batch = batch_for_shader(shader, 'TRIS', {"pos": pos, "color": col}, indices=idx)
        gpu.state.blend_set('ALPHA')
        shader.bind()
        batch.draw(shader)
        gpu.state.blend_set('NONE')
    font = 0
    for item in items:
        if item[0] != "text":
            continue
        _, (x, y), text, size = item
        blf.size(font, size)
        blf.color(font, 1.0, 1.0, 1.0, 1.0)
        blf.position(font, x, y, 0)
        blf.draw(font, text)


def add_draw_handler():
    """Add the viewport overlay (never in background mode)."""
    global draw_handle
    if bpy.app.background or draw_handle is not None:
        return None
    draw_handle = bpy.types.SpaceView3D.draw_handler_add(draw_viewport_legend, (), 'WINDOW',
                                                     'POST_PIXEL')
    return draw_handle


def remove_draw_handler():
    global draw_handle
    if draw_handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(draw_handle, 'WINDOW')
        draw_handle = None
