"""A scene saved over another changes its two files as a pair (tagcast.scene_file.write_scene):
whatever write of the save fails — or wherever the process dies — the folder opens as the old
scene whole or as the new one whole, never the new segmentation under the old LUT and focus
(what a failed manifest write used to leave).  A segmentation replaced after the save is
refused in one line."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

OLD, NEW = "old", "new"


def _nifti(path, data, zooms=(1.5, 1.5, 2.0)):
    import nibabel as nib

    nib.save(nib.Nifti1Image(data, np.diag([*zooms, 1.0])), str(path))


def _scene_parts(kind, vol):
    """Labels, LUT and seeds of the "old" or the "new" scene (other objects, names, focus)."""
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable

    lab = np.zeros(vol.data.shape, np.int16)
    seeds = np.zeros(lab.shape, np.int32)
    if kind == OLD:
        lab[2:8, 2:8, 2:8], lab[12:20, 12:20, 12:20] = 3, 7
        seeds[4, 4, 4], seeds[22, 1, 1] = 3, -1
        lut = LookupTable.for_values([3, 7], {3: "old cyst", 7: "old kidney"})
        lut.update(3, visible=False)
    else:
        lab[1:12, 1:20, 3:9], lab[14:22, 2:10, 10:20] = 4, 9
        seeds[5, 5, 5], seeds[16, 5, 15] = 4, 9
        lut = LookupTable.for_values([4, 9], {4: "new liver", 9: "new spleen"})
        lut.update(9, visible=False)
    labels = labels_from_array(lab, affine=vol.affine, spacing=vol.spacing)
    return labels, lut, seeds, lab


@pytest.fixture
def saved(tmp_path):
    """The folder of an "old" scene ``s.tagcast.json`` (+ ``s.seg.nrrd``), the image in img/."""
    from tagcast.io import load_volume
    from tagcast.scene_file import write_scene

    (tmp_path / "img").mkdir()
    img = np.random.default_rng(0).normal(100, 10, (24, 24, 24)).astype(np.int16)
    _nifti(tmp_path / "img" / "ct.nii.gz", img)
    vol = load_volume(str(tmp_path / "img" / "ct.nii.gz"))
    labels, lut, seeds, _ = _scene_parts(OLD, vol)
    write_scene(tmp_path / "s.tagcast.json", volume=vol, labels=labels, lut=lut, seeds=seeds)
    return tmp_path, vol


def _save_new(folder, vol):
    from tagcast.scene_file import write_scene

    labels, lut, seeds, _ = _scene_parts(NEW, vol)
    return write_scene(folder / "s.tagcast.json", volume=vol, labels=labels, lut=lut,
                       seeds=seeds, force=True)


def _which(folder, vol) -> str:
    """"old" or "new": the scene ``folder`` opens as — labels, seeds, names and focus all of the
    same save (an assertion error for a mix)."""
    from tagcast.scene_file import open_scene_file

    opened, sf = open_scene_file(folder / "s.tagcast.json")
    got = opened.labels.original()
    for kind in (OLD, NEW):
        _, lut, seeds, lab = _scene_parts(kind, vol)
        if np.array_equal(got, lab):
            assert {v: e.name for v, e in sf.lut.entries.items()} == \
                {v: e.name for v, e in lut.entries.items()}, f"{kind} labels under another LUT"
            assert sf.focus == [v for v, e in sorted(lut.entries.items()) if e.visible]
            np.testing.assert_array_equal(opened.labels.metadata["seeds"], seeds)
            return kind
    raise AssertionError("the segmentation is neither the old scene's nor the new one's")


def _files(folder):
    return sorted(n for n in os.listdir(folder) if n != "img")


def _fail_at(monkeypatch, what):
    """Make one write of the save fail with a full disk: the segmentation's bytes, a rename
    (``("replace", k)``: the k-th os.replace of the save), or the manifest's text."""
    import tagcast.io.seg_nrrd as seg_nrrd

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    if what == "segmentation bytes":
        monkeypatch.setattr(seg_nrrd, "write", full)
    elif what == "manifest text":
        import pathlib

        write_text = pathlib.Path.write_text

        def text(self, *a, **k):
            if self.name.endswith(".tagcast.json"):
                full()
            return write_text(self, *a, **k)

        monkeypatch.setattr(pathlib.Path, "write_text", text)
    else:
        real_replace, calls = os.replace, []

        def replace(src, dst, *a, **k):
            calls.append(dst)
            if len(calls) == what[1]:
                full()
            return real_replace(src, dst, *a, **k)

        monkeypatch.setattr(os, "replace", replace)


# the writes of a save, in order: segmentation bytes (to its temporary), rename 1 (temporary ->
# pending segmentation), manifest text (to its temporary), rename 2 (-> NAME.tagcast.json: the
# new scene exists from here), rename 3 (pending -> NAME.seg.nrrd)
WRITES = [("segmentation bytes", OLD), (("replace", 1), OLD), ("manifest text", OLD),
          (("replace", 2), OLD), (("replace", 3), NEW)]


@pytest.mark.parametrize("what,opens_as", WRITES, ids=[str(w) for w, _ in WRITES])
def test_a_failure_at_each_write_leaves_one_whole_scene(saved, monkeypatch, what, opens_as):
    folder, vol = saved
    before = {n: (folder / n).read_bytes() for n in _files(folder)}
    with monkeypatch.context() as m:
        _fail_at(m, what)
        if opens_as == OLD:
            with pytest.raises(Exception, match="No space left"):
                _save_new(folder, vol)
        else:
            _save_new(folder, vol)       # the manifest is in place: the save took
    if opens_as == OLD:                  # the old scene's files, byte for byte, and nothing else
        assert {n: (folder / n).read_bytes() for n in _files(folder)} == before
    assert _which(folder, vol) == opens_as
    assert _files(folder) == ["s.seg.nrrd", "s.tagcast.json"]   # an unfinished rename finished


def test_a_save_killed_between_any_two_writes_opens_as_one_scene(saved, monkeypatch, tmp_path_factory):
    """The folder as a process killed before each rename would leave it (temporaries included)
    opens as the old scene up to the manifest's rename and as the new one from there on."""
    folder, vol = saved
    real_replace, states = os.replace, []

    def replace(src, dst, *a, **k):
        snap = tmp_path_factory.mktemp("killed")
        for n in _files(folder):
            shutil.copy2(folder / n, snap / n)
        states.append((snap, os.path.basename(dst)))
        return real_replace(src, dst, *a, **k)

    with monkeypatch.context() as m:
        m.setattr(os, "replace", replace)
        _save_new(folder, vol)
    assert [dst for _, dst in states] == [".s.pending.seg.nrrd", "s.tagcast.json", "s.seg.nrrd"]
    opened_as = [_which(snap, vol) for snap, _ in states] + [_which(folder, vol)]
    assert opened_as == [OLD, OLD, NEW, NEW]


def test_a_segmentation_replaced_after_the_save_is_one_line(saved):
    from tagcast.errors import TagcastError
    from tagcast.io import write_labels
    from tagcast.scene_file import open_scene_file

    folder, vol = saved
    labels, lut, _, _ = _scene_parts(NEW, vol)
    write_labels(labels, str(folder / "s.seg.nrrd"), force=True, lut=lut, like=vol)
    with pytest.raises(TagcastError) as err:
        open_scene_file(folder / "s.tagcast.json")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(folder / "s.tagcast.json"))
    assert "is not the one this manifest was saved with" in msg and "--labels s.seg.nrrd" in msg


def test_a_scene_saved_before_hashes_still_opens(saved):
    folder, vol = saved
    path = folder / "s.tagcast.json"
    info = json.loads(path.read_text())
    assert len(info.pop("segmentation_sha256")) == 64
    path.write_text(json.dumps(info))
    assert _which(folder, vol) == OLD
