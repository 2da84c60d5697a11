"""The readers' warnings and errors count in English when the count is 1 ("1 voxel lies",
"share 1 voxel", "1 file looked at") — tagcast.wording.count, as the commands' own lines."""

from __future__ import annotations

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.io import load_labels

from tests.io.test_mask_folder import _mask, _save
from tests.io.test_seg_nrrd import AFFINE, _segment, _volume, _write_raw


def test_masks_sharing_one_voxel(tmp_path):
    folder = tmp_path / "masks"
    folder.mkdir()
    _save(folder / "liver.nii.gz", _mask(np.s_[0:4, 0:4, 0:1]))
    _save(folder / "tumour.nii.gz", _mask(np.s_[3:6, 3:6, 0:1]))
    with pytest.raises(TagcastError, match=r"'liver' and 'tumour' share 1 voxel;"):
        load_labels(folder)


def test_one_labelled_voxel_outside_the_volume(tmp_path):
    big = np.zeros((10, 7, 6), np.uint8)
    big[1, 1, 1] = 1            # file x 1 = volume x -1: outside
    big[4:6, 2:4, 2:4] = 1
    shifted = AFFINE.copy()
    shifted[:3, 3] -= AFFINE[:3, :3] @ [2, 0, 0]
    path = _write_raw(tmp_path / "big.seg.nrrd", big, _segment(0, "tumour", 1, 0, "1 5 1 3 1 3"),
                      affine=shifted)
    labels = load_labels(path, like=_volume())
    assert any(w.startswith("1 labelled voxel lies outside the volume") and "and is left out" in w
               for w in labels.metadata["warnings"]), labels.metadata["warnings"]


def test_a_folder_of_one_file_that_is_no_dicom(tmp_path):
    (tmp_path / "notes.txt").write_text("not an image")
    from tagcast.io import load_volume

    with pytest.raises(TagcastError, match=r"no DICOM images found in this folder \(1 file looked at\)"):
        load_volume(tmp_path)
