"""The on-disk pyramid cache: hit, miss, a changed file, corrupt entries, eviction, the folder rule."""

from __future__ import annotations

import itertools
import os

import nibabel as nib
import numpy as np
import pytest

from tagcast.io.pyramid_cache import PyramidCache, cache_root, default_cache
from tagcast.model import pyramid


def _age(path, seconds=60):
    """Date ``path`` back: files written in the last RACY_S seconds are not cached."""
    import time

    t = time.time() - seconds
    os.utime(path, (t, t))
    return path


def _nifti(path, arr):
    img = nib.Nifti1Image(arr, np.eye(4))
    img.set_sform(np.eye(4), code=1)
    nib.save(img, str(path))
    return _age(path)


def _pair(tmp_path):
    from tagcast.io.load import load_labels, load_volume

    x, y, z = np.mgrid[:40, :36, :30]
    lab = ((x - 20) ** 2 + (y - 18) ** 2 + (z - 15) ** 2 < 120).astype(np.uint8)
    lab[5:35, 17, 15] = 2                                       # a thin rod
    data = (lab.astype(np.int16) * 400 - 200 + (x % 7)).astype(np.int16)
    v = load_volume(_nifti(tmp_path / "v.nii", data))
    return v, load_labels(_nifti(tmp_path / "l.nii", lab), like=v)


def test_miss_then_hit_gives_the_same_levels_without_downsampling(tmp_path, monkeypatch):
    vol, lab = _pair(tmp_path)
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=pytest.fail)
    plain_v, plain_l = pyramid.volume_at_level(vol, lab, 2)
    first_v, first_l = pyramid.volume_at_level(vol, lab, 2, cache=cache)
    assert cache.hits == 0 and len(cache.entries()) == 2          # intensity + labels entries
    # the second call must not downsample anything, nor count the labels for the priority
    for name in ("downsample_mean", "downsample_labels", "label_priority"):
        monkeypatch.setattr(pyramid, name, lambda *a, **k: pytest.fail("rebuilt a cached level"))
    monkeypatch.setattr(type(lab), "counts", lambda self: pytest.fail("counted labels on a hit"))
    again_v, again_l = pyramid.volume_at_level(vol, lab, 2, cache=cache)
    assert cache.hits == 2
    for got in (first_v.data, again_v.data):
        assert np.array_equal(got, plain_v.data) and got.dtype == plain_v.data.dtype
    for got in (first_l.ids, again_l.ids):
        assert np.array_equal(got, plain_l.ids)
    assert np.allclose(again_v.affine, plain_v.affine) and again_v.spacing == plain_v.spacing
    assert isinstance(again_v.data, np.memmap)                   # mapped from disk, not read


def test_a_finer_cached_level_is_the_start_of_a_coarser_one(tmp_path):
    vol, lab = _pair(tmp_path)
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=pytest.fail)
    pyramid.volume_at_level(vol, None, 1, cache=cache)
    key = pyramid.intensity_cache_key(cache, vol)
    files = sorted(p.name for p in (tmp_path / "cache" / key).iterdir())
    assert files == ["entry.json", "level1.npy"]
    coarse, _ = pyramid.volume_at_level(vol, None, 3, cache=cache)
    assert cache.hits == 1                                       # level 1 read, 2 and 3 built
    assert np.array_equal(coarse.data, pyramid.volume_at_level(vol, None, 3)[0].data)
    assert {"level2.npy", "level3.npy"} <= {p.name for p in (tmp_path / "cache" / key).iterdir()}


def test_a_changed_file_is_a_miss(tmp_path):
    from tagcast.io.load import load_volume

    vol, _ = _pair(tmp_path)
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=pytest.fail)
    pyramid.volume_at_level(vol, None, 1, cache=cache)
    data = np.asarray(vol.data).copy()
    data[:4] = 999
    _nifti(tmp_path / "v.nii", data)
    st = (tmp_path / "v.nii").stat()
    os.utime(tmp_path / "v.nii", ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))
    changed = load_volume(tmp_path / "v.nii")
    coarse, _ = pyramid.volume_at_level(changed, None, 1, cache=cache)
    assert cache.hits == 0
    assert np.array_equal(coarse.data, pyramid.volume_at_level(changed, None, 1)[0].data)
    assert len(cache.entries()) == 2                             # the old entry stays until evicted


def test_in_memory_data_and_folders_are_not_cached(tmp_path):
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30)
    assert cache.key(None, kind="intensity") is None
    assert cache.key(tmp_path, kind="intensity") is None         # a folder (DICOM, zarr)
    assert cache.key(tmp_path / "missing.nii", kind="intensity") is None
    assert cache.store(None, 1, np.zeros(3)) is False and not (tmp_path / "cache").exists()


@pytest.mark.parametrize("damage", ["truncated", "garbage", "wrong_shape"])
def test_a_corrupt_entry_is_a_warning_and_is_rebuilt(tmp_path, damage):
    vol, _ = _pair(tmp_path)
    warnings = []
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=warnings.append)
    good = pyramid.volume_at_level(vol, None, 1, cache=cache)[0].data.copy()
    f = tmp_path / "cache" / pyramid.intensity_cache_key(cache, vol) / "level1.npy"
    if damage == "truncated":
        f.write_bytes(f.read_bytes()[:200])
    elif damage == "garbage":
        f.write_bytes(b"not a numpy file at all")
    else:
        np.save(f, np.zeros((3, 3, 3), good.dtype))
    again = pyramid.volume_at_level(vol, None, 1, cache=cache)[0].data
    assert np.array_equal(again, good)
    assert len(warnings) == 1 and "unreadable" in warnings[0] and "built again" in warnings[0]
    assert str(f) in warnings[0]
    # rebuilt and stored again: the next call is a clean hit
    warnings.clear()
    hits = cache.hits
    assert np.array_equal(pyramid.volume_at_level(vol, None, 1, cache=cache)[0].data, good)
    assert cache.hits == hits + 1 and not warnings


def test_least_recently_used_entries_are_evicted_to_the_cap(tmp_path):
    files = [_nifti(tmp_path / f"f{i}.nii", np.full((32, 32, 32), i, np.int16)) for i in range(3)]
    level = np.zeros((16, 16, 16), np.int16)                     # 8 kB + header per entry
    cache = PyramidCache(tmp_path / "cache", max_bytes=3 * level.nbytes, warn=pytest.fail)
    keys = [cache.key(f, kind="intensity") for f in files]
    for i, k in enumerate(keys[:2]):
        assert cache.store(k, 1, level + i)
        os.utime(tmp_path / "cache" / k / "entry.json", (1000 + i, 1000 + i))
    assert cache.load(keys[0], 1, shape=level.shape, dtype=level.dtype) is not None   # 0 used last
    assert cache.store(keys[2], 1, level + 2)                    # over the cap: evict the LRU (1)
    names = {p.name for p in (tmp_path / "cache").iterdir()}
    assert names == {keys[0], keys[2]}
    assert cache.total_bytes() <= cache.max_bytes
    assert cache.load(keys[1], 1, shape=level.shape, dtype=level.dtype) is None
    # an array bigger than the whole cap is not stored at all
    assert cache.store(keys[1], 1, np.zeros((64, 64, 64), np.int16)) is False


def test_an_unwritable_cache_is_one_warning_and_the_work_goes_on(tmp_path):
    vol, _ = _pair(tmp_path)
    (tmp_path / "blocked").write_text("a file where the cache folder should be")
    warnings = []
    cache = PyramidCache(tmp_path / "blocked" / "cache", max_bytes=1 << 30, warn=warnings.append)
    a = pyramid.volume_at_level(vol, None, 2, cache=cache)[0].data
    assert np.array_equal(a, pyramid.volume_at_level(vol, None, 2)[0].data)
    assert len(warnings) == 1 and "cannot be written" in warnings[0]


def test_the_folder_follows_xdg_and_the_cap_can_turn_it_off(tmp_path, monkeypatch):
    monkeypatch.delenv("TAGCAST_PYRAMID_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "xdg" / "tagcast" / "pyramids"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_root() == tmp_path / "home" / ".cache" / "tagcast" / "pyramids"
    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "own"))
    assert cache_root() == tmp_path / "own"
    monkeypatch.setenv("TAGCAST_CACHE_MB", "0")
    assert default_cache() is None
    monkeypatch.setenv("TAGCAST_CACHE_MB", "12")
    assert default_cache().max_bytes == 12 * 2 ** 20


def test_render_twice_at_a_coarse_level_reads_the_cache(tmp_path, monkeypatch, capsys):
    from tagcast.cli.main import main

    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    _pair(tmp_path)
    base = ["render", str(tmp_path / "v.nii"), "--labels", str(tmp_path / "l.nii"), "--size", "48x48",
            "--force", "--gpu-budget", "0.1"]
    assert main(base + ["-o", str(tmp_path / "a.png")]) == 0
    assert len(list((tmp_path / "cache").iterdir())) == 3     # intensity, labels, label histogram
    stored = {p.name for p in (tmp_path / "cache").glob("*/*")}
    assert {"level1.npy", "level1.occupancy16.npz"} <= stored   # the labels' level and its bricks
    # the second render must not downsample: every rule that builds a level fails if called
    for name in ("downsample_mean", "downsample_labels", "label_priority"):
        monkeypatch.setattr(pyramid, name, lambda *a, **k: pytest.fail("rebuilt a cached level"))
    from tagcast.renderer import bricks

    monkeypatch.setattr(bricks.BrickOccupancy, "__init__", lambda *a, **k: pytest.fail("walked the level"))
    assert main(base + ["-o", str(tmp_path / "b.png")]) == 0
    assert "rendered pyramid level 1" in capsys.readouterr().err
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_brick_occupancy_of_a_level_is_stored_with_it_and_read_back(tmp_path, monkeypatch):
    from tagcast.renderer import bricks, occupancy_cache

    vol, lab = _pair(tmp_path)
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=pytest.fail)
    _, coarse = pyramid.volume_at_level(vol, lab, 1, cache=cache)
    built = occupancy_cache.brick_occupancy(coarse, coarse.ids, 8)      # built, then stored
    key = pyramid.labels_cache_key(cache, lab)
    assert (tmp_path / "cache" / key / "level1.occupancy8.npz").is_file()
    fresh = bricks.BrickOccupancy(coarse.ids, 8, n_ids=coarse.n_ids)
    assert np.array_equal(built.bricks, fresh.bricks) and np.array_equal(built.ids, fresh.ids)
    # a second run: the level is mapped from the cache and its occupancy read, not walked
    _, again = pyramid.volume_at_level(vol, lab, 1, cache=cache)
    monkeypatch.setattr(bricks.BrickOccupancy, "__init__", lambda *a, **k: pytest.fail("walked the level"))
    got = occupancy_cache.brick_occupancy(again, again.ids, 8)
    assert np.array_equal(got.bricks, fresh.bricks) and np.array_equal(got.ids, fresh.ids)
    focus = np.array([False, True, True])
    assert np.array_equal(got.codes(focus), fresh.codes(focus))
    assert got.brick_id_set(1, 1, 1) == fresh.brick_id_set(1, 1, 1)


def test_labels_not_from_the_cache_get_a_fresh_occupancy(tmp_path):
    from tagcast.renderer import occupancy_cache

    vol, lab = _pair(tmp_path)
    _, coarse = pyramid.volume_at_level(vol, lab, 1)                    # no cache: no slot
    assert "pyramid_cache" not in coarse.metadata
    occ = occupancy_cache.brick_occupancy(coarse, coarse.ids, 8)
    assert occ.n_ids == coarse.n_ids and len(occ.bricks) > 0


def test_a_file_written_just_now_is_not_cached(tmp_path):
    from tagcast.io.pyramid_cache import RACY_S

    f = tmp_path / "fresh.nii"
    f.write_bytes(b"x" * 400)
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30)
    assert cache.key(f, kind="intensity") is None        # its mtime may not move on a rewrite yet
    _age(f, RACY_S + 1)
    assert cache.key(f, kind="intensity") is not None


def test_the_label_histogram_of_a_file_is_counted_once(tmp_path, monkeypatch):
    from tagcast.io.load import load_labels
    from tagcast.model import labels as labels_mod

    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    lab = np.zeros((30, 20, 10), np.uint8)
    lab[5:10] = 3
    lab[12:20, 4:9] = 9                                  # not compact: 0, 3, 9
    f = _nifti(tmp_path / "l.nii", lab)
    first = load_labels(f)
    assert list((tmp_path / "cache").glob("*/level0.histogram.npz"))
    monkeypatch.setattr(labels_mod, "label_histogram", lambda *a: pytest.fail("counted again"))
    again = load_labels(f)
    assert np.array_equal(again.ids, first.ids) and again.values.tolist() == [0, 3, 9]
    # a damaged histogram (counts that do not add up to the voxels) is not trusted
    hist = next((tmp_path / "cache").glob("*/level0.histogram.npz"))
    np.savez(hist, hits=np.ones(256, np.int64))
    monkeypatch.undo()
    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    assert load_labels(f).values.tolist() == [0, 3, 9]


def test_pages_of_a_read_only_level_are_released_without_the_pagemap_scan(tmp_path, monkeypatch):
    from tagcast.model import volume as volume_mod

    vol, _ = _pair(tmp_path)
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=pytest.fail)
    pyramid.volume_at_level(vol, None, 1, cache=cache)
    level = pyramid.volume_at_level(vol, None, 1, cache=cache)[0].data      # mapped read-only
    assert volume_mod._map_mode(level) == "r"
    monkeypatch.setattr(volume_mod, "_has_private_pages", lambda m: pytest.fail("scanned a read-only map"))
    float(level.sum())
    volume_mod.release_pages(level)
    assert volume_mod._map_mode(vol.data) == "c"       # the NIfTI itself: copy-on-write, scanned


# ---- progress and Cancel while a level is built ---------------------------------------------------
def _recorder(stop_after=None, *, stop_past=None):
    """A progress hook recording ``(stage, file name, done, total)``; raises Cancelled (the
    viewer's Cancel, between two slabs) at report number ``stop_after``, or at the first report
    past ``stop_past`` voxels done."""
    from tagcast.progress import Cancelled, current_stage

    seen = []

    def hook(path, done, total):
        seen.append((current_stage(), os.path.basename(path), done, total))
        if (stop_after is not None and len(seen) >= stop_after) or \
                (stop_past is not None and done > stop_past):
            raise Cancelled()

    return seen, hook


def test_building_a_level_reports_monotone_progress_to_the_end(tmp_path, monkeypatch):
    from tagcast.progress import reporting

    vol, lab = _pair(tmp_path)
    plain_v, plain_l = pyramid.volume_at_level(vol, lab, 2)
    monkeypatch.setattr(pyramid, "SLAB_PLANES", 4)              # many slabs on a small volume
    cache = PyramidCache(tmp_path / "cache", max_bytes=1 << 30, warn=pytest.fail)
    seen, hook = _recorder()
    with reporting(hook):
        got_v, got_l = pyramid.volume_at_level(vol, lab, 2, cache=cache)
    assert np.array_equal(got_v.data, plain_v.data) and np.array_equal(got_l.ids, plain_l.ids)
    assert [name for name in dict.fromkeys(s[1] for s in seen)] == ["v.nii", "l.nii"]
    for name in ("v.nii", "l.nii"):
        mine = [s for s in seen if s[1] == name]
        assert {s[0] for s in mine} == {"building level 2 of"}
        done = [s[2] for s in mine]
        total = 40 * 36 * 30 + 20 * 18 * 15                     # the voxels of levels 0 and 1
        assert all(s[3] == total for s in mine) and done[0] == 0 and done[-1] == total
        # one report per slab of 4 planes (along z: NIfTI data is in Fortran order) and one at 0
        assert all(b > a for a, b in itertools.pairwise(done)) and len(done) == 1 + 8 + 4
    seen.clear()
    with reporting(hook):
        pyramid.volume_at_level(vol, lab, 2, cache=cache)       # cached: nothing to build or say
    assert seen == []


def test_cancel_while_building_stores_nothing_of_that_level(tmp_path, monkeypatch):
    from tagcast.progress import Cancelled, reporting

    vol, lab = _pair(tmp_path)
    monkeypatch.setattr(pyramid, "SLAB_PLANES", 4)
    root = tmp_path / "cache"
    cache = PyramidCache(root, max_bytes=1 << 30, warn=pytest.fail)
    seen, hook = _recorder(stop_after=4)                       # the 3rd of level 1's 8 slabs
    with pytest.raises(Cancelled), reporting(hook):
        pyramid.volume_at_level(vol, lab, 1, cache=cache)
    assert len(seen) == 4 and 0 < seen[-1][2] < seen[-1][3]
    assert not root.exists() or list(root.rglob("*")) == []    # no entry, no temporary file
    # Cancel while level 2 is built: level 1 was stored whole before, level 2 is not there
    seen, hook = _recorder(stop_past=40 * 36 * 30)
    with pytest.raises(Cancelled), reporting(hook):
        pyramid.volume_at_level(vol, None, 2, cache=cache)
    assert seen[-1][2] < seen[-1][3]                           # stopped before level 2's end
    key = pyramid.intensity_cache_key(cache, vol)
    assert sorted(p.name for p in (root / key).iterdir()) == ["entry.json", "level1.npy"]
    again, _ = pyramid.volume_at_level(vol, None, 2, cache=cache)      # finishes from level 1
    assert cache.hits == 1
    assert np.array_equal(again.data, pyramid.volume_at_level(vol, None, 2)[0].data)


def test_the_cli_says_it_is_building_a_level_on_stderr(tmp_path, monkeypatch, capsys):
    from tagcast.cli.main import main
    from tagcast.progress import StderrProgress

    monkeypatch.setenv("TAGCAST_PYRAMID_CACHE", str(tmp_path / "cache"))
    _pair(tmp_path)
    base = ["render", str(tmp_path / "v.nii"), "--labels", str(tmp_path / "l.nii"), "--size", "48x48",
            "--force", "--gpu-budget", "0.1"]
    ticks = iter(range(0, 10 ** 6, 5))                 # a fake clock: 5 s per look, every step is slow
    real_init = StderrProgress.__init__

    def with_slow_clock(self, stream=None, *, delay=None, clock=None):
        real_init(self, stream, delay=delay, clock=lambda: float(next(ticks)))

    monkeypatch.setattr(StderrProgress, "__init__", with_slow_clock)
    assert main(base + ["-o", str(tmp_path / "a.png")]) == 0
    lines = capsys.readouterr().err.splitlines()
    for name in ("v.nii", "l.nii"):
        mine = [ln for ln in lines if ln.startswith(f"tagcast: building level 1 of {name} ")]
        assert mine and mine[-1] == f"tagcast: building level 1 of {name} 100 %", lines
    assert main(base + ["-o", str(tmp_path / "b.png")]) == 0          # cached: no build, no line
    assert "building" not in capsys.readouterr().err
