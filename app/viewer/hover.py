"""What is under the mouse: the voxel index, the image value and the object (value and name) of
the voxel the mouse points at in a slice view or the 3D view, as napari's and Slicer's status
bars show it — one line at the top left of the 3D view (the foot of the slice strip while a
slice view is maximised), e.g. ``axial: voxel (21, 32, 13): 54 HU, label 18 right kidney``.

Cheap by construction: the readout is worked out only when the mouse, the plane, the camera or
the labels changed since the last frame, nothing is uploaded and nothing raymarched for it.

* A slice view maps the mouse to its voxel as a click does (the picture's rectangle and the
  crosshair's plane; :func:`tagcast.viewer.editor.mouse.slice_voxel`).
* The 3D view uses the editor's own 3D picking, :func:`tagcast.viewer.editor.mouse.
  pick_voxel_3d`: the first voxel of a visible object along the mouse's ray, stepped on the CPU
  at half a voxel (~2 × the volume's diagonal in samples: measured 0.10 ms CPU per call at
  256³ and 0.11 ms at 512³, 200 rays through a centred cube, loaded 2-core machine) — the
  voxel a 3D brush stroke would land on, computed only when the mouse or the view changed.  Where the ray meets no visible object the line says
  so; the renderer's GPU pick (one pixel read back) is left to clicks, as it stalls the GPU.
* In a brick-cache scene (the state holds a coarse level of a bigger OME-Zarr) the line reads
  the finest level, level 0 — the true HU and label of the voxel, what the crosshair readout
  and a click give (:meth:`tagcast.viewer.fine_levels.FineLevels.voxel`: one file chunk of
  each, cached) — at level-0 voxel indices.  A slice view maps the mouse to its level-0 voxel
  as a click does; the 3D view's pick hits a coarse voxel, which takes an object any of its
  level-0 voxels holds, so the line reads that voxel's level-0 block and names the voxel of
  the hit object nearest the block's centre (the centre itself when it is in), with that
  voxel's own value, saying so.  (It read the coarse level: a mean of 8^L voxels as the
  "HU", a coarse label, coarse indices; then the block's centre voxel, which at an object's
  surface is often outside it: "no object" over a visible object.)  The file is never read
  on the UI thread: where the voxel's chunks are not cached (the mouse crossed a chunk border)
  the line names the voxel (in the 3D view the coarse voxel hit) and says ``reading…``, the
  chunks are read on a thread (:meth:`~tagcast.viewer.fine_levels.FineLevels.request_voxel`,
  :meth:`~tagcast.viewer.fine_levels.FineLevels.request_block`, the newest request only) and
  the line is worked out again when they arrive — the value of the voxel it names, never another's.  A crossing read on the UI thread
  held the update 9–22 ms by the load (median wall, up to 57 ms), off it 0.4–0.6 ms, the
  reader taking 7–16 ms (real 1620×1161×1063 CT, 128³ chunks, loaded 2-core machine:
  ``python3 -m benchmarks.hover_bench``).
"""

from __future__ import annotations

import numpy as np

from tagcast.model.state import ViewerState


def voxel_text(st: ViewerState, ijk, value, label: int | None, units: str = "") -> str:
    """``voxel (21, 32, 13): 54 HU, label 18 right kidney`` for voxel index ``ijk`` (shown
    1-based, as the plane sliders and slice headers count), its image ``value`` and the file
    label value there (0: ``no object``; None: no labels)."""
    shown = "(" + ", ".join(str(int(i) + 1) for i in ijk) + ")"
    text = f"voxel {shown}: {float(value):g}{' ' + units if units else ''}"
    if label is None:
        return text
    if not label:
        return text + ", no object"
    entry = st.lut.entries.get(int(label))
    name = entry.name if entry is not None and entry.name else ""
    if name == f"label {int(label)}":    # an unnamed object's default name: not 'label 1 label 1'
        name = ""
    return text + f", label {int(label)}" + (f" {name}" if name else "")


class HoverReadout:
    """The line under the mouse, updated once a frame by :meth:`update` (``text``: what the
    frame draws, ``""`` when the mouse is over no view; ``where``: the view, or None)."""

    def __init__(self):
        self.text = ""
        self.where: str | None = None
        self.updates = 0              # readouts worked out (the tests count them)
        self.pending = False          # the line waits for a file read (brick-cache scenes)
        self._key = None
        self._units = (None, "")

    def update(self, frame, imgui) -> None:
        """Work out the line for this frame's mouse from the views' rectangles as last drawn."""
        st = frame.state
        io = imgui.get_io()
        x, y = io.mouse_pos.x, io.mouse_pos.y
        where = self._view_under(frame, imgui, x, y) if st.volume is not None else None
        key = (where, x, y, tuple(int(c) for c in st.cursor), st.labels_revision,
               st.volume_revision, id(st.lut), st.lut.revision, self._fine_cursor(st))
        if where == "3d":
            key += (st.camera.key(), st.settings.clip_min, st.settings.clip_max,
                    frame.view3d_rect)
        elif where is not None:
            key += (frame.slice_rects[where],)
        if key == self._key:
            return
        self._key, self.where = key, where
        self.updates += 1
        self.pending = False
        if where is None:
            self.text = ""
        elif where == "3d":
            self.text = self._readout_3d(frame, x, y)
        else:
            self.text = self._readout_slice(frame, where, x, y)

    @staticmethod
    def _fine_cursor(st: ViewerState):
        """A brick-cache scene's level-0 crosshair (a wheel notch moves it one level-0 plane,
        often inside the same coarse voxel ``st.cursor``) and its reads arrived (the line is
        worked out again when the chunks it waits for come), else None."""
        from tagcast.viewer.fine_levels import fine_levels

        fine = fine_levels(st) if st.volume is not None else None
        return None if fine is None else (tuple(int(c) for c in fine.cursor(st)), fine.arrived)

    @staticmethod
    def _view_under(frame, imgui, x: float, y: float) -> str | None:
        """``"3d"``, a slice view's name, or None: the view the mouse is over with no window
        (the panel, a popup) in front of it."""
        hovered = imgui.get_current_context().hovered_window
        if hovered is None:          # the 3D view is drawn behind every window
            return "3d" if frame.view3d_rect.contains(x, y) else None
        if hovered.root_window.name != "##slices":
            return None
        for view, rect in frame.slice_rects.items():
            fit = frame.slice_fits.get(view)
            if rect.contains(x, y) and (fit is None or fit.contains(x, y)):
                return view
        return None

    def _units_of(self, st: ViewerState) -> str:
        if self._units[0] != st.volume_revision:     # display_units reads the value range
            from tagcast.viewer.slice_tools import display_units

            self._units = (st.volume_revision, display_units(st.volume))
        return self._units[1]

    def _line(self, st: ViewerState, ijk, prefix: str) -> str:
        label = None
        if st.labels is not None:
            c = int(st.labels.ids[ijk])
            label = int(st.labels.values[c]) if c else 0
        return f"{prefix}: " + voxel_text(st, ijk, st.volume.data[ijk], label, self._units_of(st))

    def _fine_line(self, st: ViewerState, fine, ijk0, prefix: str) -> str:
        """The line for level-0 voxel ``ijk0`` of a brick-cache scene: from the cached chunks,
        else ``reading…`` while the reader thread reads them."""
        got = fine.cached_voxel(ijk0)
        if got is None:
            shown = "(" + ", ".join(str(int(i) + 1) for i in ijk0) + ")"
            failed = fine.read_failure(ijk0)
            if not failed:
                fine.request_voxel(ijk0)
                self.pending = True
            return f"{prefix}: voxel {shown}: " + (failed or "reading…")
        value, label = got
        label = None if st.labels is None else int(label or 0)
        return f"{prefix}: " + voxel_text(st, ijk0, value, label, self._units_of(st))

    def _readout_slice(self, frame, view: str, x: float, y: float) -> str:
        from tagcast.model import slices
        from tagcast.viewer.actions.slices import fine_voxel
        from tagcast.viewer.editor.mouse import slice_voxel
        from tagcast.viewer.fine_levels import fine_levels

        st = frame.state
        r = frame.slice_rects[view]
        u, v = (x - r.x) / r.w, (y - r.y) / r.h
        fine = fine_levels(st)
        if fine is not None:        # the level-0 voxel a click here would move the crosshair to
            ijk = fine_voxel(fine, view, u, v, int(fine.cursor(st)[slices.fixed_axis(view)]))
            return "" if ijk is None else self._fine_line(st, fine, ijk, view)
        ijk = slice_voxel(st, view, u, v)
        if ijk is None:
            return ""
        return self._line(st, tuple(int(i) for i in ijk), view)

    def _readout_3d(self, frame, x: float, y: float) -> str:
        from tagcast.viewer.editor.mouse import pick_voxel_3d

        st = frame.state
        v = frame.view3d_rect
        if st.labels is None:
            return "3D: no objects to point at (open labels, or make an object in the Edit tab)"
        ijk = pick_voxel_3d(st, x - v.x, y - v.y, v.w, v.h)
        if ijk is None:
            return "3D: no visible object under the mouse"
        from tagcast.viewer.fine_levels import fine_levels

        fine = fine_levels(st)
        if fine is None:
            return self._line(st, ijk, "3D")
        return self._fine_3d_line(st, fine, tuple(int(i) for i in ijk))

    def _fine_3d_line(self, st: ViewerState, fine, coarse) -> str:
        """The line for the coarse voxel ``coarse`` the 3D pick hit in a brick-cache scene: the
        level-0 voxel of its object nearest its centre (its block's labels read off the UI
        thread first), or its centre voxel where the block does not hold that object."""
        hit = int(st.labels.values[int(st.labels.ids[coarse])])
        where = f"the level-{fine.level} voxel the 3D view hit"
        lo = np.array([s.start for s in fine.block_region(coarse)])
        block = None if fine.label_readers is None else fine.cached_block_labels(coarse)
        if block is None and fine.label_readers is not None:
            shown = "(" + ", ".join(str(i + 1) for i in coarse) + ")"
            failed = fine.block_failure(coarse)
            if not failed:
                fine.request_block(coarse)
                self.pending = True
            return f"3D: level-{fine.level} voxel {shown}: " + (failed or "reading level 0…")
        # the centre as the crosshair counts it (fine.cursor): the voxel said before, when it is in
        voxel = None if block is None else nearest_voxel_of(block, hit, fine.factor // 2)
        if voxel is None:      # no level-0 labels, or a pyramid whose block lacks the coarse label
            centre = np.minimum(lo + fine.factor // 2, fine.shape0 - 1)
            return self._fine_line(st, fine, tuple(int(i) for i in centre), "3D") + \
                f" (the centre of {where})"
        ijk0 = tuple(int(i) for i in lo + voxel)
        return (self._fine_line(st, fine, ijk0, "3D")
                + f" (the object's voxel nearest the centre of {where})")

def nearest_voxel_of(block: np.ndarray, value: int, centre: int) -> np.ndarray | None:
    """The index in ``block`` of its voxel of label ``value`` nearest voxel (``centre``,)*3
    (the first in C order of those as near), or None when it holds none."""
    at = np.argwhere(block == value)
    if not len(at):
        return None
    return at[int(np.argmin(((at - centre) ** 2).sum(axis=1)))]
