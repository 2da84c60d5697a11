"""Seeds are drawn in the 3D view in their object's colour while they are painted and while the
grow preview is on show; Accept and Discard hide them again (pixels of the headless frame)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.viewer.actions import lut
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import grow_preview, objects, seeds, tools
from tagcast.viewer.editor import state as es

from tests.viewer.test_editor import StandInGrower, ui  # noqa: F401
from tests.waiting import HANG_S

BLUE = (0.0, 0.0, 1.0)
SPOT = (36, 12, 40)          # in the body, outside both objects, away from the 3D crosshair


def _seed(st, value, ijk=SPOT):
    tools.set_tool(st, "seeds")
    seeds.set_seed_value(st, value)
    es.set_brush(st, radius_mm=5.0)
    tools.paint_stroke(st, [ijk], plane_axis=2)


def _blue_in_3d(ui) -> int:
    """Pure-blue pixels inside the 3D view of the whole headless window picture."""
    img = ui.frame()
    v = ui.frame_ui.view3d_rect
    part = img[int(v.y):int(v.y + v.h), int(v.x):int(v.x + v.w), :3].astype(int)
    return int(((part[..., 2] > 200) & (part[..., 0] < 60) & (part[..., 1] < 60)).sum())


def _blue_object(st) -> int:
    v = objects.create_object(st, "seeded")
    lut.set_colour(st, v, BLUE, merge=False)
    return v


def test_seeds_show_in_3d_in_their_colour_and_accept_hides_them(ui):
    st = ui.state
    v = _blue_object(st)
    assert _blue_in_3d(ui) == 0                     # an empty object: nothing blue yet
    _seed(st, v)
    assert _blue_in_3d(ui) > 20
    job = grow_preview.start(st, factory=StandInGrower)
    assert job.wait(HANG_S) and grow_preview.poll(st)
    assert _blue_in_3d(ui) > 20                     # the preview (and the seeds) in blue
    with_seeds = ui.frame_ui.view3d_pixels().copy()
    assert grow_preview.accept(st)                  # the same labels, the seeds cleared
    ui.frame()
    accepted = ui.frame_ui.view3d_pixels().copy()
    assert not np.array_equal(accepted, with_seeds)          # the seed squares are gone
    ui.frame_ui._key3d = None                                 # a fresh raymarch is the same
    ui.frame()
    assert np.array_equal(ui.frame_ui.view3d_pixels(), accepted)


def test_discard_hides_the_seeds_and_erasing_one_removes_it_from_the_picture(ui):
    st = ui.state
    v = _blue_object(st)
    _seed(st, v)
    assert _blue_in_3d(ui) > 20
    job = grow_preview.start(st, factory=StandInGrower)
    assert job.wait(HANG_S) and grow_preview.poll(st)
    # the preview covers the body in blue; Discard brings the old labels back, seeds hidden
    assert grow_preview.discard(st)
    assert _blue_in_3d(ui) == 0 and st.editor.seeds.any()
    _seed(st, v)                      # painting again shows them again
    assert _blue_in_3d(ui) > 20
    undo_actions.undo(st)                                # that stroke is undone ...
    undo_actions.undo(st)                                # ... and the first: no seeds left
    assert not st.editor.seeds.any()
    assert _blue_in_3d(ui) == 0                     # the old squares were raymarched away


def test_background_seeds_are_white_in_3d(ui):
    st = ui.state
    ui.frame()
    before = ui.frame()
    _seed(st, es.BACKGROUND_SEED)
    after = ui.frame()
    v = ui.frame_ui.view3d_rect
    sl = (slice(int(v.y), int(v.y + v.h)), slice(int(v.x), int(v.x + v.w)))
    white = lambda im: (im[sl][..., :3].min(axis=-1) > 240).sum()   # noqa: E731
    assert white(after) > white(before) + 20


def test_painting_seeds_adds_points_without_a_raymarch_and_erasing_them_redraws(ui):
    st = ui.state
    v = _blue_object(st)
    _seed(st, v)
    ui.frame()
    renders = ui.frame_ui.renders
    _seed(st, v, (36, 20, 40))                      # a second stroke: points added on top
    assert _blue_in_3d(ui) > 40 and ui.frame_ui.renders == renders
    es.editor(st).seed_erase = True
    _seed(st, v)                                    # erase both strokes' spots
    _seed(st, v, (36, 20, 40))
    assert not st.editor.seeds.any()
    assert _blue_in_3d(ui) == 0 and ui.frame_ui.renders > renders


def test_the_3d_points_are_updated_box_by_box_and_equal_a_full_read(ui):
    """Each change re-reads only its box (a full scan of a 512³ layer takes ~0.7 s, every
    frame of a drag); after paint, erase, undo, redo and clear the points are the layer's."""
    from tagcast.viewer.editor import seeds, seeds3d
    from tagcast.viewer.editor import state as es

    st = ui.state
    v = _blue_object(st)

    def same_as_full():
        ui.frame()
        ov = ui.frame_ui.seed_overlay.points
        ijk, vals = seeds3d.seed_voxels(st.editor.seeds)
        got = sorted(zip(map(tuple, ov.voxels[1].tolist()), ov.voxels[2].tolist()))
        assert got == sorted(zip(map(tuple, ijk.tolist()), vals.tolist()))
        assert ov.count == len(ijk)

    _seed(st, v)
    same_as_full()
    _seed(st, 3, (36, 14, 40))                      # overlaps the first: values replaced
    same_as_full()
    es.editor(st).seed_erase = True
    _seed(st, v, (36, 16, 40))
    same_as_full()
    undo_actions.undo(st)
    same_as_full()
    undo_actions.redo(st)
    same_as_full()
    calls = []
    real = seeds3d.seed_voxels
    seeds3d.seed_voxels = lambda seeds, box=None: calls.append(box) or real(seeds, box)
    try:
        es.editor(st).seed_erase = False
        _seed(st, v, (30, 10, 40))
        ui.frame()
    finally:
        seeds3d.seed_voxels = real
    assert calls and all(b is not None for b in calls)   # box reads only, no full scan
    seeds.clear_seeds(st)
    same_as_full()
