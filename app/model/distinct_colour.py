"""A new object's colour: the one of a fixed categorical palette farthest from the colours in use.

The palette is Kelly's colours of maximum contrast (K. L. Kelly, "Twenty-two colors of maximum
contrast", Color Engineering 3(6), 1965) without its white, black and grey — objects are drawn
over a grey scan on a black background, and the background seeds are white.  "Farthest" is the
largest smallest CIEDE2000 colour difference (ΔE00, computed here from sRGB through CIELAB, D65)
to every colour in use: the lookup table's objects in focus and the background.  CIEDE2000 and
not the plain Lab distance (ΔE76): ΔE76 overstates differences among saturated greens — the
yellow-green and the green the old golden-angle rule gave two objects are 25.7 apart in ΔE76
but 9.0 in ΔE00 (docs/walk-session9.md: told apart only by where they lie).
Ties go to the palette's order, so the same table always gives the same colour.  Pure numpy.

Only the palette's colours that stand out from the background are offered: a WCAG 2.1 contrast
ratio (relative luminance, SC 1.4.11's 3:1 for graphical objects) of at least
:data:`MIN_CONTRAST` against it.  On the viewer's black background that leaves out Kelly's
reddish brown 882D17 (2.43:1), yellowish brown 654522 (2.43:1) and olive green 2B3D26 (1.80:1,
ΔE00 21 from black, which the farthest rule alone let through: note10 found the olive hard to
see); the other 16 are 3.03:1 (violet 604E97) to 13.4:1.  On a light background the yellows go.
"""

from __future__ import annotations

import numpy as np

#: Kelly (1965) in his order, white, black and grey left out (sRGB hex as usually cited)
KELLY = ("F3C300", "875692", "F38400", "A1CAF1", "BE0032", "C2B280", "008856", "E68FAC",
         "0067A5", "F99379", "604E97", "F6A600", "B3446C", "DCD300", "882D17", "8DB600",
         "654522", "E25822", "2B3D26")

PALETTE = np.array([[int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4)] for h in KELLY])


#: the least WCAG contrast ratio against the background a colour of the palette needs to be
#: offered (WCAG 2.1 SC 1.4.11, non-text contrast of graphical objects)
MIN_CONTRAST = 3.0


def relative_luminance(rgb) -> np.ndarray:
    """WCAG 2.1 relative luminance of sRGB colours in [0, 1], shape (..., 3) → (...)."""
    c = np.asarray(rgb, float)[..., :3]
    c = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return c @ np.array([0.2126, 0.7152, 0.0722])


def contrast_ratio(rgb1, rgb2) -> np.ndarray:
    """WCAG 2.1 contrast ratio (1 … 21) of sRGB colours (broadcast over the leading axes)."""
    l1, l2 = relative_luminance(rgb1), relative_luminance(rgb2)
    return (np.maximum(l1, l2) + 0.05) / (np.minimum(l1, l2) + 0.05)


def visible_palette(background=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The palette's colours at least :data:`MIN_CONTRAST` against ``background`` (in the
    palette's order); the whole palette where none is (a mid-grey background: no colour can
    stand out there, so the farthest rule alone decides)."""
    keep = contrast_ratio(PALETTE, np.asarray(tuple(background)[:3], float)) >= MIN_CONTRAST
    return PALETTE[keep] if keep.any() else PALETTE


def srgb_to_lab(rgb) -> np.ndarray:
    """CIELAB (D65) of sRGB colours in [0, 1], shape (..., 3)."""
    c = np.asarray(rgb, float)
    c = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124564, 0.3575761, 0.1804375],
                  [0.2126729, 0.7151522, 0.0721750],
                  [0.0193339, 0.1191920, 0.9503041]])
    xyz = c @ m.T / np.array([0.95047, 1.0, 1.08883])
    d = 6 / 29
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], axis=-1)


def delta_e00(lab1, lab2) -> np.ndarray:
    """CIEDE2000 colour difference of CIELAB colours (broadcast over the leading axes)
    (Sharma, Wu, Dalal 2005, with kL = kC = kH = 1)."""
    l1, a1, b1 = np.moveaxis(np.asarray(lab1, float), -1, 0)
    l2, a2, b2 = np.moveaxis(np.asarray(lab2, float), -1, 0)
    c_bar = (np.hypot(a1, b1) + np.hypot(a2, b2)) / 2
    g = 0.5 * (1 - np.sqrt(c_bar ** 7 / (c_bar ** 7 + 25.0 ** 7)))
    a1p, a2p = a1 * (1 + g), a2 * (1 + g)
    c1p, c2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360
    dlp, dcp = l2 - l1, c2p - c1p
    dh = h2p - h1p
    dh = np.where(dh > 180, dh - 360, np.where(dh < -180, dh + 360, dh))
    dh = np.where(c1p * c2p == 0, 0.0, dh)
    dhp = 2 * np.sqrt(c1p * c2p) * np.sin(np.radians(dh / 2))
    lbp, cbp = (l1 + l2) / 2, (c1p + c2p) / 2
    hsum = h1p + h2p
    hbp = np.where(np.abs(h1p - h2p) > 180, np.where(hsum < 360, hsum + 360, hsum - 360), hsum) / 2
    hbp = np.where(c1p * c2p == 0, hsum, hbp)
    t = (1 - 0.17 * np.cos(np.radians(hbp - 30)) + 0.24 * np.cos(np.radians(2 * hbp))
         + 0.32 * np.cos(np.radians(3 * hbp + 6)) - 0.20 * np.cos(np.radians(4 * hbp - 63)))
    sl = 1 + 0.015 * (lbp - 50) ** 2 / np.sqrt(20 + (lbp - 50) ** 2)
    sc, sh = 1 + 0.045 * cbp, 1 + 0.015 * cbp * t
    rt = (-2 * np.sqrt(cbp ** 7 / (cbp ** 7 + 25.0 ** 7))
          * np.sin(np.radians(60 * np.exp(-(((hbp - 275) / 25) ** 2)))))
    return np.sqrt((dlp / sl) ** 2 + (dcp / sc) ** 2 + (dhp / sh) ** 2
                   + rt * (dcp / sc) * (dhp / sh))


def golden_angle_colour(value: int) -> tuple[float, float, float, float]:
    """A deterministic, well-spread colour for a label value (golden-angle hue walk; 0 is
    transparent): :func:`tagcast.model.lut.default_colour`, the colour of every row of a file
    without colours."""
    if value == 0:
        return (0.0, 0.0, 0.0, 0.0)
    h = (value * 0.618033988749895) % 1.0
    s, v = 0.65, 0.95
    i = int(h * 6) % 6
    f = h * 6 - int(h * 6)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    r, g, b = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]
    return (r, g, b, 1.0)


def _farthest(in_use, palette) -> tuple[tuple[float, float, float, float], float]:
    """(the colour, opaque RGBA, of ``palette`` whose smallest ΔE00 to the sRGB colours ``in_use``
    (3- or 4-tuples; alpha ignored) is largest — the palette's first when none is in use, ties to
    the palette's order —, that smallest ΔE00; inf when none is in use)."""
    used = np.array([tuple(c)[:3] for c in in_use], float).reshape(-1, 3)
    if len(used) == 0:
        rgb, gap = palette[0], float("inf")
    else:
        d = delta_e00(srgb_to_lab(palette)[:, None, :], srgb_to_lab(used)[None, :, :]).min(axis=1)
        best = int(np.argmax(d))                          # argmax: the first of equals
        rgb, gap = palette[best], float(d[best])
    return (float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0), gap


#: the palette is used up when its farthest colour is closer than this (ΔE00) to one in use
#: (the walk's "hard to tell apart" pair was 9.0): a row then takes its value's own
#: golden-angle colour, so that a twentieth object does not repeat the palette's first
USED_UP_DE00 = 10.0


def new_row_colours(lut, values, background=(0.0, 0.0, 0.0)) -> dict:
    """The colours of the rows ``lut`` lacks among the label ``values`` (0 skipped) — the one
    rule for every row tagcast adds beside others: the viewer's New object, an island's pieces,
    a value a LUT file does not name (CLI and viewer), and the colour the views and the Objects
    tab give a value before an edit stores its row (``ViewerState.entry``,
    ``LookupTable.rgba_array``).  In value order, each takes the colour of :func:`visible_palette`
    (those that stand out from ``background``) farthest (ΔE00) from the
    rows of ``values`` in focus, the ``background`` and the rows given before it (its
    golden-angle colour once the palette is used up: :data:`USED_UP_DE00`).  A whole table for
    labels from a file without colours is not this rule's: it is
    :meth:`tagcast.model.lut.LookupTable.for_values` (golden-angle, by value, unlimited in
    number).  {value: RGBA}."""
    wanted = sorted({int(v) for v in values} - {0})
    missing = [v for v in wanted if v not in lut.entries]
    in_use = [lut.entries[v].rgba for v in wanted if v in lut.entries and lut.entries[v].in_focus]
    in_use.append(tuple(background)[:3])
    palette = visible_palette(background)
    out = {}
    for v in missing:
        rgba, gap = _farthest(in_use, palette)
        out[v] = rgba if gap >= USED_UP_DE00 else golden_angle_colour(v)
        in_use.append(out[v])
    return out
