"""The 3×3×3 median selection network (segmentation/_median27.py) is exact.

Two checks: the comparator list selects the median on every 0-1 input of three sorted 3×3 grids
(the 0-1 principle makes that a proof for all inputs, the input set being closed under monotone
maps), and the compiled kernel (its code regenerated here from the list) equals
``scipy.ndimage.median_filter(size=3, mode="nearest")`` — the prefilter's border mode — on random
int16 and float32 volumes and 2D images of many shapes, borders and thin axes included.
"""

from __future__ import annotations

import inspect
import itertools

import numpy as np
import pytest
from scipy import ndimage as ndi

from tagcast.segmentation import _median27
from tagcast.segmentation.preprocess import lowpass


def _sorted_grid_inputs():
    grids = [g for g in itertools.product((0, 1), repeat=9)
             if all(g[i * 3 + j] <= g[i * 3 + j + 1] for i in range(3) for j in range(2))
             and all(g[i * 3 + j] <= g[(i + 1) * 3 + j] for i in range(2) for j in range(3))]
    return np.array([a + b + c for a in grids for b in grids for c in grids], np.uint8)


def test_network_selects_the_median_of_every_sorted_grid_01_input():
    x = _sorted_grid_inputs()
    assert x.shape == (8000, 27)  # 20 monotone 0-1 grids of 3×3, three of them
    wires = [np.zeros(len(x), np.uint8)] * 2 + [x[:, n] for n in range(27)] + \
        [np.ones(len(x), np.uint8)] * 3
    for i, j in _median27.COMPARATORS:
        wires[i], wires[j] = np.minimum(wires[i], wires[j]), np.maximum(wires[i], wires[j])
    np.testing.assert_array_equal(wires[15], (x.sum(axis=1) >= 14).astype(np.uint8))


def _network_code(comparators):
    """The kernel's statements regenerated from the comparator list (±inf wires folded away,
    outputs nobody reads dropped)."""
    cur = {w: ("L" if w < 2 else "H" if w >= 29 else f"v{w - 2}") for w in range(32)}
    ops, n = [], 0
    for i, j in comparators:
        a, b = cur[i], cur[j]
        if a == "L" or b == "H":
            continue
        if a == "H" or b == "L":
            cur[i], cur[j] = (b, a)
            continue
        cur[i], cur[j] = f"s{n}", f"t{n}"
        ops.append((f"s{n}", f"t{n}", a, b))
        n += 1
    live, lines = {cur[15]}, []
    for lo, hi, a, b in reversed(ops):
        step = []
        if lo in live:
            step.append(f"{lo} = {a} if {a} < {b} else {b}")
        if hi in live:
            step.append(f"{hi} = {b} if {a} < {b} else {a}")
        if step:
            live.update((a, b))
        lines = step + lines
    return lines + [f"out[a, b, c] = {cur[15]}"]


def test_kernel_code_is_the_network():
    src = [ln.strip() for ln in inspect.getsource(_median27._row_medians).splitlines()]
    code = [ln for ln in src if ln.startswith(("s", "t", "out["))]
    assert code == _network_code(_median27.COMPARATORS)
    assert sum(" < " in ln for ln in code) == 146  # 73 min + 73 max per voxel


SHAPES = [(1, 1, 1), (2, 3, 4), (3, 1, 5), (5, 33, 70), (17, 40, 3), (70, 9, 11), (4, 65, 2)]


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("dtype", [np.int16, np.float32])
def test_volume_median_equals_scipy(shape, dtype):
    rng = np.random.default_rng(sum(shape))
    if dtype == np.int16:  # few distinct values: many ties
        a = rng.integers(-40, 40, shape).astype(np.int16)
    else:
        a = rng.normal(0, 100, shape).astype(np.float32)
    ref = ndi.median_filter(a, size=3, mode="nearest").astype(np.float32)
    np.testing.assert_array_equal(lowpass(a, method="median", size=3), ref)


@pytest.mark.parametrize("shape", [(1, 1), (2, 7), (40, 3), (130, 97)])
@pytest.mark.parametrize("dtype", [np.int16, np.float32])
def test_image_median_equals_scipy(shape, dtype):
    rng = np.random.default_rng(sum(shape))
    a = (rng.integers(-1000, 1000, shape) if dtype == np.int16
         else rng.random(shape) * 1e6).astype(dtype)
    ref = ndi.median_filter(a, size=3, mode="nearest").astype(np.float32)
    np.testing.assert_array_equal(lowpass(a, method="median", size=3), ref)


def test_colour_image_median_is_per_channel():
    rng = np.random.default_rng(5)
    a = rng.integers(0, 255, (31, 29, 3)).astype(np.float32)
    out = lowpass(a, method="median", size=3, channel_axis=-1)
    for ch in range(3):
        np.testing.assert_array_equal(out[..., ch], ndi.median_filter(a[..., ch], size=3,
                                                                      mode="nearest"))
