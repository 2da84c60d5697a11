"""NaN/Inf in float data is refused without a whole-volume mask: ``check_finite`` reads a
memory-mapped (flipped) volume slab by slab, its scratch stays within a few slabs, it stops at
the first slab holding a non-finite value and names that voxel."""

import tracemalloc

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.io.validation import check_finite
from tagcast.model import layout

SHAPE = (128, 128, 64)               # 1 M voxels: a whole-volume bool mask is 1 MiB
SLAB = 128 * 64 * 16                 # 16 planes across the slowest axis: 128 KiB of bool


def _mapped_flipped(tmp_path, values=None):
    """A float32 file mapped read-only and viewed LPS-flipped (negative strides on x and y)."""
    path = tmp_path / "vol.f32"
    data = np.zeros(SHAPE, np.float32) if values is None else values
    data.tofile(path)
    mapped = np.memmap(path, dtype=np.float32, mode="r", shape=SHAPE)
    return mapped[::-1, ::-1, :]


def _peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_finite_mapped_flipped_volume_passes_with_a_few_slabs_of_scratch(tmp_path, monkeypatch):
    monkeypatch.setattr(layout, "SLAB_VOXELS", SLAB)
    view = _mapped_flipped(tmp_path)
    assert not view.flags.c_contiguous and not view.flags.f_contiguous
    whole_mask = int(np.prod(SHAPE))              # np.isfinite(view) alone allocates this much
    peak = _peak_bytes(lambda: check_finite(view, tmp_path / "vol.f32"))
    assert peak <= 2 * SLAB, (peak, whole_mask)    # one slab's mask + numpy's buffers
    assert _peak_bytes(lambda: np.isfinite(view).all()) >= whole_mask   # the old way, measured


def test_a_nan_stops_the_check_at_its_slab_and_names_the_voxel(tmp_path, monkeypatch):
    monkeypatch.setattr(layout, "SLAB_VOXELS", SLAB)
    values = np.zeros(SHAPE, np.float32)
    values[1, 5, 7] = np.nan                        # stored index; flipped x, y in the view
    view = _mapped_flipped(tmp_path, values)
    read = []
    slabs = layout.slabs

    def counting(*args, **kwargs):
        for box in slabs(*args, **kwargs):
            read.append(box)
            yield box
    monkeypatch.setattr(layout, "slabs", counting)
    with pytest.raises(TagcastError, match=r"contains NaN \(first found at voxel \[126, 122, 7\]") as err:
        check_finite(view, tmp_path / "vol.f32")
    assert "vol.f32" in str(err.value) and "nan_to_num" in str(err.value)
    n_slabs = -(-SHAPE[0] // 16)
    assert len(read) == n_slabs               # the NaN sits in the view's last slab: all read
    read.clear()
    with pytest.raises(TagcastError, match=r"an infinite value \(first found at voxel \[0, 0, 0\]"):
        inf = values.copy()
        inf[-1, -1, 0] = np.inf                   # the view's first voxel
        check_finite(inf[::-1, ::-1, :], "x")
    assert len(read) == 1                     # stopped at the first slab


def test_the_command_line_says_where_the_nan_is(tmp_path, capsys):
    import nibabel as nib
    from tagcast.cli.main import main

    data = np.zeros((8, 6, 4), np.float32)
    data[2, 3, 1] = np.nan
    path = tmp_path / "nan.nii.gz"
    nib.save(nib.Nifti1Image(data, np.diag([-1.0, -1.0, 1.0, 1.0])), str(path))
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tagcast: error: ")
    assert "NaN (first found at voxel [2, 3, 1]" in err[0] and "nan.nii.gz" in err[0]
