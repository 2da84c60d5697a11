"""The grow seeds drawn in the 3D view, in their object's colour (background seeds white).

As in Slicer, where seeds are segments of their own and show in 3D, the user sees what they
painted while painting seeds and while the grow preview is on show; Accept (which clears the
seeds) and Discard hide them again (:attr:`~tagcast.viewer.editor.state.EditorState.seeds_in_3d`).

Each seed voxel is one square GL point at its centre, sized to the voxel's projection (at
least 4 pixels), with a darker rim, drawn *over* the raymarched picture without a depth test:
seeds lie inside the objects they grow, and the grown preview of the same colour would
otherwise hide them.  The points are drawn into the 3D
view's offscreen framebuffer after the raymarch (:meth:`SeedOverlay.draw`, every frame; drawing
the same opaque points twice gives the same pixels), and :meth:`SeedOverlay.changed` asks for a
new raymarch when
seeds may have gone (erased, undone, cleared) or their colours changed, so they do not linger;
a stroke that only adds seeds needs none (measured: 5 seed drags on the shared CT in a
1280×820 headless UI took 2.07 s CPU with a raymarch per drag frame, 0.87 s without the 3D
seeds at all).
"""

from __future__ import annotations

import numpy as np
from tagcast.model.state import ViewerState
from tagcast.viewer.editor.cuts import is_seed
from tagcast.viewer.editor.state import BACKGROUND_SEED, lut_row

_VERT = """
#version 330
uniform mat4 u_mvp;
uniform float u_pixels_per_mm;   // at eye distance 1 (perspective) or anywhere (orthographic)
uniform float u_voxel_mm;
in vec3 in_pos;
in vec3 in_rgb;
out vec3 v_rgb;
void main() {
    gl_Position = u_mvp * vec4(in_pos, 1.0);
    gl_PointSize = max(4.0, u_voxel_mm * u_pixels_per_mm / max(gl_Position.w, 1e-6));
    v_rgb = in_rgb;
}
"""
_FRAG = """
#version 330
in vec3 v_rgb;
out vec4 colour;
void main() {
    // a darker rim: seeds stay visible over the grown object of the same colour
    vec2 d = abs(gl_PointCoord - 0.5);
    colour = vec4(max(d.x, d.y) > 0.35 ? v_rgb * 0.4 : v_rgb, 1.0);
}
"""


def shown(state: ViewerState) -> bool:
    """Whether seeds are to be drawn in the 3D view now."""
    ed = state.editor
    return (ed is not None and ed.seeds is not None and ed.seeds_in_3d
            and state.volume is not None)


def overlay_key(state: ViewerState) -> tuple:
    """What the seeds' 3D points depend on (seeds, visibility, colours)."""
    if not shown(state):
        return (False,)
    ed = state.editor
    return (True, ed.seeds_revision, id(ed.seeds), id(state.lut), state.lut.revision)


def wipe_key(state: ViewerState) -> tuple:
    """What, when it changes, needs a fresh raymarch under the points: seeds hidden, gone
    (erased, undone, cleared, a new layer) or recoloured — not seeds added."""
    if not shown(state):
        return (False,)
    ed = state.editor
    return (True, ed.seeds_wiped, id(ed.seeds), id(state.lut), state.lut.revision)


def seed_voxels(seeds: np.ndarray, box=None) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) voxel indices and (N,) values of the seeds in ``box`` (None: everywhere); cut
    markers (:mod:`tagcast.viewer.editor.cuts`) are not seeds and not drawn."""
    if box is None:
        ijk = np.argwhere(is_seed(seeds))
    else:
        ijk = np.argwhere(is_seed(seeds[box])) + np.array([s.start for s in box])
    return ijk, seeds[tuple(ijk.T)]


def update_voxels(seeds, ijk, vals, boxes) -> tuple[np.ndarray, np.ndarray]:
    """The seed voxels after the layer changed inside ``boxes``: the points in each box are
    read again, the others kept — O(points + box), not a scan of the layer (np.argwhere over a
    512³ layer takes ~0.7 s: every frame of a drag)."""
    for box in boxes:
        lo = np.array([s.start for s in box])
        hi = np.array([s.stop for s in box])
        keep = ~np.all((ijk >= lo) & (ijk < hi), axis=1)
        new_ijk, new_vals = seed_voxels(seeds, box)
        ijk = np.concatenate([ijk[keep], new_ijk])
        vals = np.concatenate([vals[keep], new_vals])
    return ijk, vals


def seed_points(state: ViewerState, ijk: np.ndarray, vals: np.ndarray):
    """(N, 3) world positions (mm, RAS) and (N, 3) colours 0..1 of seed voxels ``ijk``."""
    affine = np.asarray(state.volume.affine, float)
    pos = ijk @ affine[:3, :3].T + affine[:3, 3]
    rgb = np.ones((len(vals), 3), np.float32)                 # background seeds white
    for v in np.unique(vals):
        if v != BACKGROUND_SEED:
            rgb[vals == v] = lut_row(state, int(v)).rgba[:3]
    return pos.astype(np.float32), rgb


class Seeds3D:
    """The GL program and the point buffer of one viewer frame's seed overlay."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG)
        self.vbo = None
        self.vao = None
        self.count = 0
        self.key = None          # overlay_key of the points in the buffer
        self.voxels = None       # (layer id, ijk, values) the buffer was made from

    def points(self, state: ViewerState) -> int:
        """Refresh the point buffer when the seeds changed; returns the number of points."""
        key = overlay_key(state)
        if key == self.key:
            return self.count
        self.key = key
        self.release_buffer()
        ed = state.editor
        if not key[0]:
            self.voxels = None
            return 0
        boxes, ed.seed_boxes[:] = list(ed.seed_boxes), []
        if self.voxels is None or self.voxels[0] != id(ed.seeds) or None in boxes:
            ijk, vals = seed_voxels(ed.seeds)
        else:
            ijk, vals = update_voxels(ed.seeds, self.voxels[1], self.voxels[2], boxes)
        self.voxels = (id(ed.seeds), ijk, vals)
        pos, rgb = seed_points(state, ijk, vals)
        self.count = len(pos)
        if self.count:
            data = np.hstack([pos, rgb]).astype("f4")
            self.vbo = self.ctx.buffer(data.tobytes())
            self.vao = self.ctx.vertex_array(self.prog, [(self.vbo, "3f 3f", "in_pos", "in_rgb")])
        return self.count

    def draw(self, fbo, state: ViewerState, size: tuple[int, int]) -> int:
        """Draw the seed points into ``fbo`` (the 3D view's picture, ``size`` = (w, h))."""
        import moderngl

        if not self.points(state) or self.vao is None:
            return 0
        w, h = size
        cam = state.camera
        proj = cam.projection_matrix(w / h)
        mvp = proj @ cam.view_matrix()
        self.prog["u_mvp"].write(mvp.T.astype("f4").tobytes())
        self.prog["u_pixels_per_mm"].value = float(abs(proj[1, 1]) * h / 2)
        self.prog["u_voxel_mm"].value = float(np.mean(state.volume.spacing[:3]))
        previous = self.ctx.fbo
        fbo.use()
        self.ctx.viewport = (0, 0, w, h)
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        self.ctx.enable(moderngl.PROGRAM_POINT_SIZE)
        self.vao.render(moderngl.POINTS, vertices=self.count)
        self.ctx.disable(moderngl.PROGRAM_POINT_SIZE)
        if previous is not None:
            previous.use()
        return self.count

    def release_buffer(self) -> None:
        for obj in (self.vao, self.vbo):
            if obj is not None:
                obj.release()
        self.vao = self.vbo = None
        self.count = 0

    def release(self) -> None:
        self.release_buffer()
        self.prog.release()


class SeedOverlay:
    """The seed points of one viewer frame (the frame owns one): whether the 3D view must be
    raymarched again under them, and drawing them after the raymarch.  The GL objects
    (:class:`Seeds3D`) are made on first use."""

    def __init__(self):
        self.points: Seeds3D | None = None
        self._drawn = None          # wipe_key of what the 3D view shows

    def changed(self, state: ViewerState) -> bool:
        """True when the 3D view must be raymarched again because the seed points changed (a
        removed seed must disappear from the picture, not only stop being drawn)."""
        key = wipe_key(state)
        if key == self._drawn:
            return False
        if key == (False,) and self._drawn is None:
            return False        # no seeds ever shown: nothing to wipe
        self._drawn = key
        return True

    def draw(self, ctx, fbo, state: ViewerState, size) -> int:
        """Every frame, after the raymarch: the seed points over the 3D view's picture ``fbo``
        (``size`` = (w, h)); 0 when none are shown."""
        if not shown(state) or fbo is None:
            return 0
        if self.points is None:
            self.points = Seeds3D(ctx)
        return self.points.draw(fbo, state, size)

    def release(self) -> None:
        if self.points is not None:
            self.points.release()
            self.points = None
