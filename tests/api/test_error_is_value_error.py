"""``TagcastError`` is a ``ValueError``: an API caller who guards bad input with
``except ValueError`` (what numpy and scikit-image raise for bad arrays, and what the backend's
``SegmentationError`` already was) missed every refusal the API made, since TagcastError was a
plain ``Exception``.  The CLI's one line and exit status 2 stay as they were."""

from __future__ import annotations

import numpy as np
from tagcast.cli.main import main

import tagcast
from tagcast.errors import TagcastError

IMG = np.zeros((12, 10, 8), np.float32)
IMG[6:] = 100
SEEDS = np.zeros(IMG.shape, np.int16)
SEEDS[2, 5, 4], SEEDS[9, 5, 4] = 1, 2
LAB = np.zeros(IMG.shape, np.uint8)
LAB[3:8, 3:8, 2:6] = 4

#: bad input, each refused by another layer: the API's own checks, the editing backend, the
#: grow backend (a SegmentationError re-raised as TagcastError)
REFUSED = {
    "shapes differ": lambda: tagcast.grow(IMG, SEEDS[:-1]),
    "unknown method": lambda: tagcast.grow(IMG, SEEDS, method="nope"),
    "margin of 0 mm": lambda: tagcast.margin(LAB, 4, 0),
    "absent value": lambda: tagcast.hollow(LAB, 7, 1.0),
    "constant image": lambda: tagcast.grow(np.full(IMG.shape, 7, np.int16), SEEDS),
}


def _caught_as_value_error(call):
    try:
        call()
    except ValueError as err:       # the caller's guard
        return err
    raise AssertionError("not refused")


def test_every_refusal_of_the_api_is_caught_by_except_value_error():
    for name, call in REFUSED.items():
        err = _caught_as_value_error(call)
        assert isinstance(err, TagcastError), (name, type(err))
        assert str(err) and "\n" not in str(err), name


def test_the_cli_still_prints_one_line_and_exits_2(tmp_path, capsys):
    import nibabel as nib

    nib.save(nib.Nifti1Image(IMG, np.eye(4)), tmp_path / "img.nii.gz")
    nib.save(nib.Nifti1Image(SEEDS[:-1], np.eye(4)), tmp_path / "seeds.nii.gz")
    out = tmp_path / "out.nii.gz"
    argv = ["grow", str(tmp_path / "img.nii.gz"), "--seeds", str(tmp_path / "seeds.nii.gz"),
            "-o", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("tagcast: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and not out.exists()
