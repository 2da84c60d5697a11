"""Axial, coronal and sagittal slice images: extraction, window/level, label overlay, crosshair, pick.

Pure numpy, no GL.  Volumes are RAS+ with array axes (x, y, z) (see :mod:`tagcast.model.volume`): i grows
towards the patient's Right, j Anterior, k Superior.  Slices are shown in the radiological
convention that scanners' consoles, 3D Slicer and ITK-SNAP use:

* axial (fixed k): seen from the feet — the patient's right on the screen's left, anterior at the top;
* coronal (fixed j): seen from the front — the patient's right on the screen's left, superior at the top;
* sagittal (fixed i): seen from the patient's left — anterior on the screen's left, superior at the top.

In all three, with ``(a, b)`` the two in-plane array axes in increasing order, image pixel
``(row, col)`` is voxel ``a = A-1-col, b = B-1-row``.  That single rule is what
:func:`extract`, :func:`slice_to_voxel` and :func:`voxel_to_slice` share, so a pick lands on the
voxel that was drawn there.  Pixels are not square in general: :func:`pixel_spacing` gives the
millimetres per row and per column and :func:`fit_size` the on-screen size with the right aspect.
"""

from __future__ import annotations

import math

import numpy as np

from tagcast.errors import TagcastError

VIEWS = ("axial", "coronal", "sagittal")
FIXED_AXIS = {"axial": 2, "coronal": 1, "sagittal": 0}
IN_PLANE = {"axial": (0, 1), "coronal": (0, 2), "sagittal": (1, 2)}
# crosshair colours: the line showing plane X has X's view colour (as Slicer: red/green/yellow)
VIEW_COLOURS = {"axial": (230, 60, 60), "coronal": (60, 200, 60), "sagittal": (230, 210, 60)}


#: window/level presets for the slice views, (window, level) in HU — the usual radiology
#: settings (e.g. Radiopaedia's "windowing (CT)" table)
WL_PRESETS: dict[str, tuple[float, float]] = {
    "brain": (80.0, 40.0),
    "soft tissue": (400.0, 40.0),
    "liver": (150.0, 30.0),
    "mediastinum": (350.0, 50.0),
    "lung": (1500.0, -600.0),
    "bone": (1800.0, 400.0),
}


def _check_view(view: str) -> None:
    if not isinstance(view, str) or view not in FIXED_AXIS:
        raise TagcastError(f"unknown slice view {view!r}; use one of {', '.join(VIEWS)}")


def fixed_axis(view: str) -> int:
    """The array axis a view holds fixed (axial 2, coronal 1, sagittal 0); TagcastError for an
    unknown view name."""
    _check_view(view)
    return FIXED_AXIS[view]


def plane_number(view: str, cursor) -> int:
    """The 1-based number of the plane through ``cursor`` that ``view`` shows (what the slice
    header and the Slices tab's slider both display: plane index + 1)."""
    return int(cursor[fixed_axis(view)]) + 1


def extract(data: np.ndarray, view: str, index: int) -> np.ndarray:
    """The 2D image (rows, cols) of plane ``index`` of a 3D array, radiologically oriented.

    >>> a = np.arange(24).reshape(2, 3, 4)          # X=2, Y=3, Z=4
    >>> extract(a, "axial", 0).shape                 # rows = Y, cols = X
    (3, 2)
    >>> bool(extract(a, "axial", 0)[0, 0] == a[1, 2, 0])   # top-left: most Right, most Anterior
    True
    """
    _check_view(view)
    axis = FIXED_AXIS[view]
    index = int(np.clip(index, 0, data.shape[axis] - 1))
    # basic indexing: a view of one plane (np.take first copies a non-C-ordered array whole —
    # a memory-mapped NIfTI is Fortran-ordered — which cost seconds per slice on 1 GB volumes)
    slab = data[(slice(None),) * axis + (index,)]  # axes (a, b)
    return slab[::-1, ::-1].T


def shape_of(volume_shape, view: str) -> tuple[int, int]:
    """(rows, cols) of a view's image for a volume of ``volume_shape`` (X, Y, Z)."""
    _check_view(view)
    a, b = IN_PLANE[view]
    return int(volume_shape[b]), int(volume_shape[a])


def pixel_spacing(spacing, view: str) -> tuple[float, float]:
    """(mm per row, mm per column) of a view's image."""
    _check_view(view)
    a, b = IN_PLANE[view]
    return float(spacing[b]), float(spacing[a])


def fit_size(volume_shape, spacing, view: str, box: tuple[float, float]) -> tuple[float, float]:
    """(width, height) in screen pixels that fits ``box`` (w, h) keeping the physical aspect."""
    rows, cols = shape_of(volume_shape, view)
    row_mm, col_mm = pixel_spacing(spacing, view)
    w_mm, h_mm = cols * col_mm, rows * row_mm
    s = min(box[0] / w_mm, box[1] / h_mm) if w_mm > 0 and h_mm > 0 else 0.0
    return w_mm * s, h_mm * s


def slice_to_voxel(view: str, row: int, col: int, index: int, volume_shape) -> tuple[int, int, int]:
    """The voxel (i, j, k) shown at image pixel (row, col) of plane ``index`` (clamped inside)."""
    _check_view(view)
    a, b = IN_PLANE[view]
    ijk = [0, 0, 0]
    ijk[FIXED_AXIS[view]] = int(index)
    ijk[a] = volume_shape[a] - 1 - int(col)
    ijk[b] = volume_shape[b] - 1 - int(row)
    return tuple(int(np.clip(v, 0, n - 1)) for v, n in zip(ijk, volume_shape))  # type: ignore


def voxel_to_slice(view: str, ijk, volume_shape) -> tuple[int, int]:
    """Image pixel (row, col) where voxel ``ijk`` appears in ``view`` (inverse of the above)."""
    _check_view(view)
    a, b = IN_PLANE[view]
    return int(volume_shape[b] - 1 - ijk[b]), int(volume_shape[a] - 1 - ijk[a])


def uv_to_pixel(view: str, u: float, v: float, volume_shape) -> tuple[int, int] | None:
    """Normalised position in the drawn image (u right, v down, both in [0, 1)) → (row, col)."""
    if not (0.0 <= u < 1.0 and 0.0 <= v < 1.0):
        return None
    rows, cols = shape_of(volume_shape, view)
    return int(v * rows), int(u * cols)


def window_level(image: np.ndarray, window: float, level: float) -> np.ndarray:
    """Map data values to uint8 grey: ``level ± window/2`` spans black → white."""
    window = max(float(window), 1e-6)
    lo = float(level) - window / 2
    g = (np.asarray(image, np.float32) - lo) * (255.0 / window)
    return np.clip(g + 0.5, 0, 255).astype(np.uint8)


def outline_mask(ids: np.ndarray) -> np.ndarray:
    """True on pixels whose 4-neighbour differs (object borders, both sides), False elsewhere."""
    m = np.zeros(ids.shape, bool)
    dv = ids[1:, :] != ids[:-1, :]
    dh = ids[:, 1:] != ids[:, :-1]
    m[1:, :] |= dv
    m[:-1, :] |= dv
    m[:, 1:] |= dh
    m[:, :-1] |= dh
    return m & (ids != 0)


def overlay(grey: np.ndarray, ids: np.ndarray | None, rgba_table: np.ndarray | None,
            alpha: float = 0.45, outline: bool = False) -> np.ndarray:
    """Blend a label overlay over a grey image → (rows, cols, 4) uint8 RGBA (opaque).

    ``rgba_table`` is (N, 4) float in [0, 1] per compact ID; a row with alpha 0 (hidden or
    anonymous object) leaves the grey untouched.  The overlay's alpha is ``alpha`` times the
    object's alpha; in ``outline`` mode only the border pixels are drawn, at full object colour
    times ``alpha`` doubled (a thin line must be visible).
    """
    out = np.empty(grey.shape + (4,), np.uint8)
    out[..., :3] = grey[..., None]
    out[..., 3] = 255
    if ids is None or rgba_table is None or alpha <= 0:
        return out
    table = np.asarray(rgba_table, np.float32).copy()
    table[0] = 0.0
    if grey.dtype == np.uint8 and len(table) <= BLEND_TABLE_IDS:
        return _overlay_by_table(out, grey, ids, table, alpha, outline)
    col = table[ids]  # (rows, cols, 4)
    a = col[..., 3] * float(alpha)
    if outline:
        a = np.where(outline_mask(ids), np.minimum(1.0, 2.0 * a), 0.0)
    a = a[..., None]
    rgb = grey[..., None].astype(np.float32) * (1 - a) + col[..., :3] * 255.0 * a
    out[..., :3] = np.clip(rgb + 0.5, 0, 255).astype(np.uint8)
    return out


#: up to this many IDs the overlay blends through a (ID, grey) → RGB table (3 MB at 4096): a
#: gather per pixel instead of float arithmetic on (rows, cols, 4) arrays — a 1620×1161 picture
#: (a level-0 plane of the 4 GB CT) took 96 ms, the table 2 ms + the gather
BLEND_TABLE_IDS = 4096


def _overlay_by_table(out, grey, ids, table, alpha: float, outline: bool) -> np.ndarray:
    """:func:`overlay`'s blend, the same float32 arithmetic done once per (ID, grey level)."""
    a = table[:, 3] * float(alpha)
    if outline:
        ids = np.where(outline_mask(ids), ids, 0)
        a = np.minimum(1.0, 2.0 * a)
        a[0] = 0.0
    levels = np.arange(256, dtype=np.float32)
    rgb = levels[None, :, None] * (1 - a)[:, None, None] + (table[:, None, :3] * 255.0) * a[:, None, None]
    blend = np.full((len(table), 256, 4), 255, np.uint8)             # opaque RGBA per (ID, grey)
    blend[..., :3] = np.clip(rgb + 0.5, 0, 255).astype(np.uint8)
    # one 4-byte gather per pixel: index (ID << 8) | grey into the packed table
    index = (ids.astype(np.uint32) << 8) | grey
    out.reshape(-1, 4).view(np.uint32)[:, 0] = np.take(blend.reshape(-1, 4).view(np.uint32).ravel(),
                                                      index.ravel())
    return out


def crosshair_thickness(picture_shape, screen_px) -> tuple[int, int]:
    """Texels (rows of the horizontal line, columns of the vertical one) that keep the crosshair
    visible when a (rows, cols) picture is drawn into ``screen_px`` (w, h) framebuffer pixels:
    a NEAREST-sampled picture shown smaller than its texels (a 512-row plane in a 240-pixel view)
    skips texel rows, and a one-texel line on a skipped row vanishes; ``ceil(texels per pixel)``
    texels in a row are always sampled once."""
    rows, cols = picture_shape
    w, h = screen_px

    def need(texels, px):
        return max(1, math.ceil(texels / px - 1e-9)) if px > 0 else 1

    return need(rows, h), need(cols, w)


def draw_crosshair(rgba: np.ndarray, view: str, cursor, volume_shape, thickness=(1, 1)) -> np.ndarray:
    """Draw the two lines through the cursor voxel in place (the other two planes' colours),
    ``thickness`` texels wide (rows of the horizontal line, columns of the vertical one; see
    :func:`crosshair_thickness`), centred on the cursor's row and column."""
    row, col = voxel_to_slice(view, cursor, volume_shape)
    a, b = IN_PLANE[view]
    # the vertical line (fixed col) is the plane of axis a, the horizontal (fixed row) of axis b
    view_of_axis = {v: k for k, v in FIXED_AXIS.items()}
    vcol, hcol = VIEW_COLOURS[view_of_axis[a]], VIEW_COLOURS[view_of_axis[b]]
    rows, cols = rgba.shape[:2]
    t_row, t_col = (max(1, int(t)) for t in thickness)
    if 0 <= col < cols:
        rgba[:, max(0, col - (t_col - 1) // 2):col + t_col // 2 + 1, :3] = vcol
    if 0 <= row < rows:
        rgba[max(0, row - (t_row - 1) // 2):row + t_row // 2 + 1, :, :3] = hcol
    return rgba


def compose(data: np.ndarray, ids: np.ndarray | None, rgba_table: np.ndarray | None, view: str,
            cursor, *, window: float, level: float, alpha: float = 0.45, outline: bool = False,
            crosshair: bool = True, thickness=(1, 1)) -> np.ndarray:
    """The full slice picture of ``view`` through ``cursor``: grey + overlay + crosshair (RGBA)."""
    index = int(cursor[fixed_axis(view)])
    grey = window_level(extract(data, view, index), window, level)
    sl_ids = extract(ids, view, index) if ids is not None else None
    img = overlay(grey, sl_ids, rgba_table, alpha, outline)
    if crosshair:
        draw_crosshair(img, view, cursor, data.shape[:3], thickness)
    return img


def pick(ids: np.ndarray, values: np.ndarray, view: str, index: int, row: int, col: int):
    """(voxel ijk, file label value or None for background) at image pixel (row, col)."""
    ijk = slice_to_voxel(view, row, col, index, ids.shape)
    c = int(ids[ijk])
    return ijk, (int(values[c]) if c else None)
