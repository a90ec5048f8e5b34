"""Colour maps, ranges, legend raster and the pure-numpy PNG writer (core.colormap)."""
import struct
import zlib

import numpy as np
import pytest

from core import colormap as cm


def decode_png(data):
    """Minimal PNG reader for what write_png produces (8-bit RGBA, filter 0 rows)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    idat = b""
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        tag = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        assert crc == zlib.crc32(tag + body) & 0xFFFFFFFF, tag
        chunks[tag] = body
        if tag == b"IDAT":
            idat += body
        pos += 12 + length
    w, h, depth, ctype, _, _, _ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    assert (depth, ctype) == (8, 6) and b"IEND" in chunks
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + 4 * w)
    assert np.all(raw[:, 0] == 0)
    return raw[:, 1:].reshape(h, w, 4)


def test_srgb_roundtrip_and_anchor_colours():
    x = np.linspace(0, 1, 101)
    assert np.allclose(cm.linear_to_srgb(cm.srgb_to_linear(x)), x, atol=1e-12)
    for kind, anchors in (("sequential", cm.SEQUENTIAL_ANCHORS),
                          ("diverging", cm.DIVERGING_ANCHORS)):
        t = np.linspace(0, 1, len(anchors))
        got = cm.linear_to_srgb(cm.ramp(t, kind))
        assert np.allclose(got, anchors, atol=2e-3), kind


def test_sequential_ramp_is_monotone_in_luminance():
    rgb = cm.ramp(np.linspace(0, 1, 256), "sequential")
    lum = rgb @ np.array([0.2126, 0.7152, 0.0722])
    assert np.all(np.diff(lum) > 0)


def test_diverging_is_blue_white_red_and_symmetric_auto_range():
    values = np.array([-3.0, -1.0, 0.0, 0.5, 2.0])
    res = cm.map_values(values, kind="diverging", percentiles=(0, 100))
    assert res.lo == -3.0 and res.hi == 3.0
    blue, mid, red = res.rgba[0, :3], res.rgba[2, :3], cm.ramp(np.array([1.0]), "diverging")[0]
    assert blue[2] > blue[0] and red[0] > red[2]  # blue end, red end
    assert np.all(mid > 0.85)  # 0 sits on the white centre
    assert res.rgba.dtype == np.float32 and res.rgba.shape == (5, 4)
    assert np.all(res.rgba[:, 3] == 1.0)


def test_auto_range_is_robust():
    rng = np.random.default_rng(0)
    values = rng.normal(size=10000)
    values[:5] = 1e9  # outliers do not stretch the map
    lo, hi = cm.auto_range(values)
    assert -2.2 < lo < -1.8 and 1.8 < hi < 2.2
    res = cm.map_values(values)
    assert res.n_above >= 5 and res.n_below > 0 and res.n_undefined == 0
    # undefined and non-finite values are left out of the percentiles
    und = np.zeros(values.shape, bool)
    und[5:100] = True
    values[5:100] = -1e12
    assert cm.auto_range(values, und) == pytest.approx((lo, hi), abs=0.05)


def test_user_range_clamps_and_counts():
    values = np.array([-5.0, 0.0, 0.5, 1.0, 7.0])
    res = cm.map_values(values, value_range=(1.0, 0.0))  # swapped ends are sorted
    assert (res.lo, res.hi) == (0.0, 1.0)
    assert res.n_below == 1 and res.n_above == 1
    ends = cm.ramp(np.array([0.0, 1.0]), "sequential").astype(np.float32)
    assert np.allclose(res.rgba[0, :3], ends[0]) and np.allclose(res.rgba[-1, :3], ends[1])
    with pytest.raises(ValueError):
        cm.map_values(values, value_range=(0.0, np.inf))


def test_undefined_nan_and_inf_never_reach_the_output():
    values = np.array([[np.nan, np.inf, -np.inf], [1.0, 2.0, 3.0]])
    und = np.array([[False, False, False], [True, False, False]])
    for kind in ("sequential", "diverging"):
        res = cm.map_values(values, und, kind)
        assert np.all(np.isfinite(res.rgba))
        assert res.n_undefined == 2  # the NaN and the masked point
        assert np.allclose(res.rgba[0, 0, :3], cm.UNDEFINED_RGB)
        assert np.allclose(res.rgba[1, 0, :3], cm.UNDEFINED_RGB)
        assert res.n_above >= 1 and res.n_below >= 1  # +inf and -inf clamp to the ends
    # the undefined grey is distinct from every ramp colour
    for kind in ("sequential", "diverging"):
        lut = cm.ramp(np.linspace(0, 1, 512), kind)
        assert np.min(np.linalg.norm(lut - cm.UNDEFINED_RGB, axis=1)) > 0.05


def test_degenerate_range_maps_to_the_middle():
    res = cm.map_values(np.full(10, 0.25))
    assert res.lo == res.hi == 0.25
    assert np.allclose(res.rgba[:, :3], cm.ramp(np.array([0.5]), "sequential")[0])
    empty = cm.map_values(np.full(3, np.nan))
    assert empty.n_undefined == 3 and np.all(np.isfinite(empty.rgba))


def test_categorical_classes():
    cls = np.array([0, 1, 2, 3, -1, 7], dtype=np.int8)
    res = cm.map_values(cls, kind="categorical")
    assert np.allclose(res.rgba[:4, :3], cm.srgb_to_linear(np.asarray(cm.CATEGORY_SRGB)))
    assert res.n_undefined == 2 and np.allclose(res.rgba[4:, :3], cm.UNDEFINED_RGB)
    ticks = cm.legend_ticks(0, 3, "categorical")
    assert [t[1] for t in ticks] == ["flat", "convex", "concave", "saddle", "undefined"]


def test_nice_ticks_and_labels():
    t = cm.nice_ticks(-0.37, 1.26, 5)
    assert t[0] >= -0.37 and t[-1] <= 1.26 and 2 <= len(t) <= 8
    assert cm.format_value(0.5) == "0.5" and cm.format_value(0.0) == "0"
    assert cm.format_value(1.5e-6) == "1.5e-6" and cm.format_value(-12345.0) == "-12345"
    ticks = cm.legend_ticks(0.0, 90.0, "sequential", "degrees")
    assert ticks[0][1] == "0°" and ticks[-1][1].endswith("°")
    assert all(0.0 <= v <= 90.0 for v, _, _ in ticks)
    assert all(len(c) == 4 for _, _, c in ticks)
    assert len(cm.nice_ticks(2.0, 2.0)) == 1


def test_text_mask_and_legend_raster():
    mask = cm.text_mask("1/m²", scale=2)
    assert mask.shape == (14, 2 * (4 * 6 - 1)) and mask.any()
    assert not cm.text_mask("   ").any()
    img = cm.legend_raster(-0.5, 1.25, "diverging", "1/m²", title="gaussian curvature",
                           scale=1, width=300)
    assert img.dtype == np.float32 and img.ndim == 3 and img.shape[1:] == (300, 4)
    assert np.all(np.isfinite(img)) and img[..., 3].max() == 1.0
    # the bar holds the ramp: its middle row goes from blue to red
    rows = np.nonzero(img[..., 3].sum(axis=1) > 200)[0]
    assert len(rows) >= 10  # bar_height rows
    row = img[rows[len(rows) // 2]]
    opaque = np.nonzero(row[:, 3] == 1.0)[0]
    left, right = row[opaque[0], :3], row[opaque[-1], :3]
    assert left[2] > left[0] and right[0] > right[2]
    white = np.all(img[..., :3] == 1.0, axis=-1) & (img[..., 3] == 1.0)
    assert white.sum() > 100  # text was drawn
    cat = cm.legend_raster(0, 3, "categorical", title="trichotomy")
    assert cat.shape[0] > 5 * cm.GLYPH_H


def test_write_png_roundtrip(tmp_path):
    rng = np.random.default_rng(1)
    img = rng.uniform(0, 1, size=(7, 5, 4)).astype(np.float32)
    path = cm.write_png(tmp_path / "a.png", img)
    pixels = decode_png(path.read_bytes())
    assert pixels.shape == (7, 5, 4)
    assert np.array_equal(pixels, cm.to_srgb8(img))
    u8 = (rng.uniform(0, 255, size=(3, 4, 4))).astype(np.uint8)
    assert np.array_equal(decode_png(cm.write_png(tmp_path / "b.png", u8).read_bytes()), u8)
    legend = cm.legend_raster(0.0, 1.0, "sequential", "m", title="speed")
    assert decode_png(cm.write_png(tmp_path / "c.png", legend).read_bytes()).shape == legend.shape
    with pytest.raises(ValueError):
        cm.write_png(tmp_path / "d.png", np.zeros((3, 3, 3)))


def test_tick_labels_keep_the_step_decimals():
    from core.colormap import format_value, nice_ticks
    ticks = nice_ticks(0.0, 10.0, 5)
    np.testing.assert_allclose(ticks, [0, 2.5, 5, 7.5, 10])
    assert [format_value(t, 2.5) for t in ticks] == ["0", "2.5", "5", "7.5", "10"]
    assert [format_value(t, 0.02) for t in (0.02, 0.04)] == ["0.02", "0.04"]
    assert format_value(300.0, 100.0) == "300"
