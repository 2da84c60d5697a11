"""A saved scene whose image is a multiscale OME-Zarr opens as ``tagcast view IMAGE.ome.zarr``
does — its coarse quick level first, level 0 never read whole, a refinement to the finest level
that fits — with the scene's segmentation (a full-resolution ``.seg.nrrd``) given to each level;
refined to level 0 the viewer holds the saved labels and seeds voxel for voxel, draws what a
scene read whole draws, and can save the scene again."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import load_labels, load_volume  # noqa: E402
from tagcast.io.zarr_io import labels_path  # noqa: E402
from tagcast.model.lut import LookupTable  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.scene_file import open_scene_file, write_scene  # noqa: E402
from tagcast.viewer.actions import render_settings  # noqa: E402
from tagcast.viewer.actions.scene_file import save_scene, show_scene  # noqa: E402
from tagcast.viewer.editor import state as es  # noqa: E402
from tagcast.viewer.frame import ViewerFrame  # noqa: E402

from tests.viewer.test_refine_viewer import SHAPE, SIZE, _budget_mb, _run_until_done, _write  # noqa: E402

LEVEL1, LEVEL2 = (48, 40, 32), (24, 20, 16)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A scene of a 96×80×64 OME-Zarr (3 levels): its labels, a hidden object, seeds."""
    folder = tmp_path_factory.mktemp("scene_zarr")
    image = _write(folder / "img.ome.zarr")
    vol = load_volume(str(image))
    labels = load_labels(str(labels_path(image)), like=vol)
    seeds = np.zeros(SHAPE, np.int32)
    seeds[48, 40, 32], seeds[2, 2, 2], seeds[20, 20, 30] = 3, es.BACKGROUND_SEED, 5
    lut = LookupTable.for_values([3, 5, 9], {3: "ball", 5: "cyst", 9: "rod"})
    lut.update(5, visible=False)
    path = write_scene(folder / "s.tagcast.json", volume=vol, labels=labels, lut=lut, seeds=seeds)
    return path, image, labels.original(), seeds


class WholeReads(list):
    """The levels of an OME-Zarr read whole (zarr_io.read), in order; level 0 fails the test
    unless ``level0_allowed`` (the refinement reads its blocks through LevelReader instead)."""

    level0_allowed = False


@pytest.fixture
def no_level_read_whole(monkeypatch):
    from tagcast.io import zarr_io

    real, read = zarr_io.read, WholeReads()

    def counted(path, *, level=0):
        read.append(level)
        assert level > 0 or read.level0_allowed, "level 0 of the scene's OME-Zarr read whole"
        return real(path, level=level)

    monkeypatch.setattr(zarr_io, "read", counted)
    return read


def test_a_zarr_scene_opens_at_its_coarse_level_without_reading_level_0(scene, no_level_read_whole):
    path, _, saved, _ = scene
    opened, sf = open_scene_file(path, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=20_000)
    assert opened.volume.data.shape == LEVEL2 and opened.labels.ids.shape == LEVEL2
    assert opened.volume.metadata["zarr_level"] == 2
    ref = opened.refinement
    assert ref is not None and (ref.plan.coarse, ref.plan.target) == (2, 0)
    assert no_level_read_whole == [2]          # the coarsest level only, once
    assert ref.reader.blocks_read == 0 and not ref.reader_started
    # the coarse labels keep the saved value table and hold only values of their blocks
    assert set(opened.labels.original().ravel()) <= set(np.unique(saved))
    assert list(opened.labels.values) == [0, 3, 5, 9]


def _refined_state(gl_ctx, path, **kw):
    opened, sf = open_scene_file(path, **kw)
    st = ViewerState()
    show_scene(st, opened, sf)
    render_settings.set_setting(st, shading=True)
    frame = ViewerFrame(gl_ctx, st)
    frame.refiner.take_opened(st)
    if opened.refinement is not None:
        _run_until_done(frame)
    else:
        frame.render_3d(SIZE)
    return frame, st, opened


def test_refined_to_level_0_the_viewer_holds_the_scene_and_draws_it(gl_ctx, scene, tmp_path,
                                                                     no_level_read_whole):
    path, _, saved, seeds = scene
    frame, st, opened = _refined_state(gl_ctx, path, budget_mb=_budget_mb(np.prod(SHAPE)),
                                       quick_voxels=20_000)
    try:
        assert opened.refinement.done and opened.refinement.error is None
        assert st.volume.data.shape == SHAPE and st.volume.metadata["zarr_level"] == 0
        np.testing.assert_array_equal(st.labels.original(), saved)
        np.testing.assert_array_equal(es.editor(st).seeds, seeds)     # the seeds came with level 0
        assert not st.lut.entries[5].visible and st.lut.entries[3].name == "ball"
        assert not st.history.unsaved
        refined = frame.view3d_pixels().copy()
    finally:
        frame.release()
    no_level_read_whole.clear()
    no_level_read_whole.level0_allowed = True
    # the same scene read whole (level 0 is quick): the same picture
    whole, st2, opened2 = _refined_state(gl_ctx, path, budget_mb=_budget_mb(np.prod(SHAPE)),
                                         quick_voxels=10 ** 9)
    try:
        assert opened2.refinement is None and no_level_read_whole == [2, 0]  # the probe, level 0
        np.testing.assert_array_equal(whole.view3d_pixels(), refined)
    finally:
        whole.release()
    again = save_scene(st, str(tmp_path / "again"))                # level 0: a scene again
    back, _ = open_scene_file(again, budget_mb=_budget_mb(np.prod(SHAPE)), quick_voxels=10 ** 9)
    np.testing.assert_array_equal(back.labels.original(), saved)
    np.testing.assert_array_equal(back.labels.metadata["seeds"], seeds)


def test_a_smaller_budget_refines_to_level_1_with_the_labels_of_that_level(gl_ctx, scene,
                                                                            no_level_read_whole):
    from tagcast.model.pyramid import downsample_labels, label_priority

    path, _, saved, _ = scene
    budget = _budget_mb(int(np.prod(LEVEL1)), 1.5)
    frame, st, opened = _refined_state(gl_ctx, path, budget_mb=budget, quick_voxels=20_000)
    try:
        assert (opened.refinement.plan.coarse, opened.refinement.plan.target) == (2, 1)
        assert opened.refinement.done and st.labels.ids.shape == LEVEL1
        full = load_labels(str(scene[0].with_name("s.seg.nrrd")))
        expected = downsample_labels(full.ids, label_priority(full.counts()))
        np.testing.assert_array_equal(st.labels.ids, expected)
        assert no_level_read_whole == [2]
    finally:
        frame.release()
