"""CPU reference of the ID sampling rules — the exact conventions the raymarch shader must follow.

Pure numpy, vectorised, no GL.  Every function takes an ID volume ``ids`` of compact IDs with
shape (X, Y, Z) (the same array that goes to the R8UI/R16UI texture), an optional per-ID focus
mask, and ``points`` of shape (N, 3) in *continuous voxel coordinates* (x, y, z) = array index
order.  The tests compare the shader against these functions at sample points, and the
boundary-error study (``evaluation/interpolation_study.py``) measures them against an analytic
ground truth.

Conventions (the GLSL must do exactly this)
-------------------------------------------
Coordinates
    Voxel ``ids[i, j, k]`` has its centre at the continuous voxel coordinate (i, j, k).  In GL
    texture space that is the texel centre ``(i + 0.5) / n``: ``p = t * n - 0.5``.

Focus (applied first, before any interpolation or rounding)
    ``f(c) = c if focus[c] else 0``.  Unfocused IDs count as anonymous (0) for every rule,
    ``focus[0]`` is ignored (0 stays 0).  IDs beyond ``len(focus)`` are treated as unfocused.

The cell and its weights (``snap``, ``membership``, ``rgba``) — clamp-to-edge
    Per axis with size n:  ``q = clamp(p, 0, n - 1)``;  ``i0 = floor(q)``;
    ``i1 = min(i0 + 1, n - 1)``;  ``t = q - i0`` (the fractional weight of the upper corner).
    This is GL_LINEAR with GL_CLAMP_TO_EDGE computed by hand (integer textures cannot be
    filtered, so the shader does ``texelFetch`` on the 8 corners).  Outside the grid the sample
    therefore takes the value of the nearest face/edge/corner cell, never 0.
    Corner order k = dx + 2·dy + 4·dz (bit 0 = x); corner k sits at
    (i0 or i1 in x, ...), weight ``w_k = Πaxes (t if d else 1 - t)``.

``nearest``
    ``i = clamp(floor(p + 0.5), 0, n - 1)`` per axis (what GL_NEAREST does: an exact .5 rounds
    *up*), result ``f(ids[i])``.

``snap`` (paper §3.2.4, eq. 9, universal threshold 0.5)
    ``c_k = f(ids[corner k])``.  If all 8 ``c_k`` are equal (a "simple" cell) the result is that
    ID.  Otherwise ``mn = min c_k``, ``mx = max c_k`` and the normalised ID-trilinear value is
    ``s = Σ_k w_k · (c_k - mn) / (mx - mn)``; the result is ``mx if s > 0.5 else mn``
    (an exact 0.5 goes to the SMALLER ID, the same tie-break as ``membership``).
    Compute ``s`` from the differences ``c_k - mn`` as written, NOT as
    ``(Σ w_k c_k - mn) / (mx - mn)``: with float32 and IDs up to 65535 the raw sum loses the
    fraction.  Zero-weight corners still count for ``mn``/``mx`` (the cell is the 8 corners).
    Anonymous 0 takes part like any ID.  Limitation (measured by the study): in a cell with three
    or more distinct IDs an intermediate ID can never be the result.

``membership``
    For each distinct corner ID sum the weights of the corners holding it; the ID with the
    largest sum wins.  Tie-break: on exactly equal sums the SMALLER ID wins.  Anonymous 0 takes
    part like any ID (a sample that is mostly background is background).  A GLSL loop that gives
    exactly this: ``best = -1; for k in 0..7 { s = Σ_j (c_j == c_k ? w_j : 0);
    if (s > best || (s == best && c_k < bestId)) { best = s; bestId = c_k; } }`` (sums in
    corner order j = 0..7).  For a cell with exactly two IDs it equals ``snap``.

``rgba`` (the standard approach the paper criticises; kept to show blended colour bands)
    ``colour = Σ_k w_k · table[c_k]`` with ``table`` the per-compact-ID RGBA rows
    (``LookupTable.rgba_array(values)``, row 0 = anonymous, normally transparent) — straight
    (non-premultiplied) RGBA, like GL_LINEAR on an RGBA colour volume.  ``associated=True``
    interpolates premultiplied colours instead and un-premultiplies the result (alpha 0 → 0).
    :func:`match_lut_colour` tells whether a colour equals some LUT row.

Precision: the reference works in float64; the shader in float32.  They can only disagree on
points whose decision lies within ~1e-6 of a tie (see :func:`decision_margin`); tests exclude
those and say so.
"""

from __future__ import annotations

import numpy as np

from tagcast.errors import TagcastError

RULES = ("nearest", "snap", "membership")
"""The ID-valued rules (``rgba`` returns colours, see :func:`sample_rgba`)."""

_CHUNK = 1 << 16  # points per vectorised block: keeps the (N, 8, 8) membership scratch ~ 40 MB


# ---- validation ----------------------------------------------------------------------------
def _check(ids, points, focus):
    ids = np.asarray(ids)
    if ids.ndim != 3 or ids.dtype.kind not in "iu":
        raise TagcastError(f"sampling reference: ids must be a 3D integer array, got shape "
                           f"{ids.shape} dtype {ids.dtype}")
    if min(ids.shape) < 1:
        raise TagcastError(f"sampling reference: ids has an empty axis, shape {ids.shape}")
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise TagcastError(f"sampling reference: points must have shape (N, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise TagcastError("sampling reference: points contain NaN or infinity")
    fmask = None if focus is None else np.asarray(focus, dtype=bool).ravel()
    return ids, pts, fmask


def apply_focus(values, focus) -> np.ndarray:
    """Map IDs to ``c if focus[c] else 0`` (``focus=None``: everything in focus).

    IDs at or beyond ``len(focus)`` count as unfocused; ID 0 stays 0.
    """
    v = np.asarray(values).astype(np.int64)
    if focus is None:
        return v
    f = np.asarray(focus, dtype=bool).ravel()
    keep = np.zeros(v.shape, bool)
    inside = v < len(f)
    keep[inside] = f[v[inside]]
    return np.where(keep, v, 0)


# ---- the cell --------------------------------------------------------------------------------
def cell_corners(ids, points, focus=None) -> tuple[np.ndarray, np.ndarray]:
    """The 8 corner IDs (after focus) and trilinear weights of each point's cell.

    Returns ``(corners, weights)``, both (N, 8); corner k = dx + 2·dy + 4·dz, weights sum to 1.
    Clamp-to-edge as in the module docstring.

    >>> ids = np.zeros((2, 2, 2), np.uint8); ids[1] = 3
    >>> c, w = cell_corners(ids, [[0.25, 0.0, 0.0]])
    >>> c[0].tolist(), np.round(w[0], 3).tolist()
    ([0, 3, 0, 3, 0, 3, 0, 3], [0.75, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    """
    ids, pts, fmask = _check(ids, points, focus)
    n = np.array(ids.shape)
    q = np.clip(pts, 0.0, n - 1)
    i0 = np.floor(q).astype(np.int64)
    i1 = np.minimum(i0 + 1, n - 1)
    t = q - i0
    corners = np.empty((len(pts), 8), np.int64)
    weights = np.empty((len(pts), 8), np.float64)
    for k in range(8):
        d = ((k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1)
        ix = [i1[:, a] if d[a] else i0[:, a] for a in range(3)]
        corners[:, k] = ids[ix[0], ix[1], ix[2]]
        w = np.ones(len(pts))
        for a in range(3):
            w = w * (t[:, a] if d[a] else 1.0 - t[:, a])
        weights[:, k] = w
    return apply_focus(corners, fmask), weights


def distinct_corner_count(ids, points, focus=None) -> np.ndarray:
    """(N,) number of distinct IDs (after focus) among each point's 8 cell corners (1..8)."""
    corners, _ = cell_corners(ids, points, focus)
    s = np.sort(corners, axis=1)
    return 1 + np.count_nonzero(np.diff(s, axis=1), axis=1)


# ---- the rules --------------------------------------------------------------------------------
def sample_nearest(ids, points, focus=None) -> np.ndarray:
    """(N,) int64 ID of the nearest voxel: ``clamp(floor(p + 0.5))`` per axis, then focus."""
    ids, pts, fmask = _check(ids, points, focus)
    n = np.array(ids.shape)
    i = np.clip(np.floor(pts + 0.5).astype(np.int64), 0, n - 1)
    return apply_focus(ids[i[:, 0], i[:, 1], i[:, 2]], fmask)


def _snap_from(corners, weights):
    mn = corners.min(axis=1)
    mx = corners.max(axis=1)
    span = np.maximum(mx - mn, 1)  # 1 in simple cells (result is mn == mx anyway)
    s = np.zeros(len(corners))
    for k in range(8):  # corner order, like the shader
        s = s + weights[:, k] * ((corners[:, k] - mn) / span)
    return np.where((mx != mn) & (s > 0.5), mx, mn)


def _membership_from(corners, weights):
    out = np.empty(len(corners), np.int64)
    for a in range(0, len(corners), _CHUNK):
        c = corners[a:a + _CHUNK]
        w = weights[a:a + _CHUNK]
        same = c[:, :, None] == c[:, None, :]                     # (n, k, j)
        score = np.zeros(c.shape, np.float64)
        for j in range(8):                                         # sum in corner order j
            score = score + np.where(same[:, :, j], w[:, j:j + 1], 0.0)
        best = score.max(axis=1, keepdims=True)
        big = np.iinfo(np.int64).max
        out[a:a + _CHUNK] = np.where(score == best, c, big).min(axis=1)  # tie: smaller ID
    return out


def sample_snap(ids, points, focus=None) -> np.ndarray:
    """(N,) int64 ID by the paper's universal-threshold rule (module docstring, ``snap``)."""
    return _snap_from(*cell_corners(ids, points, focus))


def sample_membership(ids, points, focus=None) -> np.ndarray:
    """(N,) int64 ID with the largest summed trilinear weight; ties → smaller ID."""
    return _membership_from(*cell_corners(ids, points, focus))


def sample_ids(ids, points, rule: str, focus=None) -> np.ndarray:
    """Dispatch to ``sample_<rule>`` for ``rule`` in :data:`RULES`."""
    if rule == "nearest":
        return sample_nearest(ids, points, focus)
    if rule == "snap":
        return sample_snap(ids, points, focus)
    if rule == "membership":
        return sample_membership(ids, points, focus)
    raise TagcastError(f"unknown sampling rule {rule!r}; use one of {', '.join(RULES)}")


def sample_all(ids, points, focus=None) -> dict[str, np.ndarray]:
    """All three ID rules plus ``"n_distinct"`` (distinct corner IDs), sharing one corner fetch."""
    corners, weights = cell_corners(ids, points, focus)
    s = np.sort(corners, axis=1)
    return {
        "nearest": sample_nearest(ids, points, focus),
        "snap": _snap_from(corners, weights),
        "membership": _membership_from(corners, weights),
        "n_distinct": 1 + np.count_nonzero(np.diff(s, axis=1), axis=1),
    }


def _check_table(table):
    tab = np.asarray(table, dtype=np.float64)
    if tab.ndim != 2 or tab.shape[1] != 4 or len(tab) < 1:
        raise TagcastError(f"sampling reference: LUT table must have shape (n_ids, 4), got {tab.shape}")
    return tab


def sample_rgba(ids, points, table, focus=None, *, associated: bool = False) -> np.ndarray:
    """(N, 4) float64 colour from interpolating the corners' LUT colours (the ``rgba`` rule).

    ``table`` is (n_ids, 4) RGBA per compact ID (e.g. ``LookupTable.rgba_array(values)``);
    unfocused corners use row 0.  ``associated=True`` interpolates premultiplied colour and
    returns it un-premultiplied.  IDs beyond the table raise TagcastError.
    """
    tab = _check_table(table)
    corners, weights = cell_corners(ids, points, focus)
    if corners.size and corners.max() >= len(tab):
        raise TagcastError(f"sampling reference: ID {int(corners.max())} has no LUT row "
                           f"(table has {len(tab)} rows)")
    rows = tab[corners]                                           # (N, 8, 4)
    if associated:
        rows = np.concatenate([rows[..., :3] * rows[..., 3:], rows[..., 3:]], axis=-1)
    col = np.einsum("nk,nkc->nc", weights, rows)
    if associated:
        a = col[:, 3:]
        col[:, :3] = np.where(a > 0, col[:, :3] / np.where(a > 0, a, 1), 0.0)
    return col


def match_lut_colour(rgba, table, focus=None, *, atol: float = 1.0 / 255) -> np.ndarray:
    """(N,) compact ID whose LUT colour equals ``rgba`` (all 4 channels within ``atol``), else -1.

    Only focused IDs and row 0 (anonymous) are candidates; when several rows match, the smallest
    ID is returned.  ``atol`` defaults to one 8-bit step: a colour read back from an RGBA8
    framebuffer is off by up to half a step, so a tighter tolerance would miss exact LUT colours.
    """
    tab = _check_table(table)
    col = np.asarray(rgba, dtype=np.float64).reshape(-1, 4)
    cand = np.arange(len(tab))
    if focus is not None:
        cand = cand[apply_focus(cand, focus) == cand]               # keeps 0 and focused IDs
    out = np.full(len(col), -1, np.int64)
    for c in cand[::-1]:                                           # reverse: smallest ID wins
        hit = np.all(np.abs(col - tab[c]) <= atol, axis=1)
        out[hit] = c
    return out


def is_lut_colour(rgba, table, focus=None, *, atol: float = 1.0 / 255) -> np.ndarray:
    """(N,) bool: the colour is some object's LUT colour (or the anonymous row 0)."""
    return match_lut_colour(rgba, table, focus, atol=atol) >= 0


# ---- how far a decision is from a tie (for float32-vs-float64 comparisons) -----------------
def decision_margin(ids, points, rule: str, focus=None) -> np.ndarray:
    """(N,) distance of each point's decision from a tie, in the rule's own units.

    ``nearest``: min over axes of |frac(p) - 0.5| (inf where clamping decides);
    ``snap``: |s - 0.5| (inf in simple cells); ``membership``: best sum minus the runner-up's
    (inf when one ID holds all 8 corners).  A shader in float32 can differ from this float64
    reference only where the margin is below ~1e-5.
    """
    ids_, pts, _ = _check(ids, points, focus)
    if rule == "nearest":
        n = np.array(ids_.shape)
        m = np.abs(pts - np.floor(pts) - 0.5)
        m = np.where((pts < 0) | (pts > n - 1), np.inf, m)
        return m.min(axis=1)
    corners, weights = cell_corners(ids, points, focus)
    simple = corners.min(axis=1) == corners.max(axis=1)
    if rule == "snap":
        mn, mx = corners.min(axis=1), corners.max(axis=1)
        span = np.maximum(mx - mn, 1)
        s = (weights * ((corners - mn[:, None]) / span[:, None])).sum(axis=1)
        return np.where(simple, np.inf, np.abs(s - 0.5))
    if rule == "membership":
        same = corners[:, :, None] == corners[:, None, :]
        score = np.where(same, weights[:, None, :], 0.0).sum(axis=2)
        win = _membership_from(corners, weights)
        best = score.max(axis=1)
        other = np.where(corners != win[:, None], score, -np.inf).max(axis=1)
        return np.where(simple, np.inf, best - other)
    raise TagcastError(f"unknown sampling rule {rule!r}; use one of {', '.join(RULES)}")
