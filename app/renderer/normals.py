"""Per-voxel shading normals from the smoothed membership of each voxel's own object (numba).

For voxel v with label L the normal is the gradient of the indicator ``labels == L`` smoothed
by a Gaussian (σ = 1 voxel, 5³ support: derivative-of-Gaussian along one axis, Gaussian along the
other two), evaluated at v — the gradient of a smoothed membership, not raw ID differences (which
give blocky facets).  Only boundary voxels (some 26-neighbour has another label) get a normal.
It is stored in 2 bytes per voxel, an RG8 3D texture, by the octahedral encoding (Meyer et al.
2010; Cigolle et al. 2014, "A survey of efficient representations for independent unit
vectors"): the unit vector is projected onto the octahedron |x| + |y| + |z| = 1, the lower half
folded over the upper, and the two coordinates stored as ``round(p · 127 + 128)`` in 1..255 —
a first code 0 means "no normal" (a zero gradient, deep inside an object).  Of the 4 codes
around the projection the one that decodes closest is kept, so the error stays below 0.8°.
The former RGB8 (one byte per component) texture took 3 bytes a voxel — 4 on llvmpipe, which
pads RGB8 texels — for pictures that agree with these within one code step on 98.4-99.2 % of
an object's pixels (2-5 levels in specular highlights, tests/renderer/test_normals_2byte.py).

Why precompute: on a CPU rasteriser every instruction of a branch runs for the whole SIMD group
whenever one lane takes it, so a 48-fetch membership gradient at each object entry cost ~8× the
whole unshaded frame.  One texel fetch per sample instead keeps shading cheap.  The texture holds
the gradient of *the voxel's own* object; at a sample whose nearest voxel belongs to the
neighbouring object the gradient points the other way, which two-sided lighting absorbs.  It
depends only on the labels (not on focus), so it is rebuilt only when labels change — for a
region edit only that region (plus the two-voxel kernel margin).

The alternative is ``normals_from="membership_computed"``: the shader computes the same rule from
the IDs where a ray enters an object (shaders/shading.glsl, NORMALS_COMPUTED) — exact, no texture
and no start-up pass, but 2.3-4.8x the shaded frame's CPU on llvmpipe (docs/performance.md,
issue 19 item 3), so it is what one-picture renders of big volumes use, and the texture stays
for frames that repeat.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


_G = np.exp(-0.5 * np.arange(-2, 3, dtype=np.float64) ** 2)   # Gaussian, sigma = 1 voxel
_D = np.arange(-2, 3, dtype=np.float64) * _G                   # its derivative (up to sign/scale)


@njit(cache=True)
def _oct_decode(u, v):
    """The unit vector of codes (u, v) (as :func:`decode_normals`)."""
    px, py = (u - 128.0) / 127.0, (v - 128.0) / 127.0
    z = 1.0 - abs(px) - abs(py)
    x, y = px, py
    if z < 0:
        x = (1.0 - abs(py)) * (1.0 if px >= 0 else -1.0)
        y = (1.0 - abs(px)) * (1.0 if py >= 0 else -1.0)
    n = (x * x + y * y + z * z) ** 0.5
    return x / n, y / n, z / n


@njit(cache=True)
def _octahedral(x, y, z):
    """The two codes (1..255 each) of the direction (x, y, z) ≠ 0: its octahedral projection,
    the lower hemisphere folded over the upper (sign 0 counts as +), ``p · 127 + 128`` rounded
    down or up per coordinate — of the 4 choices the one whose decoded vector lies closest to
    (x, y, z) (Cigolle et al.'s "precise" variant: max error 0.8° instead of 1.1° measured)."""
    s = abs(x) + abs(y) + abs(z)
    # a component that is zero but for the rounding of the gradient's sums (their order follows
    # the array's memory order) is zero: its sign picks the side of the fold
    x = 0.0 if abs(x) < 1e-9 * s else x
    y = 0.0 if abs(y) < 1e-9 * s else y
    z = 0.0 if abs(z) < 1e-9 * s else z
    px, py = x / s, y / s
    if z < 0:
        fx = (1.0 - abs(py)) * (1.0 if px >= 0 else -1.0)
        fy = (1.0 - abs(px)) * (1.0 if py >= 0 else -1.0)
        px, py = fx, fy
    n = (x * x + y * y + z * z) ** 0.5
    cu, cv = px * 127.0 + 128.0, py * 127.0 + 128.0
    best, bu, bv = -2.0, 128.0, 128.0
    for du in range(2):
        u = min(max(np.floor(cu) + du, 1.0), 255.0)
        for dv in range(2):
            v = min(max(np.floor(cv) + dv, 1.0), 255.0)
            ax, ay, az = _oct_decode(u, v)
            d = (ax * x + ay * y + az * z) / n
            # a margin: near-ties go to the first candidate whatever the float rounding of the
            # gradient's sums (their order differs with the array's memory order)
            if d > best + 1e-9:
                best, bu, bv = d, u, v
    return np.uint8(bu), np.uint8(bv)


def decode_normals(enc: np.ndarray) -> np.ndarray:
    """(…, 3) float unit vectors of (…, 2) uint8 octahedral codes (zero where the first code
    is 0: no normal) — what the shader's ``decode_normal`` computes.

    >>> decode_normals(np.array([[128, 128], [255, 128], [0, 0]], np.uint8)).round(3).tolist()
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    """
    e = np.asarray(enc)
    p = (e.astype(np.float64) - 128.0) / 127.0
    x, y = p[..., 0], p[..., 1]
    z = 1.0 - np.abs(x) - np.abs(y)
    fold = z < 0
    fx = np.where(fold, (1.0 - np.abs(y)) * np.where(x >= 0, 1.0, -1.0), x)
    fy = np.where(fold, (1.0 - np.abs(x)) * np.where(y >= 0, 1.0, -1.0), y)
    n = np.stack([fx, fy, z], axis=-1)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    return np.where((e[..., 0] == 0)[..., None], 0.0, n)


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
                    # the gradient in the volume's own axes (view axis a is the volume's comp[a])
                    ox = gx if comp[0] == 0 else (gy if comp[1] == 0 else gz)
                    oy = gx if comp[0] == 1 else (gy if comp[1] == 1 else gz)
                    oz = gx if comp[0] == 2 else (gy if comp[1] == 2 else gz)
                    u, v = _octahedral(ox, oy, oz)
                    o[0] = u
                    o[1] = v
                else:
                    o[0] = 0
                    o[1] = 0


def membership_normals(ids: np.ndarray, region: tuple[slice, slice, slice] | None = None) -> np.ndarray:
    """(X, Y, Z, 2) uint8 encoded normals of ``ids`` (or of the block ``region`` of it).

    Encoding: octahedral, two codes per voxel (see the module doc, :func:`decode_normals`); a
    first code 0 means no gradient.  The gradient points towards increasing membership of the
    voxel's own object (inwards).

    >>> ids = np.zeros((4, 4, 4), np.uint8); ids[2:] = 1
    >>> decode_normals(membership_normals(ids)[1, 1, 1]).round(3).tolist()  # label 0 at x=1: -x
    [-1.0, 0.0, 0.0]
    """
    ids = np.asarray(ids)      # read on its own strides: a region never copies the volume
    if region is None:
        region = (slice(None),) * 3
    (x0, x1, _), (y0, y1, _), (z0, z1, _) = (s.indices(n) for s, n in zip(region, ids.shape))
    out = np.empty((max(x1 - x0, 0), max(y1 - y0, 0), max(z1 - z0, 0), 2), np.uint8)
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
    (d, h, w, 2) uint8 normals — what ``texture3d.write(block, viewport=(*origin, w, h, d))``
    wants — so the whole (X, Y, Z, 2) array never exists at once.  ``uniform`` (bool per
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
        out = np.empty((a1 - a0, n1, n2, 2), np.uint8)
        _gradient_own_label(view, a0, a1, 0, n1, 0, n2, _G, _D, out, uni, b, comp)
        origin = [0, 0, 0]
        origin[perm[0]] = a0
        release_pages(ids, view[max(0, a0 - 2):a1 + 2])   # the slab and the planes its kernel read
        # view axes → (x, y, z) → GL's (z, y, x): one slab's copy
        yield tuple(origin), np.ascontiguousarray(out.transpose(inv + (3,)).transpose(2, 1, 0, 3))
    release_pages(ids)   # once whole: what fault-around mapped beside the slabs


# ---- the same normals by a GL pass -----------------------------------------------------------
#: texels of the 2D target one GPU pass renders (several z layers stacked): 16 M = 64 MB RGBA8
GPU_PASS_TEXELS = 1 << 24


class GpuNormalPass:
    """Membership normals by a fragment pass (``shaders/normals.frag.glsl``) on a GL context.

    The CPU kernel's rule and encoding, computed from the renderer's ID texture: each pass draws
    a 2D RGBA8 target that stacks several z layers (row r = voxel row ``r % ny`` of layer
    ``z0 + r // ny``), reads it into a GL buffer and writes that buffer into the layers of the
    RG8 3D normals texture — the normals never pass through Python or numpy.  Codes agree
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
        """A new (X, Y, Z) RG8 ``Texture3D`` of encoded normals from ``ids_tex`` (usampler3D).

        ``uniform`` (bool per ``brick``³ brick) marks bricks whose footprint holds one ID; their
        voxels are written 0 without running the boundary test (as on the CPU).
        """
        import moderngl

        ctx = self.ctx
        nx, ny, nz = (int(v) for v in shape)
        out = ctx.texture3d((nx, ny, nz), 2, None, dtype="f1", alignment=1)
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
        pbo = ctx.buffer(reserve=nx * ny * layers * 2)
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
                fbo.read_into(pbo, viewport=(0, 0, nx, ny * k), components=2, alignment=1)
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
