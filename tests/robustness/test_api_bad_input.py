"""The bad-input sweep of the Python API's Grow and editing tools (ROBUST2, session 10).

Every call in :data:`REFUSED` is a hostile-but-ordinary user's wrong argument — wrong ndim,
mismatched shapes, float / out-of-range labels, NaN or inf where a number goes, empty arrays,
spacing of the wrong length or sign, unknown method or op names, a value absent from the labels,
a kernel wider than the volume, a loaded segmentation paired with a scan on another grid — and
must raise :class:`tagcast.TagcastError` with one line that says what is wrong (never a bare
ValueError / MemoryError, never a silent result).  :data:`ACCEPTED` are the odd-but-valid inputs
that must keep working, and the layout test checks that Fortran-order, strided, reversed,
read-only and big-endian arrays give the same result as a plain C array and are not changed.
"""

from __future__ import annotations

import numpy as np
import pytest

import tagcast
from tagcast.errors import TagcastError


def _image():
    img = np.zeros((24, 20, 16), np.float32)
    img[12:] = 100
    return img + np.random.default_rng(0).normal(size=img.shape).astype(np.float32)


IMG = _image()
SEEDS = np.zeros(IMG.shape, np.int16)
SEEDS[3, 10, 8], SEEDS[20, 10, 8], SEEDS[8, 3, 3] = 3, 9, 3
LAB = np.zeros(IMG.shape, np.uint8)
LAB[4:10, 4:12, 4:12] = 4
LAB[14:20, 4:12, 4:12] = 6
SLICES = np.zeros((12, 12, 12), np.uint8)
SLICES[0, 3:9, 3:9] = SLICES[10, 4:8, 4:8] = 2
OUTLINE = [(0, 0), (0, 8), (30, 8), (30, 0)]


def _with(a, index, value):
    a = a.copy()
    a[index] = value
    return a


g, m, h, s, lg, st = (tagcast.grow, tagcast.margin, tagcast.hollow, tagcast.smooth, tagcast.logical,
                      tagcast.object_stats)

#: name -> (call, regular expression the one-line message must match)
REFUSED = {
    # grow
    "grow 4D": (lambda: g(IMG[..., None], SEEDS[..., None]), "2D or 3D"),
    "grow 1D": (lambda: g(IMG[:, 0, 0], SEEDS[:, 10, 8]), "2D or 3D"),
    "grow shapes differ": (lambda: g(IMG, SEEDS[:-1]), r"seeds shape \(23, 20, 16\) differs"),
    "grow seeds transposed": (lambda: g(IMG, SEEDS.T), "differs from the image shape"),
    "grow float seeds": (lambda: g(IMG, SEEDS + 0.5), "integer label values"),
    "grow NaN image": (lambda: g(_with(IMG, (1, 1, 1), np.nan), SEEDS), "NaN or infinite"),
    "grow inf image": (lambda: g(_with(IMG, (1, 1, 1), -np.inf), SEEDS), "NaN or infinite"),
    "grow all-zero seeds": (lambda: g(IMG, np.zeros_like(SEEDS)), "seeds are empty"),
    "grow empty image": (lambda: g(np.zeros((0, 4, 4)), np.zeros((0, 4, 4), np.int16)), "empty"),
    "grow complex image": (lambda: g(IMG.astype(complex), SEEDS), "must be real"),
    "grow image a file name": (lambda: g("ct.nii.gz", SEEDS), "expected a Volume"),
    "grow seeds None": (lambda: g(IMG, None), "expected a LabelVolume"),
    "grow spacing of 2": (lambda: g(IMG, SEEDS, spacing=(1, 1)), "spacing must be 3 positive numbers"),
    "grow spacing 0": (lambda: g(IMG, SEEDS, spacing=(1, 0, 1)), "spacing must be 3 positive numbers"),
    "grow spacing negative": (lambda: g(IMG, SEEDS, spacing=(1, -1, 1)), "3 positive numbers"),
    "grow spacing NaN": (lambda: g(IMG, SEEDS, spacing=(1, np.nan, 1)), "3 positive numbers"),
    # was a bare ValueError from float("1,1,1") inside the backend
    "grow spacing a string": (lambda: g(IMG, SEEDS, spacing="1,1,1"), "spacing must be 3 positive numbers"),
    "grow method unknown": (lambda: g(IMG, SEEDS, method="nope"), "method 'nope': use one of"),
    "grow method 5": (lambda: g(IMG, SEEDS, method=5), "method 5: use one of"),
    "grow background absent": (lambda: g(IMG, SEEDS, background=7), "background value 7 is not among"),
    "grow background only": (lambda: g(IMG, (SEEDS == 9) * 9, background=9), "only the background"),
    # 9.5 and "9" were taken as 9: the background silently chosen for the user
    "grow background 9.5": (lambda: g(IMG, SEEDS, background=9.5), "background must be a seed value"),
    "grow background '9'": (lambda: g(IMG, SEEDS, background="9"), "background must be a seed value"),
    # a uint64 seed value of 2**64 - 1 grew nothing: its object vanished with a cast warning
    "grow uint64 seed above 2**63": (lambda: g(IMG, _with(SEEDS.astype(np.uint64), (3, 10, 8), 2 ** 64 - 1)),
                                     "seed value 18446744073709551615 is out of range"),
    # every voxel painted: nothing is left to grow, the "result" was the seeds
    "grow every voxel a seed": (lambda: g(IMG, np.where(IMG > 50, 3, 9).astype(np.int16)),
                                "every voxel is a seed"),
    "grow a single voxel": (lambda: g(np.zeros((1, 1, 1)), np.ones((1, 1, 1), np.int16)), "every voxel"),
    # fill between slices
    "fill 4D": (lambda: tagcast.fill_between_slices(SLICES[..., None]), "2D or 3D integer array"),
    "fill float labels": (lambda: tagcast.fill_between_slices(SLICES * 1.0), "integer label values"),
    "fill value absent": (lambda: tagcast.fill_between_slices(SLICES, [5]), "5 does not occur"),
    "fill value 0": (lambda: tagcast.fill_between_slices(SLICES, [0]), "background"),
    "fill value '2'": (lambda: tagcast.fill_between_slices(SLICES, "2"), "a label value"),
    "fill axis 3": (lambda: tagcast.fill_between_slices(SLICES, axis=3), "axis must be 0 … 2"),
    "fill axis 'z'": (lambda: tagcast.fill_between_slices(SLICES, axis="z"), "axis must be 0 … 2"),
    "fill empty": (lambda: tagcast.fill_between_slices(np.zeros((0, 3, 3), np.uint8)), "empty"),
    # smooth
    "smooth method unknown": (lambda: s(LAB, 4, method="nope"), "method 'nope': use one of"),
    "smooth mm NaN": (lambda: s(LAB, 4, mm=np.nan), "positive number of millimetres"),
    "smooth mm negative": (lambda: s(LAB, 4, mm=-3), "positive number of millimetres"),
    "smooth mm 0": (lambda: s(LAB, 4, mm=0), "positive number of millimetres"),
    # a kernel wider than the volume: MemoryError (the process was OOM-killed without a limit)
    "smooth median 1e9 mm": (lambda: s(LAB, 4, mm=1e9), "wider than the labels"),
    "smooth opening 1e6 mm": (lambda: s(LAB, 4, method="opening", mm=1e6), "wider than the labels"),
    "smooth gaussian 1e9 mm": (lambda: s(LAB, 4, method="gaussian", mm=1e9), "wider than the labels"),
    "smooth joint 1e9 mm": (lambda: s(LAB, method="joint", mm=1e9), "wider than the labels"),
    "smooth value absent": (lambda: s(LAB, 5), "value 5 does not occur"),
    "smooth value 4.0": (lambda: s(LAB, 4.0), "a label value"),
    "smooth spacing 0": (lambda: s(LAB, 4, spacing=(1, 1, 0)), "spacing must be 3 positive"),
    "smooth float labels": (lambda: s(LAB * 1.0, 4), "integer label values"),
    "smooth joint with a value": (lambda: s(LAB, 4, method="joint"), "leave value=None"),
    # margin
    "margin mm NaN": (lambda: m(LAB, 4, np.nan), "finite number of millimetres"),
    "margin mm inf": (lambda: m(LAB, 4, np.inf), "finite number of millimetres"),
    "margin value absent": (lambda: m(LAB, 5, 2.0), "value 5 does not occur"),
    "margin value 0": (lambda: m(LAB, 0, 2.0), "background"),
    "margin value None": (lambda: m(LAB, None, 2.0), "a label value"),
    "margin spacing negative": (lambda: m(LAB, 4, 2.0, spacing=(1, -1, 1)), "spacing must be 3"),
    "margin 4D": (lambda: m(LAB[..., None], 4, 2.0), "2D or 3D"),
    "margin under a voxel": (lambda: m(LAB, 4, 0.2), "under one voxel"),
    # hollow
    "hollow mm NaN": (lambda: h(LAB, 4, np.nan), "positive number of millimetres"),
    "hollow mm negative": (lambda: h(LAB, 4, -1.0), "positive number of millimetres"),
    "hollow value absent": (lambda: h(LAB, 5, 1.0), "value 5 does not occur"),
    "hollow float labels": (lambda: h(LAB.astype(np.float32), 4, 1.0), "integer label values"),
    "hollow thinner than a voxel": (lambda: h(LAB, 4, 0.01), "thinner than the voxels"),
    # logical
    "logical op unknown": (lambda: lg("xor", LAB, 4, 6), "op 'xor': use one of"),
    "logical op 1": (lambda: lg(1, LAB, 4, 6), "op 1: use one of"),
    "logical b absent": (lambda: lg("add", LAB, 4, 7), "b 7 does not occur"),
    "logical b missing": (lambda: lg("add", LAB, 4), "needs a modifier b"),
    "logical b mask shape": (lambda: lg("add", LAB, 4, np.zeros((3, 3, 3), bool)), "differs from the labels"),
    "logical b float mask": (lambda: lg("add", LAB, 4, np.zeros(LAB.shape)), "boolean mask"),
    "logical a is b": (lambda: lg("subtract", LAB, 4, 4), "two different objects"),
    # b was silently ignored
    "logical invert with b": (lambda: lg("invert", LAB, 4, 6), "invert takes no modifier b"),
    # object_stats
    "stats float labels": (lambda: st(LAB * 1.0), "integer label values"),
    "stats image shape": (lambda: st(LAB, IMG[:-1]), "differs from the labels shape"),
    "stats image transposed": (lambda: st(LAB, IMG.T), "differs from the labels shape"),
    "stats 4D": (lambda: st(LAB[..., None]), "2D or 3D"),
    "stats empty": (lambda: st(np.zeros((0, 3, 3), np.uint8)), "empty"),
    "stats spacing 0": (lambda: st(LAB, spacing=(1, 0, 1)), "spacing must be 3 positive"),
    "stats image a file name": (lambda: st(LAB, "ct.nii.gz"), "expected a Volume"),
    # the objects holding the voxel got a NaN (or inf) mean and a NaN SD, no word
    "stats NaN image": (lambda: st(LAB, _with(IMG, (5, 5, 5), np.nan)), "NaN or infinite"),
    "stats inf image": (lambda: st(LAB, _with(IMG, (5, 5, 5), np.inf)), "NaN or infinite"),
    # the imaginary part was dropped with a ComplexWarning: statistics of half the data
    "stats complex image": (lambda: st(LAB, IMG.astype(complex)), "must be real"),
    # "no" is truthy: the surface was computed
    "stats surface='no'": (lambda: st(LAB, surface="no"), "surface must be True or False"),
    # threshold and scissors
    "threshold low > high": (lambda: tagcast.threshold(IMG, 100, 0), "above high"),
    "threshold low NaN": (lambda: tagcast.threshold(IMG, np.nan, 10), "NaN"),
    "threshold labels shape": (lambda: tagcast.threshold(IMG, 0, 50, labels=LAB[:-1], value=4), "differs"),
    "threshold 4D": (lambda: tagcast.threshold(IMG[..., None], 0, 50), "2D or 3D"),
    "threshold complex image": (lambda: tagcast.threshold(IMG.astype(complex), 0, 50), "must be real"),
    "scissors one point": (lambda: tagcast.scissors(LAB, [(1, 1)], axis=0), "3 or more"),
    "scissors NaN point": (lambda: tagcast.scissors(LAB, [(0, 0), (np.nan, 5), (5, 5)], axis=0), "NaN"),
    "scissors operation unknown": (lambda: tagcast.scissors(LAB, OUTLINE, axis=0, operation="x"), "use one of"),
    "scissors index beyond": (lambda: tagcast.scissors(LAB, OUTLINE, axis=0, index=100), "index must be"),
    "scissors no view": (lambda: tagcast.scissors(LAB, OUTLINE), "give either axis="),
    "scissors fill without value": (lambda: tagcast.scissors(LAB, OUTLINE, axis=0, operation="fill_inside"),
                                    "needs value="),
}


@pytest.mark.parametrize("name", list(REFUSED))
def test_bad_input_is_a_one_line_tagcast_error(name):
    call, message = REFUSED[name]
    with pytest.raises(TagcastError, match=message) as info:
        call()
    assert "\n" not in str(info.value) and len(str(info.value)) < 400, str(info.value)


#: odd but valid: name -> (call, check of the result)
ACCEPTED = {
    "grow 2D": (lambda: g(IMG[:, :, 0], SEEDS[:, :, 8]), lambda r: r.shape == (24, 20) and set(np.unique(r)) == {3, 9}),
    "grow bool seeds": (lambda: g(IMG, SEEDS > 0), lambda r: set(np.unique(r)) == {1}),
    "grow negative seed values": (lambda: g(IMG, -SEEDS), lambda r: set(np.unique(r)) == {-9, -3}),
    # a 2×2×2 ramp and a two-voxel row asked for 16 GB and 259 GB (a histogram kernel of σ ~1e9)
    "grow a 2×2×2 ramp": (lambda: g(np.arange(8.0).reshape(2, 2, 2), np.eye(1, 8, dtype=np.int16).reshape(2, 2, 2)),
                          lambda r: r.shape == (2, 2, 2) and set(np.unique(r)) == {1}),
    "grow two voxels": (lambda: g(np.array([[[0.0, 1.0]]]), np.array([[[1, 0]]], np.int16)),
                        lambda r: r.tolist() == [[[1, 1]]]),
    "grow three voxels": (lambda: g(np.array([[[0.0, 1.0, 2.0]]]), np.array([[[1, 0, 0]]], np.int16)),
                          lambda r: r.tolist() == [[[1, 1, 1]]]),
    "grow background as np.int64": (lambda: g(IMG, SEEDS, background=np.int64(9)),
                                    lambda r: set(np.unique(r)) == {0, 3}),
    "grow uint64 seeds below 2**63": (lambda: g(IMG, _with(SEEDS.astype(np.uint64), (3, 10, 8), 2 ** 62)),
                                      lambda r: 2 ** 62 in np.unique(r)),
    "margin huge grows into all background": (lambda: m(LAB, 4, 1e12),
                                              lambda r: set(np.unique(r)) == {4, 6}),
    "margin -huge removes the object": (lambda: m(LAB, 4, -1e12), lambda r: set(np.unique(r)) == {0, 6}),
    "hollow huge keeps the whole object": (lambda: h(LAB, 4, 1e9), lambda r: np.array_equal(r, LAB)),
    "smooth as wide as the labels": (lambda: s(LAB, 4, method="gaussian", mm=24.0), lambda r: r.shape == LAB.shape),
    "stats of no object": (lambda: st(np.zeros_like(LAB)), lambda r: r == []),
    "stats negative values": (lambda: st(-LAB.astype(np.int16)), lambda r: [x.value for x in r] == [-6, -4]),
    "stats uint64 values above 2**63": (lambda: st(_with(LAB.astype(np.uint64), (0, 0, 0), 2 ** 64 - 1)),
                                        lambda r: [x.value for x in r] == [4, 6, 2 ** 64 - 1]),
    "fill of no object": (lambda: tagcast.fill_between_slices(np.zeros_like(SLICES)), lambda r: not r.any()),
}


@pytest.mark.parametrize("name", list(ACCEPTED))
def test_odd_but_valid_input_still_works(name):
    call, check = ACCEPTED[name]
    assert check(call())


def _layouts(a):
    """The same values as C order, Fortran order, strided, reversed-strides, read-only and
    big-endian arrays."""
    big = np.zeros(tuple(2 * n for n in a.shape), a.dtype)
    big[::2, ::2, ::2] = a
    frozen = a.copy()
    frozen.flags.writeable = False
    out = {"fortran": np.asfortranarray(a), "strided": big[::2, ::2, ::2], "reversed": a[::-1][::-1],
           "read-only": frozen}
    if a.dtype.itemsize > 1:
        out["big-endian"] = a.astype(a.dtype.newbyteorder(">"))
    return out


CALLS = {
    "grow": (lambda im, sd: g(im, sd), (IMG, SEEDS)),
    "grow geodesic": (lambda im, sd: g(im, sd, background=9, method="geodesic"), (IMG, SEEDS)),
    "fill_between_slices": (lambda lab: tagcast.fill_between_slices(lab), (SLICES,)),
    "smooth": (lambda lab: s(lab, 4, mm=3), (LAB,)),
    "smooth joint": (lambda lab: s(lab, method="joint", mm=1), (LAB,)),
    "margin": (lambda lab: m(lab, 4, 2), (LAB,)),
    "hollow": (lambda lab: h(lab, 4, 1), (LAB,)),
    "logical": (lambda lab: lg("add", lab, 4, 6), (LAB,)),
    "object_stats": (lambda lab, im: [repr(r) for r in st(lab, im)], (LAB, IMG)),
    "threshold": (lambda im: tagcast.threshold(im, 50, 200), (IMG,)),
    "scissors": (lambda lab: tagcast.scissors(lab, OUTLINE, axis=2), (LAB,)),
}
LAYOUT_CASES = [(c, i, k) for c, (_, args) in CALLS.items() for i in range(len(args))
                for k in _layouts(args[i])]


@pytest.mark.parametrize("call,arg,layout", LAYOUT_CASES)
def test_every_array_layout_gives_the_same_result_and_is_not_changed(call, arg, layout):
    fn, args = CALLS[call]
    expected = fn(*args)
    given = list(args)
    given[arg] = _layouts(args[arg])[layout]
    before = given[arg].copy()
    got = fn(*given)
    assert (np.array_equal(got, expected) if isinstance(got, np.ndarray) else got == expected)
    assert np.array_equal(given[arg], before)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A scan and label/seed files on its grid, another voxel size, another origin, and the
    same voxels stored flipped (x reversed with its affine: the same grid after reading)."""
    import nibabel as nib

    d = tmp_path_factory.mktemp("api_grids")
    flip = np.diag([-1.0, 1, 1, 1])
    flip[0, 3] = IMG.shape[0] - 1
    shift = np.eye(4)
    shift[0, 3] = 5
    grids = {"same": (np.eye(4), False), "2 mm voxels": (np.diag([2.0, 1, 1, 1]), False),
             "shifted": (shift, False), "stored flipped": (flip, True)}
    nib.save(nib.Nifti1Image(IMG.astype(np.int16), np.eye(4)), d / "ct.nii.gz")
    for name, (affine, reverse) in grids.items():
        for kind, data in (("labels", LAB), ("seeds", SEEDS)):
            data = data[::-1].copy() if reverse else data
            nib.save(nib.Nifti1Image(data, affine), d / f"{kind} {name}.nii.gz")
    return d


#: the API calls that pair a loaded scan with a loaded segmentation
PAIRED = {
    "grow": lambda vol, seeds: tagcast.grow(vol, seeds),
    "object_stats": lambda vol, lab: tagcast.object_stats(lab, vol),
    "threshold": lambda vol, lab: tagcast.threshold(vol, 0, 50, labels=lab, value=4),
    "render": lambda vol, lab: tagcast.render(vol, lab, size=(32, 32)),
}


@pytest.mark.parametrize("spacing", [(2, 2, 2), (1, 1)])
def test_stats_of_array_labels_refuse_a_spacing_other_than_the_volume_images(files, spacing):
    """Array labels lie on a Volume image's grid; spacing=(2, 2, 2) beside a 1 mm scan counted
    mL and mm² of other voxels, silently (the image's own spacing is still accepted)."""
    vol = tagcast.load_volume(files / "ct.nii.gz")
    with pytest.raises(TagcastError, match="differs from the Volume image's own spacing"):
        tagcast.object_stats(LAB, vol, spacing=spacing)
    assert repr(tagcast.object_stats(LAB, vol, spacing=(1, 1, 1))) == repr(tagcast.object_stats(LAB, vol))


@pytest.mark.parametrize("grid", ["2 mm voxels", "shifted"])
@pytest.mark.parametrize("call", list(PAIRED))
def test_a_loaded_segmentation_on_another_grid_than_the_scan_is_refused(files, grid, call):
    """Loaded without like=, a label file on another grid met the scan as two equal-shaped
    arrays: the statistics, the grow, the threshold and the picture came out of the wrong
    voxels, with no word."""
    vol = tagcast.load_volume(files / "ct.nii.gz")
    kind = "seeds" if call == "grow" else "labels"
    lab = tagcast.load_labels(files / f"{kind} {grid}.nii.gz")
    with pytest.raises(TagcastError, match="grid does not match .*load_labels") as info:
        PAIRED[call](vol, lab)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("call", list(PAIRED))
def test_a_loaded_segmentation_on_the_scans_grid_still_works(files, call):
    """The same grid stored another way (x flipped in the file and its affine) is the same grid
    after reading: accepted, and the result equals the one from the plain file."""
    vol = tagcast.load_volume(files / "ct.nii.gz")
    kind = "seeds" if call == "grow" else "labels"
    same = PAIRED[call](vol, tagcast.load_labels(files / f"{kind} same.nii.gz"))
    flipped = PAIRED[call](vol, tagcast.load_labels(files / f"{kind} stored flipped.nii.gz"))
    assert np.array_equal(same, flipped) if isinstance(same, np.ndarray) else repr(same) == repr(flipped)
