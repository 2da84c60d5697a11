"""The 3D view's camera: standard views, orbit, pan, zoom, drag quality, centring on an object. (A
section of the panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import numpy as np
from tagcast.model.camera import OrbitCamera
from tagcast.model.state import ViewerState, label_value
from tagcast.viewer.actions.checks import finite

ORBIT_DEG_PER_PX = 0.4


MAX_ZOOM_STEPS = 1000.0  # wheel steps per call; 1.1**1000 is far past the zoom clamp anyway


def set_view(state: ViewerState, name: str) -> None:
    """A standard anatomical view (anterior, left, posterior, right, superior, inferior)."""
    state.camera.set_view(name)


def reset_view(state: ViewerState) -> None:
    """Frame the whole volume from the front."""
    if state.volume is not None:
        state.camera = OrbitCamera.framing(state.volume.affine, state.volume.data.shape)
    else:
        state.camera = OrbitCamera()


def orbit(state: ViewerState, dx_px: float, dy_px: float) -> None:
    """Mouse drag by (dx, dy) screen pixels turns the view (right drag = turn right)."""
    dx_px, dy_px = finite("orbit dx", dx_px), finite("orbit dy", dy_px)
    state.camera.orbit(-dx_px * ORBIT_DEG_PER_PX, dy_px * ORBIT_DEG_PER_PX)


def pan(state: ViewerState, dx_px: float, dy_px: float, view_height_px: float) -> None:
    """Drag the scene with the mouse (moves with the cursor)."""
    dx_px, dy_px = finite("pan dx", dx_px), finite("pan dy", dy_px)
    h = max(finite("view height", view_height_px), 1.0)
    state.camera.pan_by(-dx_px / h, dy_px / h)


def zoom(state: ViewerState, wheel_steps: float) -> None:
    """Mouse wheel: one step = 10 % closer (positive) or further (negative)."""
    steps = min(max(finite("zoom steps", wheel_steps), -MAX_ZOOM_STEPS), MAX_ZOOM_STEPS)
    state.camera.zoom_by(1.1 ** steps)


def begin_drag(state: ViewerState) -> None:
    """The user started dragging in the 3D view: render at reduced resolution."""
    state.interacting = True


def end_drag(state: ViewerState) -> None:
    """Drag over: the next frame refines to full resolution."""
    state.interacting = False


def object_anchor(state: ViewerState, value: int):
    """(centroid ijk as floats, the object's voxel nearest to it) — the centroid of a curved
    object can lie outside it, the anchor voxel never does.  None when the object is absent."""
    value = label_value(value)
    if state.labels is None or value not in state.labels.values[1:]:
        return None
    c = state.labels.compact_of(value)
    idx = np.nonzero(state.labels.ids == c)
    if not len(idx[0]):
        return None
    pts = np.stack(idx, axis=1)
    centroid = pts.mean(axis=0)
    nearest = pts[np.argmin(((pts - centroid) ** 2).sum(axis=1))]
    return centroid, nearest


def centre_on(state: ViewerState, value: int) -> None:
    """Centre the 3D view on an object's centroid and put the crosshair on the object."""
    anchor = object_anchor(state, value)
    if anchor is None:
        return
    centroid, nearest = anchor
    world = state.labels.affine @ np.append(centroid, 1.0)
    state.camera.target = world[:3]
    state.camera.pan = np.zeros(2)
    state.cursor = nearest.astype(int)
