"""The Screenshot window's "3D view only" picture: framed to its own size, with the marks the
3D view shows on screen (the slice crosshair and the 3D ruler).

On screen the crosshair and the ruler are ImGui lines over the raymarched texture; a picture at
another size (1920×1080 for a slide) is rendered offscreen, so :func:`draw_marks` draws the
same marks into it with Pillow.  :func:`framed_camera` fits the scene to the picture: when the
whole volume is on screen, the picture's camera keeps the view direction and zooms and pans so
the volume's projected box fills the frame (a thin slab no longer sits small in a wide frame);
when the user zoomed in past the volume's edges, their framing is kept.
"""

from __future__ import annotations

import copy

import numpy as np

#: share of the picture's limiting side the volume's projected box fills
FILL = 0.92


def project(camera, world, width: float, height: float):
    """Screen (x right, y down) of a world point in a ``width``×``height`` picture, or None
    behind the camera (as :func:`tagcast.viewer.actions.slices.project` for the view)."""
    clip = camera.projection_matrix(width / height) @ camera.view_matrix() @ np.append(world, 1.0)
    if clip[3] <= 1e-9:
        return None
    ndc = clip[:3] / clip[3]
    return (ndc[0] + 1) / 2 * width, (1 - ndc[1]) / 2 * height


def _volume_corners(volume) -> np.ndarray:
    """The 8 corners of the volume's voxel box (voxel edges) in world mm."""
    shape = np.asarray(volume.data.shape[:3], float)
    idx = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    ijk = idx * shape - 0.5
    affine = np.asarray(volume.affine, float)
    return ijk @ affine[:3, :3].T + affine[:3, 3]


def _box(camera, corners, w: float, h: float):
    pts = [project(camera, c, w, h) for c in corners]
    if any(p is None for p in pts):
        return None
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return min(xs), min(ys), max(xs), max(ys)


def framed_camera(camera, volume, size, shown_size):
    """A copy of ``camera`` that frames ``volume`` in a picture of ``size`` (w, h) pixels, when
    the 3D view on screen (``shown_size``) shows all of it; else an unchanged copy."""
    cam = copy.deepcopy(camera)
    w, h = float(size[0]), float(size[1])
    corners = _volume_corners(volume)
    sw, sh = (float(v) for v in shown_size)
    if sw >= 1 and sh >= 1:
        shown = _box(camera, corners, sw, sh)
        if shown is None or min(shown[0], shown[1]) < -1 or shown[2] > sw + 1 or shown[3] > sh + 1:
            return cam                       # zoomed in past the volume: the user's framing
    for _ in range(6):                       # zoom and pan converge in a few steps
        box = _box(cam, corners, w, h)
        if box is None:
            return copy.deepcopy(camera)
        x0, y0, x1, y1 = box
        bw, bh = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
        factor = FILL * min(w / bw, h / bh)
        # the box centre to the picture centre: pan in mm at the target's depth
        view_h_mm = 2 * cam.radius / max(cam.zoom, 1e-6) if cam.orthographic else \
            2 * cam.distance * np.tan(np.radians(cam.fov) / 2)
        mm_per_px = view_h_mm / h
        dx, dy = (x0 + x1) / 2 - w / 2, (y0 + y1) / 2 - h / 2
        cam.pan = np.asarray(cam.pan, float) + np.array([dx, -dy]) * mm_per_px
        cam.zoom = float(np.clip(cam.zoom * factor, 0.05, 50.0))
        if abs(factor - 1) < 0.01 and abs(dx) < 0.5 and abs(dy) < 0.5:
            break
    return cam


def draw_marks(rgb: np.ndarray, camera, *, crosshair=None, ruler=(), ruler_mm=None,
               line_px: int = 2) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 with the 3D view's marks drawn in: ``crosshair`` = (centre,
    length, {axis: (r, g, b)}) — three short lines through the cursor along R, A and S in the
    colours of the planes they cross — and the 3D ruler's ends, line and length (as on screen)."""
    from PIL import Image, ImageDraw

    from tagcast.viewer.slice_tools import MARK_COLOUR

    h, w = rgb.shape[:2]
    img = Image.fromarray(np.ascontiguousarray(rgb))
    pen = ImageDraw.Draw(img)
    if crosshair is not None:
        centre, length, colours = crosshair
        for axis, colour in colours.items():
            d = np.zeros(3)
            d[axis] = length
            a, b = project(camera, centre - d, w, h), project(camera, centre + d, w, h)
            if a is not None and b is not None:
                pen.line([a, b], fill=tuple(colour), width=line_px)
    # MARK_COLOUR is ImGui's ABGR
    mark = (MARK_COLOUR & 0xFF, (MARK_COLOUR >> 8) & 0xFF, (MARK_COLOUR >> 16) & 0xFF)
    ends = [p for p in (project(camera, q, w, h) for q in ruler) if p is not None]
    r = 2 * line_px
    for x, y in ends:
        pen.ellipse([x - r, y - r, x + r, y + r], fill=mark)
    if len(ends) == 2:
        pen.line(ends, fill=mark, width=line_px)
        if ruler_mm is not None:
            pen.text((ends[1][0] + 3 * line_px, ends[1][1] - 7 * line_px), f"{ruler_mm:.1f} mm",
                     fill=mark)
    return np.asarray(img)
