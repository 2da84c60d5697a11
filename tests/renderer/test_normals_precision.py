"""The 2-byte octahedral normal codes are the precise variant (Cigolle et al. 2014): of all codes
around a direction's projection, the kept one decodes closest — so no other 2-byte code with the
same decode could give pictures nearer the exact normals (issue 19 item 3)."""

from __future__ import annotations

import numpy as np

from tagcast.renderer.normals import _octahedral, decode_normals


def _directions(n=6000, seed=7):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    # and the awkward ones: axes, the fold (z = 0), zero components, near-poles
    special = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (1, 1, 0),
               (-1, 1, 0), (1, -1, 1e-12), (0.3, -0.2, -1e-9), (1e-7, 1e-7, 1), (1e-7, -1e-7, -1)]
    v = np.vstack([v, special])
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _angle(codes, v):
    d = decode_normals(codes)
    return np.degrees(np.arccos(np.clip((d * v).sum(-1), -1.0, 1.0)))


def test_each_code_decodes_closest_among_its_neighbourhood():
    v = _directions()
    codes = np.array([_octahedral(*x) for x in v], np.uint8)
    assert (codes[:, 0] >= 1).all()                     # 0 is kept for "no normal"
    err = _angle(codes, v)
    for du in range(-3, 4):
        for dv in range(-3, 4):
            other = np.clip(codes.astype(int) + (du, dv), 1, 255).astype(np.uint8)
            assert (_angle(other, v) >= err - 1e-9).all(), (du, dv)


def test_angular_error_is_that_of_the_precise_variant():
    v = _directions()
    err = _angle(np.array([_octahedral(*x) for x in v], np.uint8), v)
    # measured on 200 k random directions: mean 0.315°, max 0.632° (plain rounding: max 0.95°;
    # the former 3-byte RGB8: mean 0.17°, max 0.38°)
    assert err.max() < 0.65 and err.mean() < 0.33, (err.max(), err.mean())
