"""The Segment editor: its actions on the state (voxels, rows, undo/redo, region uploads) and the
headless panel (clicks and drags in the slice views and the 3D view, the Edit tab's buttons)."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL


import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.model import slices
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import camera, lut, render_settings, scene
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.actions import undo as undo_actions
from tagcast.viewer.editor import (
    grow_preview,
    history,
    islands,
    mouse,
    objects,
    seeds,
    tools,
)
from tagcast.viewer.editor import state as es

from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S


@pytest.fixture
def state(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    s = ViewerState()
    scene.load_scene(s, *synthetic_scene())
    return s


def _file(state):
    return state.labels.original()


def _undo_redo_exact(state, before, after):
    """Undo gives back ``before`` exactly, redo ``after`` — voxels and rows."""
    assert undo_actions.undo(state)
    assert (_file(state) == before[0]).all() and state.object_values() == before[1]
    assert undo_actions.redo(state)
    assert (_file(state) == after[0]).all() and state.object_values() == after[1]


def _snap(state):
    return _file(state).copy(), list(state.object_values())


# ---- brush ---------------------------------------------------------------------------------------
def test_a_stroke_paints_a_disc_in_mm_and_is_one_undo_step(state):
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    es.set_brush(state, radius_mm=4.0)                 # spacing 2, 2, 3 mm
    before = _snap(state)
    n_undo = len(state.history.undo_stack)
    tools.paint_stroke(state, [(40, 10, 20), (40, 14, 20), (40, 18, 20)], plane_axis=2)
    after = _snap(state)
    changed = before[0] != after[0]
    assert len(state.history.undo_stack) == n_undo + 1       # the whole drag is one step
    assert (after[0][changed] == 7).all()
    assert set(np.nonzero(changed)[2]) == {20}               # a disc: one axial plane
    i = np.nonzero(changed)[0]
    assert i.min() == 38 and i.max() == 42                   # ±4 mm = ±2 voxels of 2 mm
    _undo_redo_exact(state, before, after)


def test_paint_a_new_object_then_undo_removes_its_row(state):
    v = objects.create_object(state, "tumour")
    assert v == 8 and state.entry(8).name == "tumour" and 8 in state.object_values()
    tools.set_tool(state, "paint")
    before = _snap(state)
    tools.paint_stroke(state, [(5, 5, 5)])
    assert _file(state)[5, 5, 5] == 8
    after = _snap(state)
    _undo_redo_exact(state, before, after)
    undo_actions.undo(state)
    undo_actions.undo(state)                                      # the creation
    assert 8 not in state.object_values()


def test_masking_rules_and_intensity_range(state):
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    es.set_brush(state, radius_mm=24.0, rule="empty")
    orig = _file(state).copy()
    tools.paint_stroke(state, [(16, 20, 20)], plane_axis=2)   # centre inside the liver box
    now = _file(state)
    assert (now[orig == 3] == 3).all() and ((now == 7) & (orig == 0)).any()
    undo_actions.undo(state)
    es.set_brush(state, rule="over", over=3)
    tools.paint_stroke(state, [(16, 20, 20)], plane_axis=2)
    now = _file(state)
    assert (now[orig == 0] == 0).all() and ((now == 7) & (orig == 3)).any()
    undo_actions.undo(state)
    es.set_brush(state, rule="everywhere", intensity_range=(30, 50))   # body (40), not liver
    tools.paint_stroke(state, [(16, 20, 20)], plane_axis=2)
    now = _file(state)
    painted = (now == 7) & (orig != 7)
    assert painted.any() and (state.volume.data[painted] == 40).all()


def test_erase_only_over_one_object(state):
    tools.set_tool(state, "erase")
    es.set_brush(state, radius_mm=100.0, rule="over", over=7)
    tools.paint_stroke(state, [(32, 30, 24)])
    assert 7 not in set(np.unique(_file(state))) and (_file(state) == 3).any()
    assert 7 in state.object_values()                        # an emptied object keeps its row


def test_bad_editor_input_is_one_line(state):
    with pytest.raises(TagcastError):
        tools.set_tool(state, "lasso")
    with pytest.raises(TagcastError):
        es.set_brush(state, radius_mm=0)
    with pytest.raises(TagcastError):
        es.set_brush(state, intensity_range=(5, 1))
    tools.set_tool(state, "paint")
    state.editor.value = None
    with pytest.raises(TagcastError, match="choose the object"):
        tools.begin_stroke(state)


# ---- region uploads ------------------------------------------------------------------------------
def test_edits_log_their_boxes_and_a_new_id_table_asks_for_a_full_upload(state):
    rev = state.labels_revision
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    es.set_brush(state, radius_mm=2.0)
    tools.paint_stroke(state, [(10, 10, 10)], plane_axis=2)
    boxes = history.regions_since(state, rev)
    assert boxes and all(b[2] == slice(10, 11) for b in boxes)
    rev = state.labels_revision
    objects.delete_object(state, 3)            # 3 goes; its ID stays as a slot: 7's does not move
    assert history.regions_since(state, rev) == [(slice(8, 24), slice(10, 30), slice(10, 38))]
    assert 3 not in state.object_values() and not (_file(state) == 3).any()
    rev = state.labels_revision
    es.set_value(state, 5)                # a value between two IDs: the table is rewritten
    tools.paint_stroke(state, [(30, 30, 30)])
    assert history.regions_since(state, rev) is None


# ---- islands, merge, delete ----------------------------------------------------------------------
def _two_piece_scene(state):
    lab = _file(state).copy()
    lab[40:44, 40:44, 40:44] = 3                   # a second, small piece of the liver
    lab[2, 2, 2] = 3                               # and a single voxel
    from tagcast.model.labels import labels_from_array

    scene.replace_labels(state, labels_from_array(lab, affine=state.volume.affine,
                                                    spacing=state.volume.spacing), state.lut)


def test_split_islands_names_the_pieces_and_undo_restores(state):
    _two_piece_scene(state)
    ed = es.editor(state)
    ed.min_voxels = 2
    before = _snap(state)
    made = islands.split_islands(state, 3)
    assert made == [(8, 64)]
    assert state.entry(8).name == "liver 2" and (_file(state) == 8).sum() == 64
    assert _file(state)[2, 2, 2] == 0
    after = _snap(state)
    _undo_redo_exact(state, before, after)


def test_split_of_a_name_ending_in_a_digit_says_piece(state):
    """A piece of "label 3" was named "label 3 2" (in the Objects list and the status line)."""
    from dataclasses import replace

    _two_piece_scene(state)
    state.lut.entries[3] = replace(state.lut.entries[3], name="label 3")
    es.editor(state).min_voxels = 2
    assert islands.split_islands(state, 3) == [(8, 64)]
    assert state.entry(8).name == "label 3 piece 2"
    assert "8 label 3 piece 2 (64)" in state.status


def test_keep_largest_remove_small_and_click(state):
    _two_piece_scene(state)
    big = int((_file(state) == 3).sum()) - 65
    islands.keep_largest(state, 3)
    assert (_file(state) == 3).sum() == big
    undo_actions.undo(state)
    es.editor(state).min_voxels = 10
    islands.remove_small(state, 3)
    assert (_file(state) == 3).sum() == big + 64
    undo_actions.undo(state)
    es.editor(state).island_click = "remove"
    assert islands.island_click(state, (41, 41, 41))
    assert (_file(state) == 3).sum() == big + 1
    undo_actions.undo(state)
    es.editor(state).island_click = "keep"
    islands.island_click(state, (41, 41, 41))
    assert (_file(state) == 3).sum() == 64


def test_merge_selected_and_delete(state):
    before = _snap(state)
    n = int(np.isin(before[0], [3, 7]).sum())
    objects.merge_objects(state, [3, 7])
    assert state.object_values() == [3] and (_file(state) == 3).sum() == n
    after = _snap(state)
    _undo_redo_exact(state, before, after)
    with pytest.raises(TagcastError, match="two or more"):
        objects.merge_objects(state, [3])


def test_a_merge_moves_the_seeds_too_and_one_undo_puts_back_both(state):
    """Merging 3 into 7 left 3's seeds valued 3, which the next Grow ignored (the merged part's
    seeds were lost to a re-grow); they now grow 7, and one Ctrl+Z puts back voxels and seeds."""
    _seed(state, 3, (16, 20, 20))
    _seed(state, 7, (30, 30, 24))
    ed = es.editor(state)
    lab0, seeds0, steps = _file(state).copy(), ed.seeds.copy(), len(state.history.undo_stack)
    objects.merge_objects(state, [3, 7], into=7)
    lab1, seeds1 = _file(state).copy(), ed.seeds.copy()
    assert (seeds1[seeds0 == 3] == 7).all() and (seeds1[seeds0 != 3] == seeds0[seeds0 != 3]).all()
    grow_seeds, _, _ = grow_preview.grow_inputs(state)
    assert ((grow_seeds == 7) == np.isin(seeds0, [3, 7])).all()   # every seed grows the kept one
    assert len(state.history.undo_stack) == steps + 1                # one step
    assert undo_actions.undo(state)
    assert (_file(state) == lab0).all() and (ed.seeds == seeds0).all()
    assert state.object_values() == [3, 7]
    assert undo_actions.redo(state)
    assert (_file(state) == lab1).all() and (ed.seeds == seeds1).all()
    assert undo_actions.undo(state) and undo_actions.undo(state)     # the 7 stroke, then the 3 one
    assert (ed.seeds == np.where(seeds0 == 3, seeds0, 0)).all()


def test_undo_all_then_redo_all_across_every_tool(state):
    _two_piece_scene(state)
    snaps = [_snap(state)]
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    tools.paint_stroke(state, [(20, 20, 5), (25, 20, 5)], plane_axis=2)
    snaps.append(_snap(state))
    tools.set_tool(state, "erase")
    tools.paint_stroke(state, [(16, 20, 20)])
    snaps.append(_snap(state))
    objects.create_object(state)
    snaps.append(_snap(state))
    es.editor(state).min_voxels = 2
    assert islands.split_islands(state, 3) == [(9, 64)]
    snaps.append(_snap(state))
    objects.merge_objects(state, [7, 9])
    snaps.append(_snap(state))
    objects.delete_object(state, 8)
    snaps.append(_snap(state))
    for want in reversed(snaps[:-1]):
        assert undo_actions.undo(state)
        assert (_file(state) == want[0]).all() and state.object_values() == want[1]
    for want in snaps[1:]:
        assert undo_actions.redo(state)
        assert (_file(state) == want[0]).all() and state.object_values() == want[1]


def test_region_steps_count_in_the_history_bytes(state):
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    n0 = state.history.nbytes()
    tools.paint_stroke(state, [(10, 10, 10)])
    assert state.history.nbytes() > n0


# ---- 3D pick ---------------------------------------------------------------------------------------
def test_the_3d_ray_finds_the_first_visible_voxel(state):
    camera.set_view(state, "anterior")
    w, h = 400, 300
    # the centre of the view looks at the volume's centre: the ray meets the body-free box?
    hit = mouse.pick_voxel_3d(state, w / 2, h / 2, w, h)
    assert hit is None or _file(state)[hit] != 0
    lab = _file(state)
    centre = np.argwhere(lab == 7).mean(axis=0)
    world = state.volume.affine @ np.append(centre, 1)
    x, y = slices_actions.project(state, world[:3], w, h)
    hit = mouse.pick_voxel_3d(state, x, y, w, h)
    assert hit is not None and lab[hit] == 7
    lut.set_visible(state, 7, False)           # hidden objects are not hit
    hit = mouse.pick_voxel_3d(state, x, y, w, h)
    assert hit is None or lab[hit] != 7


# ---- seeds and grow preview ----------------------------------------------------------------------
class StandInGrower:
    """A stand-in for SeedGrower: each seeded object takes the voxels nearest its seeds within
    the body (a nearest-seed fill), background seeds give 0; counts its calls."""

    instances = 0

    def __init__(self, image, *, spacing=None, mask=None):
        StandInGrower.instances += 1
        self.image = image
        self.calls = 0
        self.gate = None

    def grow(self, seeds, *, background=None, labels=None, progress=None, cancel=None):
        from scipy import ndimage as ndi

        self.calls += 1
        if self.gate is not None:
            while not self.gate.wait(0.01):
                if cancel is not None and cancel():
                    raise grow_preview_cancelled()
        progress and progress(0.5)
        _, idx = ndi.distance_transform_edt(seeds == 0, return_indices=True)
        out = seeds[tuple(idx)].astype(np.int64)
        if background is not None:
            out[out == background] = 0
        out[self.image < 0] = 0
        if labels is not None:  # voxels of objects without seeds keep their label
            seeded = [v for v in np.unique(seeds) if v not in (0, background)]
            keep = (labels != 0) & ~np.isin(labels, seeded)
            out[keep] = labels[keep]
        return out


def grow_preview_cancelled():
    class Cancelled(Exception):
        pass

    return Cancelled()


def _seed(state, value, ijk):
    tools.set_tool(state, "seeds")
    seeds.set_seed_value(state, value)
    es.set_brush(state, radius_mm=2.0)
    tools.paint_stroke(state, [ijk], plane_axis=2)


def test_seeds_are_a_layer_of_their_own_and_undoable(state):
    before = _snap(state)
    _seed(state, 7, (30, 30, 24))
    ed = es.editor(state)
    assert (ed.seeds == 7).sum() > 0 and (_file(state) == before[0]).all()
    undo_actions.undo(state)
    assert not ed.seeds.any()
    undo_actions.redo(state)
    assert ed.seeds.any()
    img = slices_actions.slice_image(state, "axial")
    state.cursor = np.array([30, 30, 24])
    img = seeds.decorate_slice(state, "axial", slices_actions.slice_image(state, "axial"))
    r, c = slices.voxel_to_slice("axial", (30, 30, 24), state.labels.ids.shape)
    assert tuple(img[r, c, :3]) == (0, 255, 0)              # the seed in its object's colour


def _grow_and_wait(state, **kw):
    job = grow_preview.start(state, factory=StandInGrower, **kw)
    assert job.wait(HANG_S)
    assert grow_preview.poll(state)


def test_grow_preview_then_accept_is_one_undo_step(state):
    base = _snap(state)
    _seed(state, 7, (30, 30, 24))
    _seed(state, es.BACKGROUND_SEED, (24, 24, 44))
    _grow_and_wait(state)
    assert grow_preview.active(state)
    grown = _file(state)
    assert (grown == 7).sum() > (base[0] == 7).sum()       # the preview is what the views show
    assert (grown[base[0] == 3] == 3).all()                 # unseeded objects keep their voxels
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    with pytest.raises(TagcastError, match="grow preview"):
        tools.paint_stroke(state, [(1, 1, 1)])
    es.editor(state).tool = "seeds"
    assert grow_preview.accept(state)
    ed = es.editor(state)
    assert not grow_preview.active(state)
    assert (ed.seeds == 7).any() and (ed.seeds == es.BACKGROUND_SEED).any()  # the layer stays
    assert (_file(state) == grown).all()
    undo_actions.undo(state)
    assert (_file(state) == base[0]).all()
    undo_actions.redo(state)
    assert (_file(state) == grown).all()


class RecordingGrower(StandInGrower):
    """The stand-in grower, keeping the seed array each grow was given."""

    def grow(self, seeds, **kw):
        self.seen = seeds.copy()
        return super().grow(seeds, **kw)


def test_seeds_survive_accept_and_the_next_object_competes_with_all_of_them(state):
    _seed(state, 7, (30, 30, 24))
    _seed(state, es.BACKGROUND_SEED, (24, 24, 44))
    job = grow_preview.start(state, factory=RecordingGrower)
    assert job.wait(HANG_S) and grow_preview.poll(state)
    assert grow_preview.accept(state)
    accepted = _file(state).copy()
    new = objects.create_object(state, "next")
    assert es.editor(state).seed_value == new          # New object is the seeds' target
    _seed(state, new, (16, 20, 20))
    job = grow_preview.start(state, factory=RecordingGrower)
    assert job.wait(HANG_S) and grow_preview.poll(state)
    seen = es.editor(state).grower.seen
    values = set(np.unique(seen).tolist())
    assert new in values and 7 not in values            # the accepted object is not re-grown
    assert len(values - {0, new}) == 1                  # ... but the old background seeds compete
    grown = _file(state)
    assert (grown[accepted == 7] == 7).all()            # and it keeps every voxel it had
    assert (grown == new).any()


def test_a_grow_with_nothing_new_says_why(state):
    with pytest.raises(TagcastError, match="nothing to grow"):
        grow_preview.start(state, factory=StandInGrower)
    _seed(state, 7, (30, 30, 24))
    _grow_and_wait(state)
    assert grow_preview.accept(state)
    with pytest.raises(TagcastError, match="nothing new to grow"):
        grow_preview.start(state, factory=StandInGrower)
    _seed(state, 7, (28, 30, 24))                      # a correction stroke: it re-grows
    _grow_and_wait(state)
    assert grow_preview.active(state)


def test_discard_brings_the_labels_back_and_keeps_the_seeds(state):
    base = _snap(state)
    _seed(state, 7, (30, 30, 24))
    _grow_and_wait(state)
    assert grow_preview.discard(state)
    assert (_file(state) == base[0]).all() and es.editor(state).seeds.any()


def test_regrow_reuses_the_grower_and_grows_from_the_labels_before_the_preview(state):
    StandInGrower.instances = 0
    _seed(state, 7, (30, 30, 24))
    _grow_and_wait(state)
    _seed(state, 3, (16, 20, 20))
    _grow_and_wait(state)
    assert StandInGrower.instances == 1 and es.editor(state).grower.calls == 2
    assert grow_preview.active(state)


def test_cancel_a_running_grow(state):
    _seed(state, 7, (30, 30, 24))
    StandInGrower.instances = 0
    job = grow_preview.start(state, factory=StandInGrower)
    job.cancel()
    assert job.wait(HANG_S)
    assert not grow_preview.poll(state) and not grow_preview.active(state)


def test_grow_needs_object_seeds(state):
    with pytest.raises(TagcastError, match="paint seeds"):
        grow_preview.start(state, factory=StandInGrower)


def test_the_real_seed_grower_grows_the_ball(state):
    base = _snap(state)
    lab = base[0]
    _seed(state, 7, (32, 30, 24))
    _seed(state, 3, (16, 20, 20))
    _seed(state, es.BACKGROUND_SEED, (24, 40, 10))
    job = grow_preview.start(state)
    assert job.wait(HANG_S), "grow did not finish"
    assert grow_preview.poll(state), job.error
    grown = _file(state)
    ball = lab == 7
    dice = 2 * ((grown == 7) & ball).sum() / ((grown == 7).sum() + ball.sum())
    assert dice > 0.8


# ---- the headless panel -----------------------------------------------------------------------------
SIZE = (900, 620)


@pytest.fixture
def ui(gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    from tagcast.viewer.headless_ui import HeadlessUI

    st = ViewerState()
    scene.load_scene(st, *synthetic_scene())
    render_settings.set_setting(st, shading=False)
    h = HeadlessUI(st, SIZE, ctx=gl_ctx)
    h.frame_ui.panel.tab = "Edit"
    h.frame()
    h.frame_ui.panel.tabs["Edit"].grower_factory = StandInGrower
    yield h
    h.release()


def _open_edit(ui):
    ui.frame_ui.panel.tab = "Edit"
    ui.frame()


def _slice_xy(ui, view, ijk):
    """Window position of voxel ``ijk`` in a slice view (the plane must pass through it)."""
    r = ui.frame_ui.slice_rects[view]
    shape = ui.state.labels.ids.shape
    row, col = slices.voxel_to_slice(view, ijk, shape)
    rows, cols = slices.shape_of(shape, view)
    return r.x + (col + 0.5) / cols * r.w, r.y + (row + 0.5) / rows * r.h


def test_the_edit_tab_is_after_segment(ui):
    from tagcast.viewer.panel import TABS

    assert TABS.index("Edit") == TABS.index("Segment") + 1
    ui.frame()
    for name in ("edit:tool:paint", "edit:new", "edit:radius", "edit:grow", "edit:split"):
        assert name in ui.frame_ui.panel.rects


def test_clicking_paint_then_dragging_in_the_axial_view_paints_and_ctrl_z_undoes(ui):
    st = ui.state
    ui.state.cursor = np.array([24, 24, 20])
    ui.click_widget("edit:tool:paint")
    assert st.editor.tool == "paint"
    es.set_value(st, 7)
    before = _file(st).copy()
    uploads = dict(ui.frame_ui.renderer.upload_counts.get("ids", {}))
    x0, y0 = _slice_xy(ui, "axial", (40, 8, 20))
    x1, y1 = _slice_xy(ui, "axial", (40, 20, 20))
    ui.drag(x0, y0, x1, y1, steps=6)
    ui.frame()
    now = _file(st)
    painted = (now == 7) & (before != 7)
    assert painted.sum() > 20 and set(np.nonzero(painted)[2]) == {20}
    assert len(st.history.undo_stack) == 1
    # only the stroke's boxes went to the GPU, not the whole ID volume
    sent = ui.frame_ui.renderer.upload_counts["ids"]["bytes"] - uploads.get("bytes", 0)
    assert 0 < sent < before.size // 4
    # the slice picture shows the green stroke
    img = ui.frame()
    x, y = _slice_xy(ui, "axial", (40, 14, 20))
    assert img[int(y), int(x), 1] > 120 and img[int(y), int(x), 0] < 120
    ui.key("z", ctrl=True)
    assert (_file(st) == before).all()


def test_key_b_paints_and_n_gives_the_left_drag_back_to_the_camera(ui):
    st = ui.state
    ui.key("b")
    assert st.editor.tool == "paint"
    ui.key("right_bracket")
    assert st.editor.radius_mm == pytest.approx(5.0 * 1.25)
    ui.key("n")
    az = st.camera.azimuth
    v = ui.frame_ui.view3d_rect
    ui.drag(v.x + v.w / 2, v.y + v.h / 2, v.x + v.w / 2 + 60, v.y + v.h / 2)
    assert st.camera.azimuth != az and not st.history.undo_stack


def test_a_3d_click_paints_a_sphere_on_the_surface(ui):
    st = ui.state
    ui.click_widget("edit:new")
    new = st.editor.value
    ui.click_widget("edit:tool:paint")
    az = st.camera.azimuth
    lab = _file(st)
    centre = np.argwhere(lab == 7).mean(axis=0)
    v = ui.frame_ui.view3d_rect
    world = st.volume.affine @ np.append(centre, 1)
    x, y = slices_actions.project(st, world[:3], v.w, v.h)
    ui.click(v.x + x, v.y + y)
    now = _file(st)
    sphere = now == new
    assert sphere.sum() > 10 and st.camera.azimuth == az      # painted, did not orbit
    k = np.nonzero(sphere)[2]
    assert len(set(k)) > 1                                     # a sphere, not a disc
    ui.frame()
    assert _share_colour(ui.frame_ui.view3d_pixels(), st.entry(new).rgba) > 0


def _share_colour(img, rgba, tol=40):
    rgb = np.array([int(c * 255) for c in rgba[:3]])
    d = np.abs(img[..., :3].astype(int) - rgb).max(axis=-1)
    return float((d <= tol).mean())


def test_seeds_grow_accept_through_the_panel(ui):
    st = ui.state
    base = _file(st).copy()
    st.cursor = np.array([30, 30, 24])
    ui.click_widget("edit:tool:seeds")
    seeds.set_seed_value(st, 7)
    x, y = _slice_xy(ui, "axial", (30, 30, 24))
    ui.click(x, y)
    assert st.editor.seeds.any()
    ui.click_widget("edit:grow")
    st.editor.job.wait(HANG_S)
    ui.frame()
    assert grow_preview.active(st)
    ui.click_widget("edit:accept")
    assert not grow_preview.active(st) and (_file(st) == 7).sum() > (base == 7).sum()
    ui.key("z", ctrl=True)
    assert (_file(st) == base).all()


def test_islands_buttons_through_the_panel(ui):
    st = ui.state
    _two_piece_scene(st)
    es.set_value(st, 3)
    st.editor.min_voxels = 10
    n = (_file(st) == 3).sum()
    ui.click_widget("edit:remove_small")
    assert (_file(st) == 3).sum() == n - 1
    ui.click_widget("edit:split")
    assert 8 in st.object_values() and st.entry(8).name == "liver 2"
    ui.click_widget("undo")
    ui.click_widget("undo")
    assert (_file(st) == 3).sum() == n


def test_a_paint_error_is_a_popup_not_a_crash(ui):
    st = ui.state
    ui.click_widget("edit:tool:paint")
    st.editor.value = None
    st.cursor = np.array([24, 24, 20])
    x, y = _slice_xy(ui, "axial", (24, 24, 20))
    ui.click(x, y)
    assert st.error and "choose the object" in st.error


def test_big_islands_run_in_the_background_and_cancel(state):
    _two_piece_scene(state)
    es.editor(state).min_voxels = 2
    before = _snap(state)
    job = islands.split_islands(state, 3, background=True)
    assert job.wait(HANG_S)
    assert islands.poll_islands(state)
    assert state.entry(8).name == "liver 2" and (_file(state) == 8).sum() == 64
    undo_actions.undo(state)
    assert (_file(state) == before[0]).all()
    job = islands.keep_largest(state, 3, background=True)
    job.cancel()
    job.wait(HANG_S)
    assert not islands.poll_islands(state) and (_file(state) == before[0]).all()
    # an edit while it runs: the result is dropped, not applied to other labels
    job = islands.keep_largest(state, 3, background=True)
    job.wait(HANG_S)
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    tools.paint_stroke(state, [(47, 0, 0)])
    assert not islands.poll_islands(state) and "dropped" in state.status
    assert (_file(state) == 3).sum() == (before[0] == 3).sum()


def test_a_new_volume_clears_the_seed_layer(state):
    _seed(state, 7, (30, 30, 24))
    assert es.editor(state).seeds is not None
    scene.load_scene(state, *synthetic_scene())
    assert es.editor(state).seeds is None and not grow_preview.active(state)


def test_editor_bench_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, str(repo / "benchmarks" / "editor_bench.py"), "--n", "48"],
                         check=False, capture_output=True, text=True, timeout=HANG_S, cwd=repo)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "stroke, 20 dabs r=5 mm" in out.stdout and "undo memory of the stroke" in out.stdout


def test_the_brush_outline_follows_the_mouse_over_a_slice_view(ui):
    st = ui.state
    ui.click_widget("edit:tool:erase")
    es.set_brush(st, radius_mm=20.0)
    x, y = _slice_xy(ui, "axial", (24, 24, int(st.cursor[2])))
    ui.mouse(x, y)
    ui.frame()
    img = ui.frame()
    r = ui.frame_ui.slice_rects["axial"]
    px = 20.0 / 2.0 * r.w / 48                     # 20 mm at 2 mm voxels, in window pixels
    ring = img[int(y), int(x + px) - 2:int(x + px) + 3, :3]
    assert (ring.min(axis=1) > 230).any()            # the white outline at the radius
    assert es.editor(st).tool == "erase" and not st.history.undo_stack


def test_every_grow_method_and_grow_over_other_objects(state):
    names, default = grow_preview.methods()
    assert default in names and len(names) >= 2
    _seed(state, 7, (32, 30, 24))
    _seed(state, es.BACKGROUND_SEED, (24, 40, 10))
    base = _file(state).copy()
    for name in names:
        es.editor(state).grow_method = name
        job = grow_preview.start(state)
        assert job.wait(HANG_S) and grow_preview.poll(state), job.error
        assert type(es.editor(state).grower).__name__ == "SeedGrower"
        assert (_file(state)[base == 3] == 3).all()           # the liver has no seeds: kept
    es.editor(state).grow_overwrite = True
    job = grow_preview.start(state)
    assert job.wait(HANG_S) and grow_preview.poll(state), job.error
    assert not (_file(state)[base == 3] == 3).all()           # now the seeds may take it


def test_brush_and_islands_switches_through_the_panel(ui):
    st = ui.state
    ui.click_widget("edit:range")
    lo, hi = st.editor.intensity_range
    assert (lo, hi) == (st.level - st.window / 2, st.level + st.window / 2)
    ui.click_widget("edit:range")
    assert st.editor.intensity_range is None
    ui.click_widget("edit:conn26")
    assert st.editor.connectivity == 26
    ui.click_widget("edit:click_remove")
    assert st.editor.island_click == "remove"


def test_the_islands_tool_removes_the_piece_under_a_slice_click(ui):
    st = ui.state
    _two_piece_scene(st)
    ui.click_widget("edit:tool:islands")
    ui.click_widget("edit:click_remove")
    st.cursor = np.array([41, 41, 41])
    ui.frame()
    n = (_file(st) == 3).sum()
    x, y = _slice_xy(ui, "axial", (41, 41, 41))
    ui.click(x, y)
    assert (_file(st) == 3).sum() == n - 64 and _file(st)[41, 41, 41] == 0
    ui.key("z", ctrl=True)
    assert (_file(st) == 3).sum() == n


def test_the_3d_ray_respects_the_clip_box(state):
    camera.set_view(state, "anterior")
    w, h = 400, 300
    lab = _file(state)
    centre = np.argwhere(lab == 7).mean(axis=0)
    world = state.volume.affine @ np.append(centre, 1)
    x, y = slices_actions.project(state, world[:3], w, h)
    first = mouse.pick_voxel_3d(state, x, y, w, h)
    # cut the volume at the ball's centre along the viewing axis: the hit moves behind the cut
    axis = int(np.argmax(np.abs(np.asarray(first) - centre)))
    lo = [0.0, 0.0, 0.0]
    hi = [1.0, 1.0, 1.0]
    cut = (centre[axis] + 0.5) / lab.shape[axis]
    if first[axis] < centre[axis]:
        lo[axis] = cut
    else:
        hi[axis] = cut
    render_settings.set_setting(state, clip_min=tuple(lo), clip_max=tuple(hi))
    second = mouse.pick_voxel_3d(state, x, y, w, h)
    assert second is not None and lab[second] == 7
    assert abs(second[axis] - centre[axis]) < abs(first[axis] - centre[axis])


def test_erase_seeds_through_the_panel(ui):
    st = ui.state
    st.cursor = np.array([30, 30, 24])
    ui.click_widget("edit:tool:seeds")
    seeds.set_seed_value(st, 7)
    x, y = _slice_xy(ui, "axial", (30, 30, 24))
    ui.click(x, y)
    n = int((st.editor.seeds != 0).sum())
    assert n > 0
    ui.click_widget("edit:seed_erase")
    assert st.editor.seed_erase
    ui.click(x, y)
    assert not st.editor.seeds.any()
    ui.key("z", ctrl=True)
    assert int((st.editor.seeds != 0).sum()) == n


def test_undo_during_a_preview_ends_it_and_accept_uploads_nothing(state):
    base = _snap(state)
    tools.set_tool(state, "paint")
    es.set_value(state, 7)
    tools.paint_stroke(state, [(2, 2, 2)])
    painted = _snap(state)
    _seed(state, 7, (30, 30, 24))
    _grow_and_wait(state)
    rev = state.labels_revision
    assert grow_preview.accept(state) and state.labels_revision == rev
    undo_actions.undo(state)                                   # the grow
    assert (_file(state) == painted[0]).all() and es.editor(state).seeds.any()  # seeds stay
    _seed(state, 7, (26, 30, 24))          # one more stroke (the first one is still there)
    _grow_and_wait(state)
    seeds_rev = es.editor(state).seeds_revision
    undo_actions.undo(state)               # the seed stroke: the preview stays (live mode re-grows)
    assert grow_preview.active(state) and es.editor(state).seeds_revision != seeds_rev
    undo_actions.undo(state)               # the first seed stroke (from before the accepted grow)
    assert grow_preview.active(state)
    undo_actions.undo(state)               # the paint stroke: a label undo ends the preview first
    assert not grow_preview.active(state) and (_file(state) == base[0]).all()


def test_the_seeds_follow_the_chosen_object_until_another_is_chosen_for_them(state):
    v = objects.create_object(state, "new")
    assert es.editor(state).seed_value == v
    es.set_value(state, 3)
    assert es.editor(state).seed_value == 3
    seeds.set_seed_value(state, es.BACKGROUND_SEED)
    es.set_value(state, 7)
    assert es.editor(state).seed_value == es.BACKGROUND_SEED


def test_the_256th_object_widens_the_ids_and_undo_is_exact(state):
    from tagcast.model.labels import labels_from_array

    lab = np.zeros((48, 48, 48), np.uint16)
    flat = lab.reshape(-1)
    flat[: 255 * 10] = np.repeat(np.arange(1, 256), 10)          # 255 objects of 10 voxels
    scene.replace_labels(state, labels_from_array(lab, affine=state.volume.affine,
                                                    spacing=state.volume.spacing))
    assert state.labels.ids.dtype == np.uint8
    before = _snap(state)
    v = objects.create_object(state)
    assert v == 256
    tools.set_tool(state, "paint")
    tools.paint_stroke(state, [(40, 40, 40)])
    assert state.labels.ids.dtype == np.uint16 and _file(state)[40, 40, 40] == 256
    after = _snap(state)
    undo_actions.undo(state)
    undo_actions.undo(state)
    assert (_file(state) == before[0]).all() and state.object_values() == before[1]
    undo_actions.redo(state)
    undo_actions.redo(state)
    assert (_file(state) == after[0]).all() and state.object_values() == after[1]


def test_widening_the_ids_in_the_headless_ui_draws_the_new_object(ui):
    from tagcast.model.labels import labels_from_array

    st = ui.state
    lab = st.labels.original().astype(np.uint16)
    flat = lab.reshape(-1)
    flat[:253] = np.arange(10, 263)                               # 253 more: 255 objects
    scene.replace_labels(st, labels_from_array(lab, affine=st.volume.affine,
                                                 spacing=st.volume.spacing), st.lut)
    ui.frame()
    assert st.labels.ids.dtype == np.uint8 and len(st.labels.values) == 256
    v = objects.create_object(st)
    lut.set_colour(st, v, (0.0, 0.0, 1.0), merge=False)
    centre = np.argwhere(_file(st) == 7).mean(axis=0).astype(int)
    tools.set_tool(st, "paint")
    es.set_brush(st, radius_mm=30.0)
    tools.paint_stroke(st, [tuple(centre)])
    assert st.labels.ids.dtype == np.uint16
    ui.frame()
    assert _share_colour(ui.frame_ui.view3d_pixels(), (0.0, 0.0, 1.0, 1.0)) > 0.005
