"""False-colour maps for property surfaces, their ranges, and the legend.

Pure numpy (plus ``zlib`` for PNG); no bpy. Colours leave this module as float32 RGBA in
*linear* colour space, ready for a Blender ``FLOAT_COLOR`` attribute; only ``write_png``
converts to 8-bit sRGB, as PNG files are sRGB by convention.

Shapes: ``values`` is any array shape ``(...)``; colours come back as ``(..., 4)``.

Maps
- ``"diverging"`` (signed properties: K, H, κ_n, l12): blue - white - red, with white at 0
  when the range is symmetric (Auto makes it symmetric).
- ``"sequential"`` (magnitudes: ξ, ψ, φ, |K|, speed, twist, steepness, radius): a
  viridis-like ramp defined by nine anchor colours.
- ``"categorical"`` (the trichotomy classes 0..3): fixed swatches, the thesis' colours
  (red convex, green concave, yellow saddle), flat in light grey.

Undefined points (poles, collapsed edges; NaN) get ``UNDEFINED_RGB`` (a mid-dark grey that
none of the maps uses) and are counted. Values outside the range are clamped to the end
colours and counted; +inf/-inf clamp like any other out-of-range value. No NaN or inf ever
reaches the output.
"""
import struct
import zlib
from dataclasses import dataclass

import numpy as np

# ------------------------------------------------------------------ colour spaces


def srgb_to_linear(c):
    """sRGB-encoded components in [0, 1] to linear light (IEC 61966-2-1)."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    """Linear components in [0, 1] to sRGB encoding."""
    c = np.clip(np.asarray(c, dtype=float), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1.0 / 2.4) - 0.055)


def _hex(code):
    code = code.lstrip("#")
    return [int(code[i:i + 2], 16) / 255.0 for i in (0, 2, 4)]


# Anchor colours, sRGB. Ramps are interpolated in sRGB between anchors (as the published
# maps are), then converted to linear once, into a lookup table.
SEQUENTIAL_ANCHORS = [_hex(c) for c in (
    "#440154", "#472d7b", "#3b528b", "#2c728e", "#21918c",
    "#28ae80", "#5ec962", "#addc30", "#fde725")]
DIVERGING_ANCHORS = [_hex(c) for c in (
    "#2166ac", "#4393c3", "#92c5de", "#f7f7f7", "#f4a582", "#d6604d", "#b2182b")]

# Trichotomy classes (core.analysis: 0 flat, 1 convex, 2 concave, 3 saddle).
CATEGORY_LABELS = ("flat", "convex", "concave", "saddle")
CATEGORY_SRGB = [_hex(c) for c in ("#d9d9d9", "#e02020", "#20a040", "#f0d020")]
UNDEFINED_SRGB = _hex("#6e6e6e")
UNDEFINED_RGB = srgb_to_linear(UNDEFINED_SRGB).astype(np.float32)

_LUT_SIZE = 1024
KINDS = ("sequential", "diverging", "categorical")


def _ramp_lut(anchors, size=_LUT_SIZE):
    anchors = np.asarray(anchors, dtype=float)
    x = np.linspace(0.0, 1.0, len(anchors))
    t = np.linspace(0.0, 1.0, size)
    srgb = np.stack([np.interp(t, x, anchors[:, k]) for k in range(3)], axis=-1)
    return srgb_to_linear(srgb)


_LUTS = {"sequential": _ramp_lut(SEQUENTIAL_ANCHORS), "diverging": _ramp_lut(DIVERGING_ANCHORS)}
_CATEGORY_RGB = srgb_to_linear(np.asarray(CATEGORY_SRGB))


def _check_kind(kind):
    if kind not in KINDS:
        raise ValueError(f"colour map kind must be one of {KINDS}, got {kind!r}")


def ramp(t, kind="sequential"):
    """Linear RGB (..., 3) of a ramp at positions ``t`` in [0, 1] (clamped)."""
    _check_kind(kind)
    if kind == "categorical":
        raise ValueError("a categorical map has no ramp; use map_values")
    lut = _LUTS[kind]
    t = np.clip(np.nan_to_num(np.asarray(t, dtype=float), nan=0.5), 0.0, 1.0)
    x = t * (len(lut) - 1)
    i = np.minimum(x.astype(np.int64), len(lut) - 2)
    f = (x - i)[..., None]
    return lut[i] * (1.0 - f) + lut[i + 1] * f


# ------------------------------------------------------------------ ranges


def auto_range(values, undefined=None, kind="sequential", percentiles=(2.0, 98.0)):
    """Robust range of the defined, finite values: the given percentiles (2nd-98th by
    default), made symmetric around 0 for a diverging map. Returns ``(lo, hi)`` with
    ``lo <= hi``; ``(0.0, 0.0)`` when no value is defined."""
    _check_kind(kind)
    values = np.asarray(values, dtype=float)
    ok = np.isfinite(values)
    if undefined is not None:
        ok &= ~np.asarray(undefined, dtype=bool)
    good = values[ok]
    if good.size == 0:
        return 0.0, 0.0
    if kind == "categorical":
        return float(good.min()), float(good.max())
    lo, hi = np.percentile(good, percentiles)
    lo, hi = float(lo), float(hi)
    if kind == "diverging":
        r = max(abs(lo), abs(hi))
        return -r, r
    return lo, hi


@dataclass
class ColorResult:
    """Colours of one property grid, and what went into them.

    rgba: float32 (..., 4), linear, alpha 1. lo, hi: the range used. n_undefined: points
    coloured grey (undefined mask or NaN). n_below, n_above: defined points clamped to the
    end colours."""
    rgba: np.ndarray
    lo: float
    hi: float
    n_undefined: int
    n_below: int
    n_above: int


def map_values(values, undefined=None, kind="sequential", value_range=None,
               percentiles=(2.0, 98.0)):
    """Colours for property values: Auto range (``value_range=None``, see
    :func:`auto_range`) or the user's ``(lo, hi)`` with clamping. Returns a
    :class:`ColorResult`; its ``rgba`` never holds NaN or inf.

    Categorical values are class indices into ``CATEGORY_SRGB``; any other value is
    undefined."""
    _check_kind(kind)
    values = np.asarray(values)
    shape = values.shape
    vals = values.astype(float, copy=False)
    bad = np.isnan(vals)
    if undefined is not None:
        bad = bad | np.broadcast_to(np.asarray(undefined, dtype=bool), shape)
    rgba = np.empty(shape + (4,), dtype=np.float32)
    rgba[..., 3] = 1.0
    if kind == "categorical":
        idx = np.where(bad, -1, np.nan_to_num(vals, nan=-1, posinf=-1, neginf=-1)).astype(np.int64)
        bad = bad | (idx < 0) | (idx >= len(_CATEGORY_RGB))
        rgba[..., :3] = _CATEGORY_RGB[np.clip(idx, 0, len(_CATEGORY_RGB) - 1)]
        rgba[bad, :3] = UNDEFINED_RGB
        lo, hi = 0.0, float(len(_CATEGORY_RGB) - 1)
        return ColorResult(rgba, lo, hi, int(bad.sum()), 0, 0)
    if value_range is None:
        lo, hi = auto_range(vals, bad, kind, percentiles)
    else:
        lo, hi = (float(v) for v in value_range)
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError(f"colour range must be finite, got ({lo}, {hi})")
        if hi < lo:
            lo, hi = hi, lo
    good = ~bad
    below = good & (vals < lo)
    above = good & (vals > hi)
    if hi > lo:
        with np.errstate(invalid="ignore", over="ignore"):
            t = (np.clip(vals, lo, hi) - lo) / (hi - lo)
    else:  # degenerate range (e.g. a sphere's constant K): everything at the middle
        t = np.where(below, 0.0, np.where(above, 1.0, 0.5))
    t = np.where(good, t, 0.5)
    rgba[..., :3] = ramp(t, kind)
    rgba[bad, :3] = UNDEFINED_RGB
    return ColorResult(rgba, lo, hi, int(bad.sum()), int(below.sum()), int(above.sum()))


# ------------------------------------------------------------------ ticks and labels


def nice_ticks(lo, hi, count=5):
    """Round tick values (1-2-5 steps) inside [lo, hi], about ``count`` of them; the ends
    are always included when the range is degenerate."""
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ValueError(f"ticks need a finite range, got ({lo}, {hi})")
    if hi <= lo:
        return np.array([lo])
    raw = (hi - lo) / max(count - 1, 1)
    mag = 10.0 ** np.floor(np.log10(raw))
    step = mag * min((s for s in (1.0, 2.0, 2.5, 5.0, 10.0) if s * mag >= raw * 0.999),
                     default=10.0)
    first = np.ceil(lo / step - 1e-9) * step
    ticks = np.arange(first, hi + step * 1e-9, step)
    ticks[np.abs(ticks) < step * 1e-9] = 0.0
    return ticks


def format_value(value, step=None):
    """Compact label: fixed-point for moderate magnitudes, otherwise ``1.2e-05``."""
    value = float(value)
    if value == 0.0:
        return "0"
    if not np.isfinite(value):
        return "inf" if value > 0 else "-inf"
    mag = abs(value)
    if 1e-3 <= mag < 1e5:
        decimals = 0
        if step is not None and step > 0:
            # enough decimals that the step itself prints exactly (2.5 needs one)
            decimals = next((d for d in range(7)
                             if abs(round(step, d) - step) <= 1e-9 * step), 6)
        else:
            decimals = max(0, 3 - int(np.floor(np.log10(mag))))
        text = f"{value:.{min(decimals, 6)}f}"
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        return text
    mantissa, exponent = f"{value:.2e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


UNIT_LABELS = {"degrees": "°", "": ""}


def unit_label(unit):
    return UNIT_LABELS.get(unit, unit)


def legend_ticks(lo, hi, kind="sequential", unit="", count=5):
    """Ticks for a viewport overlay drawn with blf: a list of ``(value, label, rgba)``
    with linear float RGBA. Categorical maps list their classes (value = class index)."""
    _check_kind(kind)
    if kind == "categorical":
        out = [(float(i), CATEGORY_LABELS[i], tuple(np.append(_CATEGORY_RGB[i], 1.0)))
               for i in range(len(CATEGORY_LABELS))]
        out.append((float("nan"), "undefined", tuple(np.append(UNDEFINED_RGB, 1.0))))
        return out
    ticks = nice_ticks(lo, hi, count)
    step = ticks[1] - ticks[0] if len(ticks) > 1 else None
    if hi > lo:
        colours = ramp((ticks - lo) / (hi - lo), kind)
    else:
        colours = ramp(np.full(len(ticks), 0.5), kind)
    suffix = unit_label(unit)
    return [(float(v), format_value(v, step) + suffix, tuple(np.append(c, 1.0)))
            for v, c in zip(ticks, colours)]


# ------------------------------------------------------------------ bitmap font
# 5x7 glyphs, one string of 7 rows per character ('#' = ink). Enough for numbers, units
# and the class names.
_GLYPHS = {
    "=": (".....", ".....", "#####", ".....", "#####", ".....", "....."),
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("####.", "....#", "....#", ".###.", "....#", "....#", "####."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    "/": (".....", "....#", "...#.", "..#..", ".#...", "#....", "....."),
    " ": (".....",) * 7,
    "(": ("...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."),
    ")": (".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."),
    "_": (".....", ".....", ".....", ".....", ".....", ".....", "#####"),
    ",": (".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."),
    ":": (".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."),
    "°": (".##..", "#..#.", ".##..", ".....", ".....", ".....", "....."),
    "²": (".##..", "...#.", "..#..", ".###.", ".....", ".....", "....."),
    "a": (".....", ".....", ".###.", "....#", ".####", "#...#", ".####"),
    "b": ("#....", "#....", "####.", "#...#", "#...#", "#...#", "####."),
    "c": (".....", ".....", ".###.", "#....", "#....", "#...#", ".###."),
    "d": ("....#", "....#", ".####", "#...#", "#...#", "#...#", ".####"),
    "e": (".....", ".....", ".###.", "#...#", "#####", "#....", ".###."),
    "f": ("..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#..."),
    "g": (".....", ".....", ".####", "#...#", ".####", "....#", ".###."),
    "h": ("#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#"),
    "i": ("..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."),
    "j": ("...#.", ".....", "..##.", "...#.", "...#.", "#..#.", ".##.."),
    "k": ("#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#."),
    "l": (".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "m": (".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"),
    "n": (".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"),
    "o": (".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."),
    "p": (".....", ".....", "####.", "#...#", "####.", "#....", "#...."),
    "q": (".....", ".....", ".####", "#...#", ".####", "....#", "....#"),
    "r": (".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."),
    "s": (".....", ".....", ".####", "#....", ".###.", "....#", "####."),
    "t": (".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."),
    "u": (".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"),
    "v": (".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#.."),
    "w": (".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#."),
    "x": (".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"),
    "y": (".....", ".....", "#...#", "#...#", ".####", "....#", ".###."),
    "z": (".....", ".....", "#####", "...#.", "..#..", ".#...", "#####"),
}
GLYPH_W, GLYPH_H = 5, 7
_GLYPH_BITS = {ch: np.array([[c == "#" for c in row] for row in rows], dtype=bool)
               for ch, rows in _GLYPHS.items()}


def text_mask(text, scale=1):
    """Boolean ink mask (7*scale, 6*len*scale) of ``text`` in the built-in 5x7 font (one
    column of spacing per glyph). Unknown characters render as a blank."""
    text = text.lower()
    if not text:
        return np.zeros((GLYPH_H * scale, 0), dtype=bool)
    cols = [np.hstack([_GLYPH_BITS.get(ch, _GLYPH_BITS[" "]),
                       np.zeros((GLYPH_H, 1), dtype=bool)]) for ch in text]
    mask = np.hstack(cols)[:, :-1]
    return np.kron(mask, np.ones((scale, scale), dtype=bool))


def _blit(image, mask, top, left, rgb):
    h, w = mask.shape
    H, W = image.shape[:2]
    top, left = int(top), int(left)
    t0, l0 = max(top, 0), max(left, 0)
    t1, l1 = min(top + h, H), min(left + w, W)
    if t1 <= t0 or l1 <= l0:
        return
    sub = mask[t0 - top:t1 - top, l0 - left:l1 - left]
    region = image[t0:t1, l0:l1]
    region[sub, :3] = rgb
    region[sub, 3] = 1.0


def _titled_canvas(height, width, background, title, scale, pad, line):
    """An RGBA canvas filled with ``background`` and the title line drawn at the top;
    returns (image, first free row)."""
    img = np.zeros((height, width, 4), dtype=np.float32)
    img[:] = background
    y = pad
    if title:
        _blit(img, text_mask(title, scale), y, pad, np.ones(3, dtype=np.float32))
        y += line
    return img, y


def legend_raster(lo, hi, kind="sequential", unit="", title="", count=5, width=320,
                  bar_height=20, scale=1, background=(0.0, 0.0, 0.0, 0.0)):
    """Legend as a float32 RGBA raster (H, W, 4), linear colour, row 0 at the top: an
    optional title line, a horizontal colour bar from lo (left) to hi (right), tick marks
    and labels with the unit under it. A categorical legend shows one swatch per class
    plus the undefined grey. Text is white on the (by default transparent) background."""
    _check_kind(kind)
    pad = 4 * scale
    line = (GLYPH_H + 3) * scale
    ink = np.ones(3, dtype=np.float32)
    if kind == "categorical":
        items = legend_ticks(lo, hi, kind)
        height = pad + (line if title else 0) + len(items) * (line + scale) + pad
        img, y = _titled_canvas(height, width, background, title, scale, pad, line)
        for _, label, rgba in items:
            sw = GLYPH_H * scale
            img[y:y + sw, pad:pad + 2 * sw, :3] = rgba[:3]
            img[y:y + sw, pad:pad + 2 * sw, 3] = 1.0
            _blit(img, text_mask(label, scale), y, pad + 3 * sw, ink)
            y += line + scale
        return img
    ticks = legend_ticks(lo, hi, kind, "", count)
    suffix = unit_label(unit)
    if suffix:
        title = f"{title} ({suffix})" if title else f"({suffix})"
    height = pad + (line if title else 0) + bar_height + 3 * scale + line + pad
    img, y = _titled_canvas(height, width, background, title, scale, pad, line)
    # the bar is inset so that end labels fit
    left, right = pad + 12 * scale, width - pad - 12 * scale
    n = max(right - left, 2)
    img[y:y + bar_height, left:left + n, :3] = ramp(np.linspace(0.0, 1.0, n), kind)[None]
    img[y:y + bar_height, left:left + n, 3] = 1.0
    y += bar_height
    last_end = -width
    for value, label, _ in ticks:
        frac = (value - lo) / (hi - lo) if hi > lo else 0.5
        x = left + int(round(frac * (n - 1)))
        x0 = max(x - scale // 2, 0)
        img[y:y + 3 * scale, x0:x0 + scale, :3] = ink
        img[y:y + 3 * scale, x0:x0 + scale, 3] = 1.0
        mask = text_mask(label, scale)
        lx = int(np.clip(x - mask.shape[1] // 2, 0, max(width - mask.shape[1], 0)))
        if lx < last_end + 2 * scale:  # labels would touch: skip this one
            continue
        _blit(img, mask, y + 3 * scale, lx, ink)
        last_end = lx + mask.shape[1]
    return img


def key_raster(items, title="", scale=2, width=None, background=(0.0, 0.0, 0.0, 0.55)):
    """A key naming what a render shows: one swatch and label per item, ``items`` as
    (label, sRGB (3,)) pairs, white text on a translucent dark panel (linear RGBA raster,
    row 0 at the top, as ``legend_raster``)."""
    pad = 4 * scale
    line = (GLYPH_H + 3) * scale
    sw = GLYPH_H * scale
    labels = [title] + [label for label, _ in items]
    widest = max(text_mask(label, scale).shape[1] for label in labels)
    width = width or pad + 3 * sw + widest + pad
    height = pad + (line if title else 0) + len(items) * (line + scale) + pad
    img, y = _titled_canvas(height, width, np.asarray(background, dtype=np.float32), title,
                            scale, pad, line)
    for label, srgb in items:
        img[y:y + sw, pad:pad + 2 * sw, :3] = srgb_to_linear(np.asarray(srgb, dtype=float))
        img[y:y + sw, pad:pad + 2 * sw, 3] = 1.0
        _blit(img, text_mask(label, scale), y, pad + 3 * sw, np.ones(3, dtype=np.float32))
        y += line + scale
    return img


# ------------------------------------------------------------------ PNG


def _png_chunk(tag, data):
    body = tag + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def to_srgb8(rgba):
    """float linear RGBA (H, W, 4) to uint8 sRGB (alpha kept linear)."""
    rgba = np.nan_to_num(np.asarray(rgba, dtype=float), nan=0.0, posinf=1.0, neginf=0.0)
    out = np.empty(rgba.shape, dtype=np.uint8)
    out[..., :3] = np.round(linear_to_srgb(rgba[..., :3]) * 255.0)
    out[..., 3] = np.round(np.clip(rgba[..., 3], 0.0, 1.0) * 255.0)
    return out


def write_png(path, rgba):
    """Write an RGBA image (H, W, 4), row 0 at the top, as an 8-bit PNG with numpy and
    zlib only. Float input is linear colour (converted to sRGB); uint8 input is written as
    it is."""
    rgba = np.asarray(rgba)
    if rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"write_png needs an (H, W, 4) RGBA array, got shape {rgba.shape}")
    pixels = rgba if rgba.dtype == np.uint8 else to_srgb8(rgba)
    h, w = pixels.shape[:2]
    raw = np.zeros((h, 1 + 4 * w), dtype=np.uint8)  # filter byte 0 (None) per row
    raw[:, 1:] = pixels.reshape(h, 4 * w)
    data = b"".join([
        b"\x89PNG\r\n\x1a\n",
        _png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)),
        _png_chunk(b"sRGB", b"\x00"),
        _png_chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)),
        _png_chunk(b"IEND", b""),
    ])
    with open(path, "wb") as handle:
        handle.write(data)
    return path
