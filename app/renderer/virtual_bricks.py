"""The brick cache's GPU side: atlas textures of fixed slot count and the page table.

:class:`VirtualBricks` owns one atlas 3D texture per channel — intensity (R16, LINEAR), compact
IDs (R8UI/R16UI), membership normals (RG8) — of ``layout`` slots of (brick + 2)³ texels (a
1-texel apron per side, :data:`~tagcast.renderer.brick_cache.APRON`), sized from the byte budget,
and the page table (RGBA32I, one texel per level-0 brick).  Slot 0 stays all zero: the page
entries of bricks with nothing resident point there.  The CPU bookkeeping (which brick is in
which slot, least recently used out, the finest resident level per brick) is
:mod:`tagcast.renderer.brick_cache`; the shader side is ``shaders/virtual_bricks.glsl``.

Use: ``renderer.virtual = VirtualBricks(ctx, grid, budget, lo=.., hi=..)``, then
:meth:`put` bricks (each brick's intensity, IDs and normals of its level, with the apron: see
:func:`~tagcast.renderer.brick_cache.brick_block`) and :meth:`sync` once per frame before
drawing.  The caller releases it (:meth:`release`).
"""

from __future__ import annotations

import numpy as np

from tagcast.errors import TagcastError
from tagcast.renderer.brick_cache import (APRON, BrickCache, BrickGrid, PageTable, atlas_layout,
                                          slot_bytes)
from tagcast.renderer.context import gl_limits

PAGE_UNIT = 7   # texture unit of u_page (renderer._SAMPLERS)

_DTYPE_BYTES = {"nu2": 2, "u1": 1, "u2": 2, "f1": 1, "i4": 4, "u4": 4}


def _texels(block: np.ndarray) -> np.ndarray:
    """(X, Y, Z[, C]) → the C-contiguous (Z, Y, X[, C]) bytes GL wants for texture3d((X, Y, Z))."""
    axes = (2, 1, 0) + tuple(range(3, block.ndim))
    return np.ascontiguousarray(block.transpose(axes))


class VirtualBricks:
    """Atlases + page table for ``grid`` within ``budget_bytes`` of GPU memory (all of it: the
    page table counts too).  ``lo``/``hi``: the intensity range mapped to [0, 1] (the renderer's
    ``_range``); ``ids_dtype``: uint8 or uint16 compact IDs."""

    def __init__(self, ctx, grid: BrickGrid, budget_bytes: int, *, lo: float = 0.0, hi: float = 1.0,
                 ids_dtype=np.uint8, normals: bool = True):
        import moderngl

        from tagcast.renderer.textures import _intensity_texels

        self.ctx, self.grid = ctx, grid
        self.ids_dtype = np.dtype(ids_dtype)
        if self.ids_dtype not in (np.uint8, np.uint16):
            raise TagcastError(f"brick cache IDs must be uint8 or uint16, got {self.ids_dtype}")
        self.edge = grid.brick + 2 * APRON
        page_bytes = int(np.prod(grid.grid(0))) * (16 + 4)     # page table + skip codes
        per = slot_bytes(grid.brick, ids_bytes=self.ids_dtype.itemsize, normals=normals)
        n = (int(budget_bytes) - page_bytes) // per
        if n < 2:
            raise TagcastError(f"a GPU budget of {budget_bytes / 2**20:.0f} MB holds no brick of "
                               f"{grid.brick}³ voxels next to the page table; raise --gpu-budget")
        self.layout = atlas_layout(n, self.edge, gl_limits(ctx)["max_3d"])
        self.n_slots = int(np.prod(self.layout))
        self.cache = BrickCache(self.n_slots - 1)          # cache slot s is atlas slot s + 1
        self.page = PageTable(grid, self.layout)
        self._to_intensity = _intensity_texels(lo, hi if hi > lo else lo + 1.0)
        size = tuple(int(s) * self.edge for s in self.layout)

        def texture(components, dtype, linear=False):
            tex = ctx.texture3d(size, components, None, dtype=dtype, alignment=1)
            f = moderngl.LINEAR if linear else moderngl.NEAREST
            tex.filter = (f, f)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            return tex

        self.tex = {"intensity": texture(1, "nu2", linear=True),
                    "ids": texture(1, "u1" if self.ids_dtype == np.uint8 else "u2")}
        if normals:
            self.tex["normals"] = texture(2, "f1")
        page = ctx.texture3d(grid.grid(0), 4, None, dtype="i4", alignment=1)
        page.filter = (moderngl.NEAREST, moderngl.NEAREST)
        page.repeat_x = page.repeat_y = page.repeat_z = False
        self.tex["page"] = page
        self.uploaded_bytes = 0
        self._write_slot(0, np.zeros((self.edge,) * 3, np.float32), np.zeros((self.edge,) * 3, self.ids_dtype),
                         np.zeros((self.edge,) * 3 + (2,), np.uint8) if normals else None, convert=False)
        self._upload_page(((0, 0, 0), grid.grid(0)))

    # ---- shader ---------------------------------------------------------------------------
    def defines(self) -> tuple:
        return (("VIRTUAL_BRICKS", True), ("LOG2_BRICK", self.grid.log2_brick))

    def skip_defines(self, allowed: bool) -> tuple:
        """Space skipping on the level-0 brick grid when ``allowed`` (a tagged mode without
        context) and skip codes were set (:meth:`set_skip`); otherwise off — the renderer's own
        skip cells describe its coarse volume, not level 0.  (A repeated define: the last wins.)"""
        if allowed and "skip" in self.tex:
            return (("SKIP", True), ("SKIP_CELL", self.grid.brick))
        return (("SKIP", False),)

    @property
    def skip_grid(self) -> tuple:
        return tuple(int(v) for v in self.grid.grid(0))

    def set_skip(self, visible: np.ndarray) -> None:
        """Skip codes per level-0 brick from ``visible`` (False: nothing but background can be
        sampled in the brick's footprint): visible bricks keep every sub-cell and ask for the
        focus test, the others carry their distance to the nearest visible one."""
        import moderngl

        from tagcast.renderer.bricks import with_empty_distance

        vis = np.asarray(visible, bool)
        codes = np.where(vis, np.uint32(1 | 2 | (0xFF << 24)), np.uint32(0)).astype(np.uint32)
        codes = with_empty_distance(codes).astype(np.uint32)
        tex = self.tex.get("skip")
        if tex is None:
            tex = self.ctx.texture3d(vis.shape, 1, None, dtype="u4", alignment=1)
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            self.tex["skip"] = tex
        tex.write(_texels(codes), alignment=1)
        self.uploaded_bytes += codes.nbytes

    def use(self, units: dict) -> None:
        """Bind the atlases in place of the whole-volume textures, and the page table."""
        for name in ("intensity", "ids", "normals"):
            if name in self.tex:
                self.tex[name].use(location=units[name])
        self.tex["page"].use(location=PAGE_UNIT)
        if "skip" in self.tex:
            self.tex["skip"].use(location=units["bricks"])

    # ---- bricks -----------------------------------------------------------------------------
    def _write_slot(self, slot: int, intensity, ids, normals, *, convert: bool = True) -> None:
        o = self.page.slot_origin(slot)
        vp = (int(o[0]), int(o[1]), int(o[2]), self.edge, self.edge, self.edge)
        for name, block in (("intensity", intensity), ("ids", ids), ("normals", normals)):
            if block is None or name not in self.tex:
                continue
            if tuple(block.shape[:3]) != (self.edge,) * 3:
                raise TagcastError(f"a {name} brick must be {self.edge}³ (apron included), "
                                   f"got {block.shape}")
            if name == "intensity":
                data = (self._to_intensity(_texels(block)) if convert
                        else np.zeros(block.shape, np.uint16))
            elif name == "ids":
                data = _texels(np.asarray(block, self.ids_dtype))
            else:
                data = _texels(np.asarray(block, np.uint8))
            self.tex[name].write(data, viewport=vp, alignment=1)
            self.uploaded_bytes += data.nbytes

    def put(self, key, intensity: np.ndarray, ids: np.ndarray | None = None,
            normals: np.ndarray | None = None, *, pin: bool = False) -> int:
        """Store brick ``key`` = (level, i, j, k) — its (B + 2)³ intensity (raw values), compact IDs
        and (B + 2)³ × 2 encoded normals of its level — in a slot (the least recently used one if
        none is free); returns the atlas slot.  ``pin``: never evicted (the coarsest level)."""
        slot, evicted = self.cache.insert(tuple(key), pin=pin)
        if evicted is not None:
            self.page.set(evicted, None)
        self._write_slot(slot + 1, intensity, ids, normals)
        self.page.set(tuple(key), slot + 1)
        return slot + 1

    def _upload_page(self, box) -> None:
        lo, hi = box
        block = self.page.entries[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
        if block.size:
            self.tex["page"].write(_texels(block.astype(np.int32)),
                                   viewport=(*lo, *(b - a for a, b in zip(lo, hi))), alignment=1)
            self.uploaded_bytes += block.nbytes

    def sync(self) -> None:
        """Upload the page table entries changed since the last call (one box)."""
        for box in self.page.take_dirty():
            self._upload_page(box)

    # ---- memory -----------------------------------------------------------------------------
    def gpu_bytes(self) -> int:
        """Bytes the atlases and the page table hold on the GPU (from the textures themselves)."""
        total = 0
        for tex in self.tex.values():
            texels = int(np.prod([int(v) for v in tex.size], dtype=np.int64))
            total += texels * int(tex.components) * _DTYPE_BYTES[str(tex.dtype)]
        return total

    def release(self) -> None:
        for tex in self.tex.values():
            tex.release()
        self.tex.clear()
