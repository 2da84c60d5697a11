"""Every atomic write is durable: the temporary's data is fsynced before the rename that names
it, the folder after (a power loss cannot leave an empty or half file — the scene manifest was
written without any sync), and a sync that fails fails the write with the old file untouched.

The syncs are counted by wrapping ``os.fsync`` (each descriptor named through /proc/self/fd),
the renames by wrapping ``os.replace``: the order of what the disk is told, never a time."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pytest

from tagcast import atomic
from tagcast.errors import TagcastError

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self/fd"),
                                reason="names synced descriptors through /proc/self/fd")


@pytest.fixture
def disk(monkeypatch):
    """The events the disk is told, in order: ("fsync", path) and ("rename", src, dst)."""
    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.path.realpath(os.readlink(f"/proc/self/fd/{fd}"))))
        return real_fsync(fd)

    def replace(a, b):
        events.append(("rename", os.path.realpath(a), os.path.realpath(b)))
        return real_replace(a, b)

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    monkeypatch.setattr(atomic.os, "replace", replace)
    return events


def _synced_then_renamed(events, target: Path) -> None:
    """The rename onto ``target``: its source synced before it, ``target``'s folder after."""
    target = os.path.realpath(target)
    renames = [i for i, e in enumerate(events) if e[0] == "rename" and e[2] == target]
    assert len(renames) == 1, events
    i = renames[0]
    source = events[i][1]
    before = [e[1] for e in events[:i] if e[0] == "fsync"]
    after = [e[1] for e in events[i + 1:] if e[0] == "fsync"]
    assert source in before, f"{source} renamed onto {target} without an fsync first: {events}"
    assert os.path.dirname(target) in after, f"folder of {target} not synced after the rename: {events}"


def test_a_text_file_is_synced_before_its_rename_and_its_folder_after(tmp_path, disk):
    out = atomic.atomic_write_text(tmp_path / "a.json", "{}\n")
    assert out.read_text() == "{}\n"
    _synced_then_renamed(disk, tmp_path / "a.json")


def test_the_scene_manifest_and_its_segmentation_are_synced(tmp_path, disk):
    """``write_scene`` (the File tab's Save scene): the manifest — the commit point of the
    pair — and the pending segmentation are each synced before their rename."""
    import nibabel as nib

    from tagcast.io import load_volume
    from tagcast.model.labels import labels_from_array
    from tagcast.scene_file import pending_path, write_scene

    nib.save(nib.Nifti1Image(np.zeros((12, 10, 8), np.int16), np.eye(4)), str(tmp_path / "ct.nii"))
    vol = load_volume(str(tmp_path / "ct.nii"))
    lab = np.zeros((12, 10, 8), np.uint8)
    lab[2:6, 2:6, 2:6] = 3
    labels = labels_from_array(lab, affine=vol.affine, spacing=vol.spacing)
    manifest = write_scene(tmp_path / "s.tagcast.json", volume=vol, labels=labels)
    _synced_then_renamed(disk, manifest)
    _synced_then_renamed(disk, pending_path(manifest))
    assert manifest.read_text().startswith("{")


def test_a_mask_folder_syncs_every_file_and_folder_before_its_rename(tmp_path, disk):
    target = tmp_path / "masks"

    def write(tmp: Path) -> None:
        for name in ("liver.nii.gz", "spleen.nii.gz"):
            (tmp / name).write_bytes(b"x" * 100)

    atomic.atomic_write_folder(target, write)
    i = next(i for i, e in enumerate(disk) if e[0] == "rename")
    tmp = disk[i][1]
    synced = [e[1] for e in disk[:i] if e[0] == "fsync"]
    assert os.path.join(tmp, "liver.nii.gz") in synced and os.path.join(tmp, "spleen.nii.gz") in synced
    assert tmp in synced                                   # the folder's own entries
    assert str(tmp_path) in [e[1] for e in disk[i + 1:] if e[0] == "fsync"]
    assert sorted(os.listdir(target)) == ["liver.nii.gz", "spleen.nii.gz"]


def test_a_store_syncs_its_chunks_before_its_rename(tmp_path, disk):
    """A folder store (``tagcast convert``'s OME-Zarr): every chunk and folder synced first."""
    target = tmp_path / "ct.ome.zarr"

    def write(tmp: Path) -> None:
        (tmp / "0" / "1").mkdir(parents=True)
        (tmp / "0" / "1" / "2").write_bytes(b"chunk")
        (tmp / ".zattrs").write_text("{}")

    atomic.atomic_write_store(target, write)
    i = next(i for i, e in enumerate(disk) if e[0] == "rename")
    tmp = disk[i][1]
    synced = [e[1] for e in disk[:i] if e[0] == "fsync"]
    for part in ("0/1/2", ".zattrs", "0/1", "0", ""):
        assert os.path.normpath(os.path.join(tmp, part)) in synced, (part, disk)
    assert str(tmp_path) in [e[1] for e in disk[i + 1:] if e[0] == "fsync"]


def test_a_failing_sync_fails_the_write_and_leaves_the_old_file(tmp_path, monkeypatch):
    """An I/O error at the sync (the data did not reach the disk) is the one-line 'could not
    write' error; the old file is as it was and no temporary is left."""
    target = tmp_path / "s.tagcast.json"
    target.write_text("old scene\n")

    def fsync(fd):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    with pytest.raises(TagcastError, match="could not write the file .*Input/output error.*nothing "
                                           "was written and the existing file is unchanged"):
        atomic.atomic_write_text(target, "new scene\n", force=True)
    assert target.read_text() == "old scene\n"
    assert os.listdir(tmp_path) == ["s.tagcast.json"]


def test_a_file_system_that_cannot_sync_is_still_written(tmp_path, monkeypatch):
    """EINVAL from fsync (some network and FUSE mounts): written as before."""
    def fsync(fd):
        raise OSError(errno.EINVAL, "Invalid argument")

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    atomic.atomic_write_text(tmp_path / "a.txt", "data")
    assert (tmp_path / "a.txt").read_text() == "data"


def test_an_autosave_snapshot_is_synced_before_its_manifest_offers_it(tmp_path, disk):
    """The crash-recovery snapshot (the viewer's autosave, written beside no user file): its
    layers and LUT synced before their renames, its manifest — what offers them back after a
    crash — synced and renamed last."""
    from tagcast.model.lut import LookupTable
    from tagcast.viewer.autosave import write_snapshot

    ids = np.zeros((8, 8, 8), np.uint8)
    ids[2:4, 2:4, 2:4] = 1
    write_snapshot(tmp_path / "snap", ids.shape, ids, np.array([0, 5]), None,
                   LookupTable.for_values([5], {5: "liver"}))
    for name in ("layers.npz", "lut.json", "manifest.json"):
        _synced_then_renamed(disk, tmp_path / "snap" / name)
    assert disk[-2][0] == "rename" and disk[-2][2].endswith("manifest.json")
