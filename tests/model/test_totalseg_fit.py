"""``--lut totalseg`` picks TotalSegmentator's CT ("total") or MR ("total_mr") name table by what
fits the labels, and warns when neither fits (issue 23: the MR labels were named with the CT
table — paraspinal muscles "vertebrae_C5", the spinal cord "urinary_bladder" — silently)."""

from __future__ import annotations

import json

import nibabel as nib
import numpy as np
import pytest

from tagcast.cli.main import main
from tagcast.io import load_labels
from tagcast.model.labels import labels_from_array
from tagcast.model.lut_files import load_lut_arg
from tagcast.model.lut_presets import totalseg_lut, totalseg_names


def test_the_mr_table_is_totalsegmentators_total_mr_class_map():
    mr = totalseg_names("total_mr")
    assert sorted(mr) == list(range(1, 51))
    assert (mr[10], mr[19], mr[20], mr[21], mr[23], mr[46], mr[50]) == (
        "lung_left", "vertebrae", "intervertebral_discs", "spinal_cord", "aorta",
        "autochthon_left", "brain")
    lut = totalseg_lut([0, 21, 23, 46], task="total_mr")
    assert [lut.entry(v).name for v in (21, 23, 46)] == ["spinal_cord", "aorta", "autochthon_left"]
    r, g, b, _ = lut.entry(23).rgba                  # the aorta keeps the arteries' red
    assert r > 0.8 and g < 0.3 and b < 0.3


def _stripped(path, tmp_path, name):
    """The label file without its header's label table (as after a conversion)."""
    img = nib.load(str(path))
    out = tmp_path / name
    nib.save(nib.Nifti1Image(np.asarray(img.dataobj), img.affine), str(out))
    return out


@pytest.mark.parametrize("strip", [False, True], ids=["names-in-header", "bare-values"])
def test_mr_labels_get_the_mr_names_and_ct_labels_the_ct_names(totalseg_dir, tmp_path, strip):
    mr_path, ct_path = totalseg_dir / "example_seg_mr.nii.gz", totalseg_dir / "example_seg.nii.gz"
    if strip:
        mr_path = _stripped(mr_path, tmp_path, "mr_seg.nii.gz")
        ct_path = _stripped(ct_path, tmp_path, "ct_seg.nii.gz")
    mr = load_lut_arg("totalseg", load_labels(mr_path))
    assert (mr.entry(21).name, mr.entry(23).name, mr.entry(46).name) == (
        "spinal_cord", "aorta", "autochthon_left")
    assert mr.warnings == []
    ct = load_lut_arg("totalseg", load_labels(ct_path))
    assert (ct.entry(5).name, ct.entry(79).name, ct.entry(86).name) == (
        "liver", "spinal_cord", "autochthon_left")
    assert ct.warnings == []


def test_ct_labels_that_fit_the_mr_value_range_still_get_the_ct_names(totalseg_dir):
    ct = load_labels(totalseg_dir / "example_seg.nii.gz")
    data = ct.original()
    data[data > 30] = 0                       # only CT values 1..30 left (all ≤ 50)
    labels = labels_from_array(data, affine=ct.affine, spacing=ct.spacing)
    lut = load_lut_arg("totalseg", labels)
    assert lut.entry(14).name == "lung_lower_lobe_right" and lut.warnings == []


def _upside_down(totalseg_dir, tmp_path) -> str:
    """The MR labels with head and feet swapped and no names: the liver below the kidneys."""
    img = nib.load(str(totalseg_dir / "example_seg_mr.nii.gz"))
    target = str(tmp_path / "upside_down_seg.nii.gz")
    nib.save(nib.Nifti1Image(np.asarray(img.dataobj)[:, :, ::-1], img.affine), target)
    return target


def test_labels_that_fit_neither_table_give_a_warning(totalseg_dir, tmp_path):
    lut = load_lut_arg("totalseg", load_labels(_upside_down(totalseg_dir, tmp_path)))
    assert lut.warnings and "do not fit TotalSegmentator" in lut.warnings[0]


def test_the_header_names_decide_when_the_file_carries_them(tmp_path):
    """A file whose TotalSegmentator label table says MR is named from the MR table even when
    its values would fit the CT table (here: two blobs 21 and 23)."""
    lab = np.zeros((20, 20, 20), np.uint8)
    lab[2:6, 2:6, 2:6], lab[10:14, 10:14, 10:14] = 21, 23
    img = nib.Nifti1Image(lab, np.eye(4))
    xml = ('<?xml version="1.0" encoding="UTF-8"?><CaretExtension><VolumeInformation Index="0">'
           '<LabelTable><Label Key="21" Red="0" Green="0" Blue="1" Alpha="1"><![CDATA[spinal_cord]]>'
           '</Label><Label Key="23" Red="1" Green="0" Blue="0" Alpha="1"><![CDATA[aorta]]></Label>'
           '</LabelTable></VolumeInformation></CaretExtension>')
    img.header.extensions.append(nib.nifti1.Nifti1Extension(0, xml.encode()))
    nib.save(img, str(tmp_path / "seg.nii.gz"))
    lut = load_lut_arg("totalseg", load_labels(tmp_path / "seg.nii.gz"))
    assert lut.entry(21).name == "spinal_cord" and lut.entry(23).name == "aorta"


def test_info_names_the_mr_labels_from_the_mr_table(totalseg_dir, capsys):
    assert main(["info", str(totalseg_dir / "example_seg_mr.nii.gz"), "--lut", "totalseg",
                 "--json"]) == 0
    out = capsys.readouterr()
    names = json.loads(out.out)["label_names"]
    assert (names["21"], names["23"], names["46"]) == ("spinal_cord", "aorta", "autochthon_left")
    assert "warning" not in out.err


def test_info_warns_when_the_names_do_not_fit(totalseg_dir, tmp_path, capsys):
    path = _upside_down(totalseg_dir, tmp_path)
    assert main(["info", path, "--lut", "totalseg"]) == 0
    assert "tagcast: warning: the labels do not fit TotalSegmentator" in capsys.readouterr().err
