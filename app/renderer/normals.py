"""Per-voxel shading normals from the smoothed membership of each voxel's own object (numba).

For voxel v with label L the normal is the gradient of the indicator ``labels == L`` smoothed
by a Gaussian (σ = 1 voxel, 5³ support: derivative-of-Gaussian along one axis, Gaussian along the
other two), evaluated at v — the gradient of a smoothed membership, not raw ID differences (which
give blocky facets).  Only boundary voxels (some 26-neighbour has another label) get a normal.
It is stored as a unit vector in an RGB8 3D texture (``n · 0.5 + 0.5``; a zero gradient, deep
inside an object, is stored as 0 and decoded as "no normal").

Why precompute: on a CPU rasteriser every instruction of a branch runs for the whole SIMD group
whenever one lane takes it, so a 48-fetch membership gradient at each object entry cost ~8× the
whole unshaded frame.  One texel fetch per sample instead keeps shading cheap.  The texture holds
the gradient of *the voxel's own* object; at a sample whose nearest voxel belongs to the
neighbouring object the gradient points the other way, which two-sided lighting absorbs.  It
depends only on the labels (not on focus), so it is rebuilt only when labels change — for a
region edit only that region (plus the two-voxel kernel margin).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


_G = np.exp(-0.5 * np.arange(-2, 3, dtype=np.float64) ** 2)   # Gaussian, sigma = 1 voxel
_D = np.arange(-2, 3, dtype=np.float64) * _G                   # its derivative (up to sign/scale)


@njit(cache=True, parallel=True)
def _gradient_own_label(ids, x0, x1, y0, y1, z0, z1, g, d, out, uniform, brick, comp):
    """Encoded normals of voxels [x0, x1) × [y0, y1) × [z0, z1) of ``ids`` (any strides) into
    ``out``; the gradient along array axis a is stored in component ``comp[a]`` (the caller's
    axis order when ``ids`` is a permuted view)."""
    nx, ny, nz = ids.shape
    for i in prange(x0, x1):
        for j in range(y0, y1):
            for k in range(z0, z1):
                lab = ids[i, j, k]
                o = out[i - x0, j - y0, k - z0]
                if uniform[i // brick, j // brick, k // brick]:
                    # the brick's footprint (one voxel wider) holds one ID: no boundary here
                    o[0] = 0
                    o[1] = 0
                    o[2] = 0
                    continue
                # only voxels on an object boundary (a 26-neighbour differs) get a normal; the
                # raymarcher only asks for normals there, and it saves most of the work
                edge = False
                for a in range(-1, 2):
                    ii = min(max(i + a, 0), nx - 1)
                    for b in range(-1, 2):
                        jj = min(max(j + b, 0), ny - 1)
                        for c in range(-1, 2):
                            kk = min(max(k + c, 0), nz - 1)
                            if ids[ii, jj, kk] != lab:
                                edge = True
                                break
                        if edge:
                            break
                    if edge:
                        break
                if not edge:
                    o[0] = 0
                    o[1] = 0
                    o[2] = 0
                    continue
                gx = 0.0
                gy = 0.0
                gz = 0.0
                for a in range(5):
                    ii = min(max(i + a - 2, 0), nx - 1)
                    for b in range(5):
                        jj = min(max(j + b - 2, 0), ny - 1)
                        for c in range(5):
                            kk = min(max(k + c - 2, 0), nz - 1)
                            if ids[ii, jj, kk] == lab:
                                gx += d[a] * g[b] * g[c]
                                gy += g[a] * d[b] * g[c]
                                gz += g[a] * g[b] * d[c]
                norm = (gx * gx + gy * gy + gz * gz) ** 0.5
                if norm > 1e-6:
                    o[comp[0]] = np.uint8(min(max(round(gx / norm * 127.0 + 128.0), 1.0), 255.0))
                    o[comp[1]] = np.uint8(min(max(round(gy / norm * 127.0 + 128.0), 1.0), 255.0))
                    o[comp[2]] = np.uint8(min(max(round(gz / norm * 127.0 + 128.0), 1.0), 255.0))
                else:
                    o[0] = 0
                    o[1] = 0
                    o[2] = 0


def membership_normals(ids: np.ndarray, region: tuple[slice, slice, slice] | None = None) -> np.ndarray:
    """(X, Y, Z, 3) uint8 encoded normals of ``ids`` (or of the block ``region`` of it).

    Encoding: component c stored as ``round(n_c · 127 + 128)``; (0, 0, 0) means no gradient.
    The gradient points towards increasing membership of the voxel's own object (inwards).

    >>> ids = np.zeros((4, 4, 4), np.uint8); ids[2:] = 1
    >>> membership_normals(ids)[1, 1, 1].tolist()  # label 0 at x=1: its membership grows to -x
    [1, 128, 128]
    """
    ids = np.asarray(ids)      # read on its own strides: a region never copies the volume
    if region is None:
        region = (slice(None),) * 3
    (x0, x1, _), (y0, y1, _), (z0, z1, _) = (s.indices(n) for s, n in zip(region, ids.shape))
    out = np.empty((max(x1 - x0, 0), max(y1 - y0, 0), max(z1 - z0, 0), 3), np.uint8)
    if out.size:
        _gradient_own_label(ids, x0, x1, y0, y1, z0, z1, _G, _D, out, _NO_UNIFORM, _NO_BRICK, _XYZ)
    return out


_NO_UNIFORM = np.zeros((1, 1, 1), np.uint8)
_NO_BRICK = 1 << 30
_XYZ = np.arange(3, dtype=np.int64)


def membership_normal_slabs(ids: np.ndarray, *, uniform: np.ndarray | None = None, brick: int = 16,
                            slab_voxels: int | None = None):
    """Yield ``(origin, block)``: the encoded normals of one slab of ``ids`` in GL byte order.

    The slabs are whole planes across the axis slowest in memory (z for a NIfTI file, x for a
    C-ordered array), so each reads a contiguous part of a memory-mapped file, whose pages are
    released after it; the kernel runs on the array's own strides (a flipped or permuted file
    map is never copied).  ``origin`` is the slab's (x, y, z) first voxel and ``block`` its
    (d, h, w, 3) uint8 normals — what ``texture3d.write(block, viewport=(*origin, w, h, d))``
    wants — so the whole (X, Y, Z, 3) array never exists at once.  ``uniform`` (bool per
    ``brick``³ brick, grid of ``ids``) marks bricks whose one-voxel-dilated footprint holds a
    single ID: they have no boundary voxel, their normals are 0 without running the kernel.
    Same values as :func:`membership_normals`.
    """
    from tagcast.model import layout
    from tagcast.model.volume import release_pages

    ids = np.asarray(ids)
    view, perm = layout.memory_order(ids)
    inv = tuple(int(v) for v in np.argsort(perm))
    uni = _NO_UNIFORM if uniform is None else np.ascontiguousarray(np.asarray(uniform, np.uint8).transpose(perm))
    b = _NO_BRICK if uniform is None else int(brick)
    comp = np.array(perm, np.int64)           # view axis k is the volume's axis perm[k]
    n0, n1, n2 = view.shape
    step = max(1, (layout.SLAB_VOXELS if slab_voxels is None else int(slab_voxels)) // max(1, n1 * n2))
    for a0 in range(0, n0, step):
        a1 = min(a0 + step, n0)
        out = np.empty((a1 - a0, n1, n2, 3), np.uint8)
        _gradient_own_label(view, a0, a1, 0, n1, 0, n2, _G, _D, out, uni, b, comp)
        origin = [0, 0, 0]
        origin[perm[0]] = a0
        release_pages(ids)
        # view axes → (x, y, z) → GL's (z, y, x): one slab's copy
        yield tuple(origin), np.ascontiguousarray(out.transpose(inv + (3,)).transpose(2, 1, 0, 3))


# ---- the same normals by a GL pass -----------------------------------------------------------
#: texels of the 2D target one GPU pass renders (several z layers stacked): 16 M = 64 MB RGBA8
GPU_PASS_TEXELS = 1 << 24


class GpuNormalPass:
    """Membership normals by a fragment pass (``shaders/normals.frag.glsl``) on a GL context.

    The CPU kernel's rule and encoding, computed from the renderer's ID texture: each pass draws
    a 2D RGBA8 target that stacks several z layers (row r = voxel row ``r % ny`` of layer
    ``z0 + r // ny``), reads it into a GL buffer and writes that buffer into the layers of the
    RGB8 3D normals texture — the normals never pass through Python or numpy.  Components agree
    with :func:`membership_normals` within one code step (float32 sums here, float64 there).
    The program is compiled once per object; :meth:`release` frees it.
    """

    def __init__(self, ctx):
        from tagcast.renderer.shader_source import shader_source

        self.ctx = ctx
        self.program = ctx.program(vertex_shader=shader_source("fullscreen.vert.glsl"),
                                   fragment_shader=shader_source("normals.frag.glsl"))
        self.vao = ctx.vertex_array(self.program, [])
        self.program["u_g"].value = tuple(float(v) for v in _G.astype(np.float32))
        self.program["u_d"].value = tuple(float(v) for v in _D.astype(np.float32))

    def build(self, ids_tex, shape, *, uniform: np.ndarray | None = None, brick: int = 16,
              pass_texels: int = GPU_PASS_TEXELS):
        """A new (X, Y, Z) RGB8 ``Texture3D`` of encoded normals from ``ids_tex`` (usampler3D).

        ``uniform`` (bool per ``brick``³ brick) marks bricks whose footprint holds one ID; their
        voxels are written 0 without running the boundary test (as on the CPU).
        """
        import moderngl

        ctx = self.ctx
        nx, ny, nz = (int(v) for v in shape)
        out = ctx.texture3d((nx, ny, nz), 3, None, dtype="f1", alignment=1)
        out.filter = (moderngl.NEAREST, moderngl.NEAREST)
        out.repeat_x = out.repeat_y = out.repeat_z = False
        max_rows = min(int(ctx.info["GL_MAX_TEXTURE_SIZE"]), int(ctx.info["GL_MAX_VIEWPORT_DIMS"][1]))
        layers = max(1, min(nz, pass_texels // max(1, nx * ny), max_rows // ny))
        uni_tex = None
        if uniform is not None:
            uni = np.ascontiguousarray(np.asarray(uniform, np.uint8).transpose(2, 1, 0))
            uni_tex = ctx.texture3d(tuple(int(v) for v in np.shape(uniform)), 1, uni, dtype="u1", alignment=1)
            uni_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.program["u_has_uniform"].value = uni_tex is not None
        self.program["u_brick"].value = int(brick)
        self.program["u_reach"].value = 1
        self.program["u_size"].value = (nx, ny, nz)
        self.program["u_ids"].value = 0
        self.program["u_uniform"].value = 1
        previous = ctx.fbo
        if previous is None or isinstance(previous.mglo, moderngl.InvalidObject):
            # nothing live is bound (a fresh context, or the caller's framebuffer was released):
            # bind and later restore what GL has bound now (0).  moderngl re-binds its last
            # used framebuffer after creating one, so a dead one there (ours after release, or
            # the caller's) gives GL_INVALID_OPERATION, which PyOpenGL 3.1.7 raised later
            previous = ctx.detect_framebuffer()
            previous.use()
        colour = ctx.texture((nx, ny * layers), 4, None, dtype="f1")
        fbo = ctx.framebuffer(color_attachments=[colour])
        pbo = ctx.buffer(reserve=nx * ny * layers * 3)
        try:
            # the renderer's own state rule (it disables these before every frame too)
            ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            fbo.use()
            ids_tex.use(location=0)
            if uni_tex is not None:
                uni_tex.use(location=1)
            for z0 in range(0, nz, layers):
                k = min(layers, nz - z0)
                fbo.viewport = (0, 0, nx, ny * k)
                self.program["u_z0"].value = z0
                self.vao.render(moderngl.TRIANGLES, vertices=3)
                fbo.read_into(pbo, viewport=(0, 0, nx, ny * k), components=3, alignment=1)
                out.write(pbo, viewport=(0, 0, z0, nx, ny, k), alignment=1)
        finally:
            if previous is not None and not isinstance(previous.mglo, moderngl.InvalidObject):
                previous.use()   # the caller's framebuffer back (not one released since)
            for obj in (pbo, fbo, colour, uni_tex):
                if obj is not None:
                    obj.release()
        return out

    def release(self) -> None:
        """Free the program and its vertex array."""
        self.vao.release()
        self.program.release()
