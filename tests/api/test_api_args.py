"""The Python API refuses arguments of the wrong type with one-line TagcastErrors (issue 23's
sweep): never a bare AttributeError / TypeError / ValueError, never a silent misreading."""

import numpy as np
import pytest

import tagcast
from tagcast.errors import TagcastError


def _scene():
    ct = np.zeros((8, 8, 8), np.int16)
    seg = np.zeros(ct.shape, np.uint8)
    seg[2:4, 2:4, 2:4] = 1
    seg[5:7, 5:7, 5:7] = 2
    return ct, seg


CT, SEG = _scene()

CASES = {
    "load_labels like='x'": (lambda: tagcast.load_labels("seg.nii.gz", like="x"), "like= must be a Volume"),
    "focus=5": (lambda: tagcast.render(CT, SEG, focus=5), r"focus=5: expected a list .* focus=\[5\]"),
    "size=5": (lambda: tagcast.render(CT, SEG, size=5), r"size=5: expected \(width, height\)"),
    "size=('a','b')": (lambda: tagcast.render(CT, SEG, size=("a", "b")), "two whole numbers"),
    "object_modes=[...]": (lambda: tagcast.render(CT, SEG, object_modes=[1, "iso"]), "expected a dict"),
    "spacing=2.0": (lambda: tagcast.render(CT, SEG, spacing=2.0), "spacing=2.0: expected three voxel sizes"),
    "empty array": (lambda: tagcast.render(np.zeros((0, 4, 4))), r"empty \(shape \(0, 4, 4\)\)"),
    "azimuth='left'": (lambda: tagcast.render(CT, SEG, azimuth="left"), r"azimuth='left': expected a number"),
    "load_lut values='abc'": (lambda: tagcast.load_lut("totalseg", values="abc"), "values= must be label values"),
    "focus='12'": (lambda: tagcast.render(CT, SEG, focus="12"), r"focus='12'.* focus=\['12'\]"),
    "focus=[1.5]": (lambda: tagcast.render(CT, SEG, focus=[1.5]), "1.5 is neither a label value"),
    "load_volume(5)": (lambda: tagcast.load_volume(5), "expected a file name"),
    "zoom='big'": (lambda: tagcast.render(CT, SEG, zoom="big"), "zoom='big': expected a positive number"),
    "background='red'": (lambda: tagcast.render(CT, SEG, background="red"), r"\(r, g, b\)"),
    "load_lut values=[1.5]": (lambda: tagcast.load_lut("totalseg", values=[1.5]), "must be integers"),
    "object_modes={1.5: 'iso'}": (lambda: tagcast.render(CT, SEG, object_modes={1.5: "iso"}), "1.5 is neither"),
    "margin(labels='x')": (lambda: tagcast.margin("x", 1, 2.0), "expected a LabelVolume or an integer array"),
    "segment params={'nope': 1}": (lambda: tagcast.segment(CT, params={"nope": 1}), "no field 'nope'"),
    "segment('ct.nii.gz')": (lambda: tagcast.segment("ct.nii.gz"), "load it first with tagcast.load_volume"),
    "render labels='seg.nii.gz'": (lambda: tagcast.render(CT, "seg.nii.gz"), "tagcast.load_labels"),
    "render lut=5": (lambda: tagcast.render(CT, SEG, lut=5), "lut=5: expected a preset name"),
    "view size=5": (lambda: tagcast.view(CT, SEG, size=5), r"size=5: expected \(width, height\)"),
    "view spacing=2.0": (lambda: tagcast.view(CT, spacing=2.0), "spacing=2.0: expected three"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_wrong_types_are_one_line_tagcast_errors(name):
    call, message = CASES[name]
    with pytest.raises(TagcastError, match=message) as info:
        call()
    assert "\n" not in str(info.value)


def test_the_right_types_still_pass_the_checks():
    from tagcast.api_args import check_load_lut, check_render

    focus, size = check_render(CT, focus=np.array([1, 2]), object_modes={"liver": "iso"},
                               size=(64.0, 48), spacing=np.array([1.0, 1.0, 2.5]), azimuth=np.float32(30),
                               elevation=0, zoom=1, mode="snap", background=(0, 0, 0, 1), step=1.0)
    assert focus == [1, 2] and size == (64, 48)
    assert check_load_lut(np.array([1, 5])) == [1, 5] and check_load_lut(None) is None
