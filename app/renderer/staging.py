"""A :meth:`~tagcast.renderer.renderer.VolumeRenderer.set_volume` spread over several frames.

The one-shot upload of a big level is one long frame (measured: 2.2 s for 31 M voxels with
labels on llvmpipe — intensity 0.4 s, IDs 0.5 s, brick occupancy and skip cells 0.8 s, the
zero normals 0.5 s).  A :class:`StagedVolume` allocates the new textures at once, fills them
slab by slab within a per-frame time budget (:meth:`StagedVolume.step`) while the renderer keeps
drawing what it holds, and :meth:`StagedVolume.commit` then installs them through
``set_volume(..., staged=)`` — the same code path as a one-shot upload, so the renderer ends
up holding the same textures, occupancy and cells.  Until the commit both sets of textures are
on the GPU: :meth:`~tagcast.renderer.textures.VolumeTextures.gpu_bytes` counts both.
"""

from __future__ import annotations

import math

import numpy as np

from tagcast.errors import TagcastError


class StagedVolume:
    """The textures of ``volume`` (and ``labels``) being filled for ``renderer``; see the module
    doc.  Made by :meth:`~tagcast.renderer.renderer.VolumeRenderer.stage_volume`."""

    def __init__(self, renderer, volume, labels=None, *, occupancy=None, cells=None,
                 zero_normals: bool = False):
        from tagcast.io.gl_limits import check_gl_texture_size
        from tagcast.renderer.context import gl_limits
        from tagcast.renderer.skip_cells import skip_cell_size

        data = np.asarray(volume.data)
        if volume.is_2d or data.ndim != 3:
            raise TagcastError(f"the renderer needs a 3D scalar volume, got shape {data.shape}",
                               path=volume.path)
        check_gl_texture_size(data.shape, gl_limits(renderer.ctx)["max_3d"], path=volume.path)
        lo, hi = volume.value_range()
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise TagcastError("the volume holds NaN or infinite values; fix or mask them first",
                               path=volume.path)
        self.renderer, self.volume, self.labels = renderer, volume, labels
        tex = renderer.textures
        self._parts = [tex.stage("intensity", data, lo=lo, hi=hi if hi > lo else lo + 1.0)]
        self.occupancy = self.cells = None
        if labels is not None:
            ids = np.asarray(labels.ids)
            if ids.shape != data.shape:
                tex.discard()
                raise TagcastError(f"labels are {ids.shape} but the volume is {data.shape}; "
                                   "they must be on the same voxel grid", path=labels.path)
            self._parts.append(tex.stage("ids", ids))
            if zero_normals:
                self._parts.append(tex.stage("normals", None, shape=ids.shape))
            cell = renderer._skip_cell_request or skip_cell_size(ids.shape, renderer.brick_size)
            # built off the GL thread by the caller when it can; checked, else built in a step
            ok_occ = occupancy is not None and (occupancy.brick, occupancy.shape) == (renderer.brick_size, ids.shape)
            ok_cells = cells is not None and (cells.cell, cells.shape) == (cell, ids.shape)
            self.occupancy = occupancy if ok_occ else None
            self.cells = cells if ok_cells else None
            self._cell = cell
        self.committed = False

    @property
    def done(self) -> bool:
        """True when every texture is filled (and the labels' tables built): ready to commit."""
        return all(p.done for p in self._parts) and (self.labels is None or (
            self.occupancy is not None and self.cells is not None))

    @property
    def slabs_left(self) -> int:
        """Texture slabs still to write (the tables, when still to build, come after them)."""
        return sum(p.slabs_left for p in self._parts)

    def step(self, ms: float | None = None) -> bool:
        """Fill slabs for about ``ms`` milliseconds (at least one slab; None: everything);
        True when :attr:`done`."""
        from tagcast.renderer import textures

        deadline = None if ms is None else textures.clock() + float(ms) / 1000.0
        for part in self._parts:
            if not part.done:
                part.step(deadline)
                if deadline is not None and textures.clock() >= deadline:
                    return self.done
        if self.labels is not None and (self.occupancy is None or self.cells is None):
            self._build_tables()
        return self.done

    def _build_tables(self) -> None:
        from tagcast.renderer.occupancy_cache import brick_occupancy, occupancy_and_cells
        from tagcast.renderer.skip_cells import SkipCells

        ids = np.asarray(self.labels.ids)
        if self.occupancy is None and self.cells is None:   # both in one pass over the labels
            self.occupancy, self.cells = occupancy_and_cells(self.labels, ids, self.renderer.brick_size,
                                                             self._cell)
        if self.occupancy is None:
            self.occupancy = brick_occupancy(self.labels, ids, self.renderer.brick_size)
        if self.cells is None:
            self.cells = SkipCells(ids, self._cell, n_ids=self.labels.n_ids)

    def commit(self) -> None:
        """Install the filled textures: the renderer now holds what ``set_volume(volume,
        labels)`` gives (the old textures are released)."""
        if not self.done:
            raise TagcastError("the staged volume is not complete yet; call step() until it is")
        self.renderer.set_volume(self.volume, self.labels, staged=self)
        self.committed = True

    def discard(self) -> None:
        """Release the staged textures (the renderer keeps what it held)."""
        if not self.committed:
            self.renderer.textures.discard()
