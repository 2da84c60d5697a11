"""A write-back into an OME-Zarr label image is crash-safe (io.edit_journal, zarr_edit.write_box):
a process doing it is killed (SIGKILL) at every file it changes in the label image and at the
journal's commit; the next open completes it (or finds it untouched) with a one-line notice, and
the file is then — voxel for voxel at every level, with its names and seeds — either as before
or as a fresh conversion of the edited labels.  Several write-backs are undone newest first,
within a cap on the disk their old chunks take."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import types

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.io import edit_journal, zarr_edit  # noqa: E402
from tests.io.test_zarr_edit import ngff04_image_on_zarr_v2  # noqa: E402
from tagcast.io.zarr_io import LevelReader, open_image, write_ome_zarr  # noqa: E402
from tagcast.model.labels import labels_from_array  # noqa: E402
from tagcast.model.volume import Volume  # noqa: E402

SHAPE = (40, 36, 28)
AFF = np.diag([0.7, 0.7, 1.5, 1.0])
BOX = (slice(5, 19), slice(3, 13), slice(2, 7))          # 2×2×1 level-0 chunks of 8, odd edges


def _labels():
    rng = np.random.default_rng(7)
    lab = np.zeros(SHAPE, np.uint8)
    lab[2:30, 4:25, 3:20] = 1
    lab[20:39, 10:35, 10:27] = 2
    lab[rng.random(SHAPE) < 0.01] = 5
    return lab


def _write(folder, lab):
    vol = Volume(np.zeros(SHAPE, np.int16), (0.7, 0.7, 1.5), AFF, path="x.nii")
    write_ome_zarr(folder, vol, labels_from_array(lab, affine=AFF, spacing=(0.7, 0.7, 1.5)),
                   chunks=8, n_levels=3)
    return folder / "labels" / "labels"


def _edit(lab, box=BOX, value=7):
    edited = lab.copy()
    block = edited[box]
    block[1:9, 2:8, 1:4] = value                  # a new object
    block[::4] = 0                                # erased planes
    return edited


def _seeds(box=BOX, value=7):
    s = np.zeros(tuple(b.stop - b.start for b in box), np.int32)
    s[2, 3, 1], s[4, 4, 2] = value, -1
    return s


def _entry(value=7, name="lesion"):
    return types.SimpleNamespace(value=value, name=name, rgba=(1.0, 0.5, 0.0, 1.0))


def _state(path):
    """Everything a write-back changes: every level, the names, the seeds."""
    levels = []
    for L in range(3):
        r = LevelReader(path, level=L)
        levels.append(r.read(tuple(slice(0, n) for n in r.shape)))
    names = {int(p["label-value"]): p.get("name") for p in
             (open_image(path)[1]["image_label"] or {}).get("properties", [])}
    seeds = zarr_edit.read_seeds(path, tuple(slice(0, n) for n in SHAPE))
    return levels, names, seeds


def _same(a, b) -> bool:
    la, na, sa = a
    lb, nb, sb = b
    seeds = (sa is None and sb is None) or (sa is not None and sb is not None and np.array_equal(sa, sb))
    return all(np.array_equal(x, y) for x, y in zip(la, lb)) and na == nb and seeds


def _write_box(path, lab, edited, box=BOX, value=7, name="lesion"):
    return zarr_edit.write_box(path, box, edited[box], zarr_edit.value_counts(edited),
                               entries=[_entry(value, name)], seeds=_seeds(box, value))


#: one child imports once, then forks a writer per kill point (zarr untouched before the fork):
#: the writer counts the files it changes in the label image (os.replace / os.unlink onto a path
#: under it) and the journal's commit, and kills itself with SIGKILL at the point asked
CHILD = r"""
import json, os, shutil, signal, sys, types
import numpy as np
from tagcast.io import zarr_edit

src, work_root, plan = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
args = dict(np.load(os.path.join(work_root, "args.npz")))   # read now: forks share the handle
box = tuple(slice(int(a), int(b)) for a, b in args["box"])
counts = {int(v): int(n) for v, n in args["counts"]}
entry = types.SimpleNamespace(value=7, name="lesion", rgba=(1.0, 0.5, 0.0, 1.0))

def writer(work, point):
    labels = os.path.realpath(os.path.join(work, "labels", "labels")) + os.sep
    undo = point is not None and point[0].startswith("undo-")
    if undo:                 # the write-back done whole, the kill counted in its Undo
        zarr_edit.write_box(labels[:-1], box, args["raw"], counts, entries=[entry], seeds=args["seeds"])
        point = [point[0][5:], point[1]]
    real_replace, real_unlink = os.replace, os.unlink
    n = {"store": 0}
    def inside(p):
        return isinstance(p, (str, os.PathLike)) and os.path.realpath(os.fspath(p)).startswith(labels)
    def counted(kind):
        n["store"] += 1
        if point == ["store", n["store"]]:
            os.kill(os.getpid(), signal.SIGKILL)
    def replace(a, b, **kw):
        if point == ["commit", "before"] and os.fspath(b).endswith("journal.json"):
            os.kill(os.getpid(), signal.SIGKILL)
        if point == ["temporary", n["store"] + 1] and inside(b):   # written, not yet renamed
            os.kill(os.getpid(), signal.SIGKILL)
        real_replace(a, b, **kw)
        if point == ["commit", "after"] and os.fspath(b).endswith("journal.json"):
            os.kill(os.getpid(), signal.SIGKILL)
        if inside(b) and "dir_fd" not in kw:
            counted("replace")
    def unlink(p, *a, **kw):
        real_unlink(p, *a, **kw)
        if inside(p) and "dir_fd" not in kw:
            counted("unlink")
    os.replace, os.unlink = replace, unlink
    if undo:
        from tagcast.io import edit_journal
        edit_journal.undo(labels[:-1])
    else:
        zarr_edit.write_box(os.path.join(work, "labels", "labels"), box, args["raw"], counts,
                            entries=[entry], seeds=args["seeds"])
    with open(os.path.join(work, "count.json"), "w") as fh:
        json.dump(n["store"], fh)

out = {}
for name, point in plan:
    work = os.path.join(work_root, name)
    shutil.copytree(src, work)
    pid = os.fork()
    if pid == 0:
        try:
            writer(work, point)
        except BaseException:
            import traceback
            traceback.print_exc()
            os._exit(3)
        os._exit(0)
    _, status = os.waitpid(pid, 0)
    out[name] = {"killed": os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL,
                 "status": status}
    count = os.path.join(work, "count.json")
    if os.path.exists(count):
        out[name]["store_writes"] = json.load(open(count))
print(json.dumps(out))
"""


def _kill_setup(tmp_path):
    """(labels, edited labels, the source OME-Zarr, the writers' folder with their args.npz):
    the set-up of every test that kills a write-back writer."""
    lab = _labels()
    edited = _edit(lab)
    src = tmp_path / "src.ome.zarr"
    _write(src, lab)
    work_root = tmp_path / "runs"
    work_root.mkdir()
    np.savez(work_root / "args.npz", box=[[s.start, s.stop] for s in BOX], raw=edited[BOX],
             counts=np.array(sorted(zarr_edit.value_counts(edited).items())), seeds=_seeds())
    return lab, edited, src, work_root


def _kill_runs(src, work_root, plan):
    proc = subprocess.run([sys.executable, "-c", CHILD, str(src), str(work_root), json.dumps(plan)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_write_back_killed_at_every_file_is_before_or_after_at_every_level(tmp_path, capsys):
    lab, edited, src, work_root = _kill_setup(tmp_path)
    before = _state(src / "labels" / "labels")
    # after: the edited labels as a fresh conversion writes them (exact counts: the same ranks)
    after = _state(_write(tmp_path / "fresh.ome.zarr", edited))
    whole = _kill_runs(src, work_root, [["whole", None]])["whole"]
    assert not whole["killed"]
    n = whole["store_writes"]
    clean = work_root / "whole" / "labels" / "labels"
    got = _state(clean)
    assert _same((got[0], {}, None), (after[0], {}, None))            # = a fresh conversion
    assert got[1][7] == "lesion" and np.array_equal(got[2], _seeds_whole())
    after = (after[0], got[1], got[2])
    # every level's chunks + the names + the seed array: more than a handful of files
    assert n >= 8, n
    plan = [["commit-before", ["commit", "before"]], ["commit-after", ["commit", "after"]]]
    plan += [[f"store-{k}", ["store", k]] for k in range(1, n + 1)]
    plan += [[f"temporary-{k}", ["temporary", k]] for k in (1, n // 2)]   # a chunk half put in
    runs = _kill_runs(src, work_root, plan)
    assert all(r["killed"] for r in runs.values()), runs
    capsys.readouterr()
    for name, _ in plan:
        path = work_root / name / "labels" / "labels"
        now = _state(path)                           # the open completes (or drops) the journal
        said = capsys.readouterr().err.strip().splitlines()
        assert len(said) == 1 and said[0].startswith("tagcast: warning: "), (name, said)
        if name == "commit-before":
            assert _same(now, before), name
            assert "interrupted before it wrote anything" in said[0]
        else:
            assert _same(now, after), name
            assert "completed an interrupted write-back of the region 14×10×5" in said[0], said
        assert not edit_journal.folder_for(path).exists()           # nothing left to recover
        assert not [p for p in path.rglob(".tagcast-*")]              # nor a writer's temporary
        assert _same(_state(path), now) and capsys.readouterr().err == ""   # said once


def test_an_undo_killed_at_every_file_is_completed_to_the_state_before_the_write_back(tmp_path, capsys):
    lab, edited, src, work_root = _kill_setup(tmp_path)
    before = _state(src / "labels" / "labels")
    whole = _kill_runs(src, work_root, [["whole", ["undo-none", 0]]])["whole"]
    n = whole["store_writes"]
    assert not whole["killed"] and n >= 8 and _same(_state(work_root / "whole" / "labels" / "labels"), before)
    plan = [[f"undo-{k}", ["undo-store", k]] for k in range(1, n + 1)]
    plan += [["undo-temporary", ["undo-temporary", 1]]]
    runs = _kill_runs(src, work_root, plan)
    assert all(r["killed"] for r in runs.values()), runs
    capsys.readouterr()
    for name, _ in plan:
        path = work_root / name / "labels" / "labels"
        assert _same(_state(path), before), name
        said = capsys.readouterr().err.strip().splitlines()
        assert len(said) == 1 and "completed an interrupted undo of the region 14×10×5" in said[0], said
        assert not edit_journal.folder_for(path).exists()


def _seeds_whole():
    whole = np.zeros(SHAPE, np.int32)
    whole[BOX] = _seeds()
    return whole


def test_the_scene_opened_after_a_crash_says_the_write_back_was_completed(tmp_path):
    from tagcast.scene_open import open_scene

    lab, edited, src, work_root = _kill_setup(tmp_path)
    assert _kill_runs(src, work_root, [["k", ["store", 2]]])["k"]["killed"]
    scene = open_scene(work_root / "k", budget_mb=0.05, brick_cache=True)
    assert scene.note.startswith("completed an interrupted write-back of the region 14×10×5 at "
                                 "x 5–18, y 3–12, z 2–6 into k/labels/labels"), scene.note
    assert "\n" not in scene.note
    assert np.array_equal(_state(work_root / "k" / "labels" / "labels")[0][0], edited)


def test_a_journal_whose_files_were_changed_since_is_not_applied(tmp_path, capsys):
    lab, edited, src, work_root = _kill_setup(tmp_path)
    assert _kill_runs(src, work_root, [["k", ["commit", "after"]]])["k"]["killed"]
    path = work_root / "k" / "labels" / "labels"
    # another tool writes into the box meanwhile (through zarr, no journal)
    import zarr

    level0 = open_image(src / "labels" / "labels")[1]["levels"][0]["path"]   # (the source: no journal)
    arr = zarr.open_array(str(path / level0), mode="r+")
    arr[3, 4, 6] = 9                                # stored z, y, x: inside the box's chunks
    capsys.readouterr()
    levels = _state(path)[0]
    said = capsys.readouterr().err
    assert "was not completed: the label image was changed since; its journal is kept in" in said
    changed = lab.copy()
    changed[6, 4, 3] = 9
    assert np.array_equal(levels[0], changed)       # the journal did not overwrite it
    assert edit_journal.folder_for(path).exists()


def test_write_backs_are_undone_newest_first_to_every_level_names_and_seeds(tmp_path):
    lab = _labels()
    path = _write(tmp_path / "a.ome.zarr", lab)
    boxes = [BOX, (slice(10, 30), slice(8, 20), slice(4, 12)), (slice(0, 8), slice(0, 8), slice(20, 28))]
    states, current = [_state(path)], lab
    for i, box in enumerate(boxes):                  # the second overlaps the first
        current = _edit(current, box, value=7 + i)
        _write_box(path, lab, current, box, value=7 + i, name=f"object {i}")
        states.append(_state(path))
    assert len(edit_journal.undo_stack(path)) == 3
    assert _state(path)[1][9] == "object 2"
    for k in (3, 2, 1):
        entry = edit_journal.undo(path)
        assert entry.what.startswith(f"the region {zarr_edit.box_text(boxes[k - 1])}")
        assert _same(_state(path), states[k - 1]), k
    assert _same(_state(path), states[0])
    with pytest.raises(TagcastError, match="no write-back of this session to undo"):
        edit_journal.undo(path)


def test_the_undo_stack_keeps_old_chunks_up_to_its_cap(tmp_path, monkeypatch):
    lab = _labels()
    path = _write(tmp_path / "a.ome.zarr", lab)
    first = _edit(lab)
    _write_box(path, lab, first)
    one = edit_journal.stack_bytes(path)
    assert one > 0
    # a cap that holds one write-back's old files, not two
    monkeypatch.setenv("TAGCAST_EDIT_UNDO_MB", str(1.5 * one / 2**20))
    second = _edit(first, (slice(20, 34), slice(3, 13), slice(2, 7)), value=8)
    _write_box(path, lab, second, (slice(20, 34), slice(3, 13), slice(2, 7)), value=8)
    stack = edit_journal.undo_stack(path)
    assert len(stack) == 1 and stack[0].what.startswith("the region 14×10×5 at x 20–33")
    assert edit_journal.stack_bytes(path) <= 1.5 * one
    edit_journal.undo(path)
    assert np.array_equal(_state(path)[0][0], first)
    with pytest.raises(TagcastError, match="no write-back of this session to undo"):
        edit_journal.undo(path)


def test_a_write_back_that_changes_nothing_leaves_no_journal(tmp_path):
    lab = _labels()
    path = _write(tmp_path / "a.ome.zarr", lab)
    files = sorted(p.relative_to(path) for p in path.rglob("*") if p.is_file())
    zarr_edit.write_box(path, BOX, lab[BOX], zarr_edit.value_counts(lab))
    assert sorted(p.relative_to(path) for p in path.rglob("*") if p.is_file()) == files
    assert edit_journal.undo_stack(path) == [] and not edit_journal.folder_for(path).exists()


def test_a_copy_of_the_label_image_moved_elsewhere_is_not_touched(tmp_path):
    lab = _labels()
    a = _write(tmp_path / "a.ome.zarr", lab)
    shutil.copytree(tmp_path / "a.ome.zarr", tmp_path / "b.ome.zarr")
    _write_box(a, lab, _edit(lab))
    assert np.array_equal(_state(tmp_path / "b.ome.zarr" / "labels" / "labels")[0][0], lab)


def test_an_ngff_04_label_image_on_zarr_v2_is_written_and_undone_through_the_journal(tmp_path):
    folder = ngff04_image_on_zarr_v2(tmp_path / "v2.zarr")
    path = zarr_edit.create_label_image(folder)
    box = (slice(4, 12), slice(0, 8), slice(30, 32))
    zarr_edit.write_box(path, box, np.full((8, 8, 2), 3, np.uint16), {3: 128},
                        entries=[_entry(3, "lesion")], seeds=None)
    got = LevelReader(path, level=0).read((slice(0, 32),) * 3)
    assert (got[box] == 3).all() and got.sum() == 3 * 128
    assert LevelReader(path, level=2).read((slice(2, 3), slice(0, 1), slice(7, 8)))[0, 0, 0] == 3
    assert {int(p["label-value"]): p["name"] for p in open_image(path)[1]["image_label"]["properties"]} \
        == {3: "lesion"}
    edit_journal.undo(path)
    assert not LevelReader(path, level=0).read((slice(0, 32),) * 3).any()
    assert not LevelReader(path, level=2).read((slice(0, 8),) * 3).any()
    assert open_image(path)[1]["image_label"]["properties"] == []


def test_a_journal_that_cannot_be_completed_is_said_and_kept(tmp_path, capsys):
    lab, edited, src, work_root = _kill_setup(tmp_path)
    assert _kill_runs(src, work_root, [["k", ["commit", "after"]]])["k"]["killed"]
    path = work_root / "k" / "labels" / "labels"

    def full(*a, **kw):
        raise OSError(28, "No space left on device")

    with pytest.MonkeyPatch.context() as disk:
        disk.setattr(edit_journal, "_apply", full)
        notes = edit_journal.recover(path)
    assert len(notes) == 1 and "could not be completed ([Errno 28] No space left on device); its " \
                               "journal is kept in" in notes[0]
    assert edit_journal.folder_for(path).exists()
    capsys.readouterr()
    assert np.array_equal(_state(path)[0][0], edited)      # completed at the next open
    assert "completed an interrupted write-back" in capsys.readouterr().err
