"""How close the membership normals' pictures are to pictures with exact (float) normals.

Issue 19 item 3 asks the 2-byte (octahedral RG8) normals for "the same pictures within one code
step" as the former 3-byte (RGB8) ones.  This renders the scenes of
``tests/renderer/test_normals_2byte.py`` four times with the same shader, the normals uploaded
as float RGB32F texels: the exact unit gradient, the 3-byte encoding dequantised (as its shader
read it), the 2-byte codes decoded (as ``decode_normal`` does), and plain-rounded octahedral
codes (no 4-code search) — and a fifth time with the normals computed in the shader
(``normals_from="membership_computed"``: no texture, float32 from the IDs); then it compares the pictures pairwise — the share of the objects'
pixels within one 8-bit step, how many are further off and by how much — and prints the angular
error of each encoding against the exact normals over the scenes' boundary voxels.  A check row
compares the dequantised 3-byte picture with the test's reference PNG (rendered by the 3-byte
code): it must be identical, or the harness is not what the shader did.

    python3 -m benchmarks.normals_oracle            # from the repository root (imports tests/)

The shader's ``decode_normal`` is swapped for a float fetch only inside this process (the
renderer's shader loader is wrapped); nothing on disk changes.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

#: the float fetch that replaces decode_normal in shading.glsl for these renders
_FLOAT_DECODE = """vec3 decode_normal(ivec3 v) {
    vec3 e = texelFetch(u_normals, v, 0).rgb;   // float normals as uploaded (benchmarks/normals_oracle.py)
    if (dot(e, e) == 0.0) return vec3(0.0);
    return e;
}

"""
ENCODINGS = ("exact", "rgb8", "oct2", "oct2_plain")
#: the pictures compared: the stored encodings, and the shader's own computed normals
PICTURES = ENCODINGS + ("computed",)


def _float_gradient_kernel():
    from numba import njit, prange

    @njit(parallel=True, cache=False)
    def gradient(ids, g, d, out):
        """The float gradient of tagcast.renderer.normals' rule (boundary voxels only)."""
        nx, ny, nz = ids.shape
        for i in prange(nx):
            for j in range(ny):
                for k in range(nz):
                    lab = ids[i, j, k]
                    edge = False
                    for a in range(-1, 2):
                        for b in range(-1, 2):
                            for c in range(-1, 2):
                                if ids[min(max(i + a, 0), nx - 1), min(max(j + b, 0), ny - 1),
                                       min(max(k + c, 0), nz - 1)] != lab:
                                    edge = True
                    gx = gy = gz = 0.0
                    if edge:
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
                        if (gx * gx + gy * gy + gz * gz) ** 0.5 <= 1e-6:
                            gx = gy = gz = 0.0
                    out[i, j, k, 0] = gx
                    out[i, j, k, 1] = gy
                    out[i, j, k, 2] = gz
    return gradient


def _plain_octahedral(unit: np.ndarray, has: np.ndarray) -> np.ndarray:
    """Octahedral codes by plain rounding (the variant before the 4-code search)."""
    s = np.maximum(np.abs(unit).sum(-1, keepdims=True), 1e-300)
    p = unit[..., :2] / s
    sign = np.where(p >= 0, 1.0, -1.0)
    folded = (1.0 - np.abs(p[..., ::-1])) * sign
    p = np.where((unit[..., 2] < 0)[..., None], folded, p)
    code = np.clip(np.round(p * 127 + 128), 1, 255).astype(np.uint8)
    code[~has] = 0
    return code


class Encoder:
    """Float normals of ``ids`` in one of :data:`ENCODINGS`; keeps the angular errors."""

    def __init__(self):
        from tagcast.renderer import normals

        self.normals = normals
        self.gradient = _float_gradient_kernel()
        self.encoding = "exact"
        self.errors: dict[str, list[np.ndarray]] = {e: [] for e in ENCODINGS}
        self.kernel_mismatch = 0

    def __call__(self, ids: np.ndarray) -> np.ndarray:
        n = self.normals
        ids = np.ascontiguousarray(ids)
        g = np.zeros(ids.shape + (3,))
        self.gradient(ids, n._G, n._D, g)
        norm = np.linalg.norm(g, axis=-1, keepdims=True)
        has = norm[..., 0] > 0
        unit = np.where(has[..., None], g / np.maximum(norm, 1e-300), 0.0)
        codes = n.membership_normals(ids)
        # the product's codes come from the same rule: no gradient exactly where it has none
        self.kernel_mismatch += int(((codes[..., 0] == 0) != ~has).sum())
        if self.encoding == "exact":
            out = unit
        elif self.encoding == "rgb8":   # the 3-byte texels as its shader read them (no normalise)
            out = np.where(has[..., None], (np.clip(np.round(unit * 127 + 128), 1, 255) - 128) / 127, 0.0)
        elif self.encoding == "oct2":
            out = n.decode_normals(codes)
        else:
            out = n.decode_normals(_plain_octahedral(unit, has))
        got = out[has] / np.linalg.norm(out[has], axis=-1, keepdims=True)
        self.errors[self.encoding].append(np.degrees(np.arccos(np.clip((got * unit[has]).sum(-1), -1, 1))))
        return out.astype(np.float32)


def _install(encoder: Encoder) -> None:
    """Float normals textures and the float decode, in this process only."""
    import tagcast.renderer.renderer as renderer_mod
    import tagcast.renderer.textures as textures_mod
    from tagcast.renderer import shader_source as ss

    def loader(name: str) -> str:
        text = ss.load_shader(name)
        if name == "shading.glsl":
            a = text.index("vec3 decode_normal(ivec3 v) {")
            b = text.index("// NORMALS_STORED: the normal of object", a)
            text = text[:a] + _FLOAT_DECODE + text[b:]
        return text

    renderer_mod.shader_source = lambda name, defines=None: ss.shader_source(name, defines, loader=loader)

    def set_normals_from_labels(self, ids, *, uniform=None, brick=16, method="auto"):
        enc = encoder(np.asarray(ids))
        data = np.ascontiguousarray(enc.transpose(2, 1, 0, 3))
        self._replace("normals", self._nearest(self.ctx.texture3d(enc.shape[:3], 3, data, dtype="f4")))
        self.normals_built_on = "cpu"

    textures_mod.VolumeTextures.set_normals_from_labels = set_normals_from_labels


def compare(a: np.ndarray, b: np.ndarray) -> dict:
    """Of ``b``'s object pixels: % within one step of ``a``, count and max of the others."""
    lit = b[..., :3].max(-1) > 0
    d = np.abs(a.astype(int) - b.astype(int)).max(-1)[lit]
    return {"within_1_pct": round(100 * float((d <= 1).mean()), 2), "off_2_5": int(((d >= 2) & (d <= 5)).sum()),
            "off_6_8": int(((d >= 6) & (d <= 8)).sum()), "off_over_8": int((d > 8).sum()),
            "max": int(d.max()), "pixels": int(lit.sum())}


def main(argv=None) -> int:
    import moderngl
    from PIL import Image

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.renderer import test_normals_2byte as scenes

    class _Request:   # the test's fixture lookup: the shared TotalSegmentator examples
        def getfixturevalue(self, name):
            return Path(__file__).resolve().parents[2] / "shared" / "data" / "totalseg"

    encoder = Encoder()
    _install(encoder)
    ctx = moderngl.create_standalone_context(backend="egl")
    names = sorted(scenes.CASES)
    if not (_Request().getfixturevalue("totalseg_dir") / "example_seg.nii.gz").exists():
        names = [n for n in names if not n.startswith("organs")]
        print("(no shared TotalSegmentator data beside the checkout: the organs scene is left out)")
    pictures = {}
    cases = dict(scenes.CASES)
    for enc in PICTURES:
        encoder.encoding = enc
        for name in names:
            kind, settings = cases[name]
            if enc == "computed":
                settings = dataclasses.replace(settings, normals_from="membership_computed")
            scenes.CASES[name] = (kind, settings)
            pictures[enc, name] = scenes._render(ctx, name, _Request())
    scenes.CASES.update(cases)
    pairs = [("rgb8", "reference PNG"), ("rgb8", "exact"), ("oct2", "exact"), ("oct2_plain", "exact"),
             ("oct2", "rgb8"), ("computed", "exact"), ("computed", "rgb8")]
    print("| scene | pictures | % of object pixels within 1 step | off by 2-5 | 6-8 | > 8 | max |")
    print("|---|---|---:|---:|---:|---:|---:|")
    rows = []
    for name in names:
        ref = np.asarray(Image.open(scenes.REF / f"{name}.png").convert("RGBA"))
        for a, b in pairs:
            other = ref if b == "reference PNG" else pictures[b, name]
            r = compare(pictures[a, name], other)
            rows.append({"scene": name, "a": a, "b": b, **r})
            print(f"| {name} | {a} vs {b} | {r['within_1_pct']:.2f} | {r['off_2_5']} | {r['off_6_8']} | "
                  f"{r['off_over_8']} | {r['max']} |")
    print("\nangular error against the exact normals, all scenes' boundary voxels (degrees):")
    for enc in ENCODINGS[1:]:
        e = np.concatenate(encoder.errors[enc])
        print(f"  {enc:10s} mean {e.mean():.3f}  p99 {np.percentile(e, 99):.3f}  max {e.max():.3f}  ({e.size} voxels)")
    print(f"(float-gradient kernel vs the product's: {encoder.kernel_mismatch} voxels disagree on having a normal)")
    if "--json" in (argv or sys.argv[1:]):
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
