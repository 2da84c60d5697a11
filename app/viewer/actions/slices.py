"""The slice views: crosshair, scrolling, window/level, the label overlay, picking in a slice and
in the 3D view. (A section of the panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model import slices
from tagcast.model.state import ViewerState
from tagcast.viewer.actions.camera import object_anchor
from tagcast.viewer.actions.checks import finite, floats
from tagcast.viewer.actions.selection import select
from tagcast.viewer.fine_levels import fine_levels


def set_cursor(state: ViewerState, ijk) -> None:
    """Move the crosshair to voxel ``ijk`` (clamped into the volume)."""
    if state.volume is None:
        return
    shape = np.array(state.volume.data.shape[:3])
    ijk = np.array(floats("cursor", ijk))
    if ijk.shape != (3,):
        raise TagcastError(f"cursor: expected three voxel indices (i, j, k), got {ijk.tolist()}")
    # clip as floats first: 2**70 or 1e300 must not overflow the integer conversion
    state.cursor = np.clip(ijk, 0, shape - 1).astype(int)


def scroll_slice(state: ViewerState, view: str, steps: int) -> None:
    """Mouse wheel over a slice view: move that view's plane by ``steps`` voxels (in a
    brick-cache scene, planes of the level the view draws, :mod:`tagcast.viewer.fine_levels`)."""
    axis = slices.fixed_axis(view)
    steps = finite("slice steps", steps)
    fine = fine_levels(state)
    if fine is not None:
        ijk = fine.cursor(state).astype(float)
        ijk[axis] += steps * fine.step(view)
        fine.set_cursor(state, ijk)
        return
    ijk = state.cursor.astype(float)
    ijk[axis] += steps
    set_cursor(state, ijk)


def plane_position(state: ViewerState, view: str) -> tuple[int, int]:
    """(plane number, planes) of ``view``, 1-based as the slice header and the Slices tab's
    slider show them — level-0 planes in a brick-cache scene."""
    fine = fine_levels(state)
    axis = slices.fixed_axis(view)
    if fine is not None:
        return int(fine.cursor(state)[axis]) + 1, int(fine.shape0[axis])
    return slices.plane_number(view, state.cursor), int(state.volume.data.shape[axis])


def set_plane(state: ViewerState, view: str, number: int) -> None:
    """Show plane ``number`` (1-based, as :func:`plane_position` counts) in ``view``."""
    axis = slices.fixed_axis(view)
    fine = fine_levels(state)
    if fine is not None:
        ijk = fine.cursor(state)
        ijk[axis] = int(finite("plane", number)) - 1
        fine.set_cursor(state, ijk)
        return
    ijk = state.cursor.copy()
    ijk[axis] = int(finite("plane", number)) - 1
    set_cursor(state, ijk)


def plane_header(state: ViewerState, view: str) -> str:
    """The slice view's header, e.g. ``"axial 42/192"``."""
    number, count = plane_position(state, view)
    return f"{view} {number}/{count}"


def set_window_level(state: ViewerState, window: float, level: float) -> None:
    # clamped to what any scanner's data can span: wider would only overflow the float32 slices
    state.window = min(max(finite("window", window), 1e-3), 1e12)
    state.level = min(max(finite("level", level), -1e12), 1e12)


def set_overlay(state: ViewerState, *, alpha: float | None = None, outline: bool | None = None,
                show: bool | None = None) -> None:
    if alpha is not None:
        state.overlay_alpha = float(np.clip(finite("overlay opacity", alpha), 0.0, 1.0))
    if outline is not None:
        state.overlay_outline = bool(outline)
    if show is not None:
        state.show_overlay = bool(show)


def slice_image(state: ViewerState, view: str, thickness=(1, 1)) -> np.ndarray | None:
    """The RGBA picture of one slice view for the current state (None without a volume);
    ``thickness``: the crosshair's width in texels (``slices.crosshair_thickness``)."""
    if state.volume is None:
        return None
    ids = state.labels.ids if (state.labels is not None and state.show_overlay) else None
    table = None if ids is None else overlay_table(state)
    return slices.compose(state.volume.data, ids, table, view, state.cursor, window=state.window,
                          level=state.level, alpha=state.overlay_alpha, outline=state.overlay_outline,
                          crosshair=state.show_crosshair, thickness=thickness)


def overlay_table(state: ViewerState) -> np.ndarray:
    """(N, 4) RGBA per compact ID of the slice overlay: the LUT's colours, hidden where the LUT
    has the object out of focus."""
    values = state.labels.values
    table = state.lut.rgba_array(values)
    table[~state.lut.focus_array(values)] = 0.0
    return table


def pick_slice(state: ViewerState, view: str, u: float, v: float, *, add: bool = False,
               defer: bool = False):
    """Click at normalised (u, v) in a slice image: moves the crosshair there and selects the
    object under it (background clears the selection).  Returns the file label value or None.

    ``defer`` (the viewer's click): in a brick-cache scene whose level-0 voxel there is not
    cached, the crosshair moves at once and the object is selected by :func:`finish_pick` once
    the reader thread has its chunks — the frame never reads the file (None is returned)."""
    if state.volume is None:
        return None
    fine = fine_levels(state)
    if fine is not None:
        return _pick_fine(state, fine, view, finite("pick u", u), finite("pick v", v), add, defer)
    shape = state.volume.data.shape[:3]
    rc = slices.uv_to_pixel(view, finite("pick u", u), finite("pick v", v), shape)
    if rc is None:
        return None
    index = int(state.cursor[slices.fixed_axis(view)])
    ijk = slices.slice_to_voxel(view, rc[0], rc[1], index, shape)
    set_cursor(state, ijk)
    value = None
    if state.labels is not None:
        c = int(state.labels.ids[ijk])
        value = int(state.labels.values[c]) if c else None
    select(state, value, add=add)
    return value


def fine_voxel(fine, view: str, u: float, v: float, index: int):
    """The level-0 voxel under normalised (u, v) of a brick-cache scene's slice picture (whose
    extent is the coarse level's, in level-0 voxels); None outside the picture."""
    if not (0.0 <= u < 1.0 and 0.0 <= v < 1.0):
        return None
    a, b = slices.IN_PLANE[view]
    width, height = (int(fine.coarse_shape[n]) * fine.factor for n in (a, b))
    ijk = [0, 0, 0]
    ijk[slices.fixed_axis(view)] = int(index)
    ijk[a] = width - 1 - int(u * width)
    ijk[b] = height - 1 - int(v * height)
    return tuple(int(np.clip(i, 0, n - 1)) for i, n in zip(ijk, fine.shape0))


def _pick_fine(state: ViewerState, fine, view: str, u: float, v: float, add: bool,
               defer: bool = False):
    """pick_slice at level 0: the crosshair moves to the level-0 voxel, the object is the
    label level 0 holds there (a value the coarse level lacks selects nothing, said in the
    status line) — with ``defer``, once its chunks are read (:func:`finish_pick`)."""
    index = int(fine.cursor(state)[slices.fixed_axis(view)])
    ijk = fine_voxel(fine, view, u, v, index)
    if ijk is None:
        return None
    fine.set_cursor(state, ijk)
    fine.pending_pick = None                       # a newer click replaces one still waiting
    if defer:
        got = fine.voxel_or_request(ijk, "pick")
        if got is None:
            fine.pending_pick = (ijk, add)
            return None
    else:
        got = fine.voxel(ijk)
    return _select_fine(state, got[1], add)


def finish_pick(state: ViewerState):
    """Select the object of a deferred click (:func:`pick_slice` with ``defer``) once its
    level-0 chunks have arrived — the frame calls it every frame; returns the file label value
    then selected (None otherwise, and while the read is out).  A read that failed ends the
    click with its reason in the status line."""
    fine = fine_levels(state)
    if fine is None or fine.pending_pick is None:
        return None
    ijk, add = fine.pending_pick
    failed = fine.read_failure(ijk)
    if failed:
        fine.pending_pick = None
        state.status = f"the object at the click is not known: {failed}"
        return None
    got = fine.cached_voxel(ijk)
    if got is None:
        if not fine.reading:                       # (the chunk left the cache before it was seen)
            fine.request_voxel(ijk, "pick")
        return None
    fine.pending_pick = None
    return _select_fine(state, got[1], add)


def _select_fine(state: ViewerState, value, add: bool):
    """Select the object of file label ``value`` read at level 0 (0/None: clear)."""
    value = value if value else None
    if value is not None and value not in state.object_values():
        state.status = f"label {value} at level 0 is not among the coarse level's objects"
        select(state, None, add=add)
        return value
    select(state, value, add=add)
    return value


def pick_3d(state: ViewerState, value, *, add: bool = False) -> None:
    """The renderer reported ``value`` under the mouse in the 3D view: select its row and move
    the crosshair onto that object, so the slice views show it (the 3D and slice views stay
    linked)."""
    select(state, None if value is None else int(value), add=add)
    if value is not None:
        anchor = object_anchor(state, value)
        if anchor is not None:
            state.cursor = anchor[1].astype(int)


def cursor_world(state: ViewerState) -> np.ndarray | None:
    """RAS millimetre position of the crosshair voxel (None without a volume)."""
    if state.volume is None:
        return None
    fine = fine_levels(state)
    if fine is not None:
        return fine.world(fine.cursor(state))
    return (np.asarray(state.volume.affine, float) @ np.append(state.cursor.astype(float), 1.0))[:3]


def project(state: ViewerState, world, width: float, height: float):
    """Screen position (x right, y down, in a ``width``×``height`` view) of a world point, or None
    behind the camera."""
    width, height = finite("view width", width), finite("view height", height)
    if width <= 0 or height <= 0:
        return None  # an empty view shows nothing
    cam = state.camera
    clip = cam.projection_matrix(width / height) @ cam.view_matrix() @ np.append(world, 1.0)
    if clip[3] <= 1e-9:
        return None
    ndc = clip[:3] / clip[3]
    return (ndc[0] + 1) / 2 * width, (1 - ndc[1]) / 2 * height
