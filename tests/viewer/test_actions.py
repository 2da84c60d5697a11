"""User actions on the viewer state, checked on what the user sees (slice pixels, table rows)."""

import numpy as np
import pytest
from tagcast.errors import TagcastError
from tagcast.model import slices
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.lut_files import load_lut_arg, preset_lut
from tagcast.model.state import ViewerState
from tagcast.model.volume import Volume
from tagcast.viewer.actions import camera, keys, popup, render_settings, selection
from tagcast.viewer.actions import files as files_actions
from tagcast.viewer.actions import lut as lut_actions
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.actions import slices as slices_actions
from tagcast.viewer.actions import undo as undo_actions

from tests.viewer.opening import open_file


def synthetic_scene(n=48):
    """A 48³ CT-like scene: a box (label 3, 'liver') and a ball (label 7, 'lesion') in a body."""
    i, j, k = np.meshgrid(*[np.arange(n)] * 3, indexing="ij")
    data = np.full((n, n, n), -1000, np.int16)
    body = (i - n / 2) ** 2 + (j - n / 2) ** 2 < (0.45 * n) ** 2
    data[body] = 40
    lab = np.zeros((n, n, n), np.uint8)
    lab[8:24, 10:30, 10:38] = 3
    ball = (i - 32) ** 2 + (j - 30) ** 2 + (k - 24) ** 2 < 8 ** 2
    lab[ball] = 7
    data[lab == 3] = 60
    data[lab == 7] = 120
    affine = np.diag([2.0, 2.0, 3.0, 1.0])
    vol = Volume(data, (2.0, 2.0, 3.0), affine, metadata={"units": "HU"})
    labels = labels_from_array(lab, affine=affine, spacing=(2.0, 2.0, 3.0))
    lut = LookupTable.for_values(labels.values, {3: "liver", 7: "lesion"})
    lut.update(3, rgba=(1.0, 0.0, 0.0, 1.0))
    lut.update(7, rgba=(0.0, 1.0, 0.0, 1.0))
    return vol, labels, lut


@pytest.fixture
def state(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    s = ViewerState()
    scene_actions.load_scene(s, *synthetic_scene())
    slices_actions.set_overlay(s, alpha=1.0)
    s.show_crosshair = False
    return s


def _has_colour(img, rgb):
    return bool(np.any(np.all(img[..., :3] == rgb, axis=-1)))


def _axial_through(state, value):
    """Move the crosshair into an object and return the axial slice picture."""
    ijk = np.argwhere(state.labels.original() == value)[0]
    slices_actions.set_cursor(state, ijk)
    return slices_actions.slice_image(state, "axial")


def test_load_scene_frames_and_centres(state):
    assert state.cursor.tolist() == [24, 24, 24]
    assert state.window == 400 and state.level == 40       # CT: soft-tissue window
    assert state.object_values() == [3, 7]
    assert not state.history.can_undo


def test_hiding_an_object_removes_its_colour_and_undo_brings_it_back(state):
    assert _has_colour(_axial_through(state, 7), (0, 255, 0))
    lut_actions.set_visible(state, 7, False)
    assert not _has_colour(slices_actions.slice_image(state, "axial"), (0, 255, 0))
    assert undo_actions.undo(state)
    assert _has_colour(slices_actions.slice_image(state, "axial"), (0, 255, 0))
    assert undo_actions.redo(state)
    assert not _has_colour(slices_actions.slice_image(state, "axial"), (0, 255, 0))


def test_changing_a_colour_shows_the_new_colour(state):
    _axial_through(state, 3)
    lut_actions.set_colour(state, 3, (0.0, 0.0, 1.0))
    img = slices_actions.slice_image(state, "axial")
    assert _has_colour(img, (0, 0, 255)) and not _has_colour(img, (255, 0, 0))
    assert state.lut.entry(3).rgba == (0.0, 0.0, 1.0, 1.0)


def test_a_colour_drag_is_one_undo_step(state):
    for g in np.linspace(0.1, 0.9, 5):
        lut_actions.set_colour(state, 3, (1.0, g, 0.0))
    lut_actions.seal(state)
    lut_actions.set_opacity(state, 3, 0.5)
    assert len(state.history.undo_stack) == 2
    undo_actions.undo(state)
    undo_actions.undo(state)
    assert state.lut.entry(3).rgba == (1.0, 0.0, 0.0, 1.0)
    assert not undo_actions.undo(state)


def test_noop_edits_leave_no_undo_step(state):
    lut_actions.set_visible(state, 3, True)
    assert not state.history.can_undo


def test_solo_and_bulk_focus(state):
    lut_actions.solo(state, 7)
    assert [state.lut.entry(v).visible for v in (3, 7)] == [False, True]
    lut_actions.solo(state, 7)                       # solo again: everyone back
    assert [state.lut.entry(v).visible for v in (3, 7)] == [True, True]
    lut_actions.focus_none(state)
    assert not any(state.lut.entry(v).visible for v in (3, 7))
    lut_actions.focus_invert(state)
    assert all(state.lut.entry(v).visible for v in (3, 7))
    lut_actions.set_filter(state, "LIV")
    lut_actions.focus_none(state)                    # only the filtered row
    assert [state.lut.entry(v).visible for v in (3, 7)] == [False, True]
    assert lut_actions.filtered_values(state) == [3]
    lut_actions.set_filter(state, "7")
    assert lut_actions.filtered_values(state) == [7]


def test_selection_all_none_invert(state):
    selection.select_all(state)
    assert state.selection == {3, 7}
    selection.select(state, 3)
    selection.select_invert(state)
    assert state.selection == {7}
    selection.select(state, 3, add=True)
    assert state.selection == {3, 7}
    selection.select_none(state)
    assert state.selection == set()


def test_rename_and_mode(state):
    lut_actions.rename(state, 7, "tumour")
    lut_actions.set_mode(state, 7, "iso")
    assert state.lut.entry(7).name == "tumour" and state.lut.entry(7).mode == "iso"
    with pytest.raises(TagcastError):
        lut_actions.set_mode(state, 7, "glow")


def test_click_in_a_slice_moves_the_crosshair_and_selects_the_object(state):
    ijk = np.argwhere(state.labels.original() == 7)[0]
    slices_actions.set_cursor(state, ijk)
    r, c = slices.voxel_to_slice("axial", ijk, state.volume.data.shape)
    rows, cols = slices.shape_of(state.volume.data.shape, "axial")
    value = slices_actions.pick_slice(state, "axial", (c + 0.5) / cols, (r + 0.5) / rows)
    assert value == 7 and state.selection == {7}
    assert state.cursor.tolist() == list(ijk)
    assert slices_actions.pick_slice(state, "axial", 0.01, 0.01) is None and state.selection == set()


def test_scroll_moves_one_plane_and_clamps(state):
    slices_actions.scroll_slice(state, "coronal", 3)
    assert state.cursor[1] == 27
    slices_actions.scroll_slice(state, "coronal", 1000)
    assert state.cursor[1] == 47


def test_centre_on_object_moves_camera_target_and_cursor(state):
    camera.centre_on(state, 7)
    assert state.cursor.tolist() == [32, 30, 24]
    assert np.allclose(state.camera.target, [64, 60, 72])


def test_centre_on_a_hollow_object_puts_the_crosshair_on_the_object(state):
    ring = np.zeros((48, 48, 48), np.uint8)
    i, j = np.meshgrid(np.arange(48), np.arange(48), indexing="ij")
    r2 = (i - 24) ** 2 + (j - 24) ** 2
    ring[(r2 > 100) & (r2 < 196), :] = 5                 # a tube: its centroid is in the hole
    scene_actions.replace_labels(state, labels_from_array(ring, affine=state.volume.affine,
                                                    spacing=state.volume.spacing))
    camera.centre_on(state, 5)
    assert state.labels.ids[tuple(state.cursor)] != 0
    assert np.allclose(state.camera.target[:2], [48, 48], atol=1)   # the view centres the tube


def test_a_3d_pick_selects_and_moves_the_slices_to_the_object(state):
    slices_actions.pick_3d(state, 7)
    assert state.selection == {7}
    assert state.labels.original()[tuple(state.cursor)] == 7
    slices_actions.pick_3d(state, None)
    assert state.selection == set()


def test_the_crosshair_projects_to_the_view_centre_when_centred(state):
    camera.centre_on(state, 7)
    x, y = slices_actions.project(state, slices_actions.cursor_world(state), 400, 300)
    assert (x, y) == pytest.approx((200, 150), abs=1.0)


def test_keys_views_reset_undo_and_panel(state):
    keys.key(state, "5")
    assert (state.camera.azimuth, state.camera.elevation) == (180.0, 90.0)
    keys.key(state, "l")
    assert state.camera.azimuth == 90.0
    camera.zoom(state, 3)
    keys.key(state, "home")
    assert state.camera.zoom == 1.0 and state.camera.azimuth == 0.0
    lut_actions.set_visible(state, 3, False)
    keys.key(state, "z", ctrl=True)
    assert state.lut.entry(3).visible
    keys.key(state, "y", ctrl=True)
    assert not state.lut.entry(3).visible
    keys.key(state, "tab")
    assert not state.panel_visible
    keys.key(state, "f12")
    assert state.screenshot_requests == [None]


def test_orbit_turns_and_reduced_resolution_while_dragging(state):
    camera.begin_drag(state)
    camera.orbit(state, 100, 0)
    assert state.camera.azimuth == pytest.approx(-40.0)
    assert state.effective_settings().resolution_scale < 1
    camera.end_drag(state)
    assert state.effective_settings().resolution_scale == 1


def test_replace_labels_is_undoable(state):
    old = state.labels
    new = labels_from_array((state.volume.data > 50).astype(np.uint8) * 9, affine=old.affine,
                            spacing=old.spacing)
    rev = state.labels_revision
    scene_actions.replace_labels(state, new, description="segmentation")
    assert state.object_values() == [9] and state.labels_revision > rev
    undo_actions.undo(state)
    assert state.labels is old and state.object_values() == [3, 7]
    assert state.lut.entry(3).rgba == (1.0, 0.0, 0.0, 1.0)
    undo_actions.redo(state)
    assert state.labels is new


def test_replace_labels_of_another_shape_is_refused(state):
    bad = labels_from_array(np.ones((4, 4, 4), np.uint8), affine=np.eye(4), spacing=(1, 1, 1))
    with pytest.raises(TagcastError, match="shape"):
        scene_actions.replace_labels(state, bad)


def test_ct_presets_set_window_and_context_tf(state):
    render_settings.apply_ct_preset(state, "lung")
    assert (state.window, state.level) == (1500.0, -600.0)
    assert state.settings.context and state.settings.transfer_function[0][0] == -1024.0
    with pytest.raises(TagcastError):
        render_settings.apply_ct_preset(state, "brain")


def test_transfer_function_points_edit(state):
    n = len(state.settings.transfer_function)
    render_settings.add_tf_point(state, 0.0)
    assert len(state.settings.transfer_function) == n + 1
    xs = [p[0] for p in state.settings.transfer_function]
    assert xs == sorted(xs)
    render_settings.remove_tf_point(state, 0)
    assert len(state.settings.transfer_function) == n


def test_bad_setting_is_a_tagcast_error(state):
    with pytest.raises(TagcastError):
        render_settings.set_setting(state, step=0.0)
    render_settings.set_setting(state, step=0.5, mode="membership")
    assert state.settings.step == 0.5


def test_report_turns_file_errors_into_the_popup(state, tmp_path):
    popup.report(state, open_file, tmp_path / "missing.nii.gz", "volume")
    assert state.error and "missing.nii.gz" in state.error
    assert state.volume is not None                       # the old scene stays


def test_2d_image_is_refused():
    img = Volume(np.zeros((8, 8)), (1.0, 1.0), np.eye(4))
    with pytest.raises(TagcastError, match="2D"):
        scene_actions.load_scene(ViewerState(), img)


# ---- files: open, save, drop, recent (real loaders and writers) ------------------------------
@pytest.fixture
def files(tmp_path):
    from tagcast import io
    vol, labels, _ = synthetic_scene()
    io.write_volume(vol, tmp_path / "ct.nii.gz")
    io.write_labels(labels, tmp_path / "seg.nii.gz")
    return tmp_path


def test_open_volume_and_labels_and_recent_files(state, files):
    open_file(state, files / "ct.nii.gz", "volume")
    assert state.labels is None and state.volume.data.shape == (48, 48, 48)
    open_file(state, files / "seg.nii.gz", "labels")
    assert state.object_values() == [3, 7]
    undo_actions.undo(state)                                   # opening labels is undoable
    assert state.labels is None
    assert state.recent[:2] == [str(files / "seg.nii.gz"), str(files / "ct.nii.gz")]


def test_dropping_files_opens_by_kind(state, files):
    open_file(state, files / "ct.nii.gz")        # a new volume
    assert state.labels is None
    open_file(state, files / "seg.nii.gz")       # integer ≥ 0, same grid: its labels
    assert state.object_values() == [3, 7]
    lut_actions.set_colour(state, 7, (0.0, 0.0, 1.0))
    files_actions.save_lut_file(state, files / "mine.json")
    lut_actions.set_colour(state, 7, (1.0, 1.0, 1.0))
    open_file(state, files / "mine.json")        # a LUT
    assert state.lut.entry(7).rgba == (0.0, 0.0, 1.0, 1.0)


def test_save_labels_refuses_to_overwrite_and_errors_become_the_popup(state, files):
    target = files / "out.nii.gz"
    files_actions.save_labels_file(state, target)
    assert target.exists()
    before = target.read_bytes()
    popup.report(state, files_actions.save_labels_file, target)
    assert state.error and "out.nii.gz" in state.error and "overwrite" in state.error
    assert target.read_bytes() == before
    files_actions.save_labels_file(state, target, force=True)
    (files / "bad.nii.gz").write_bytes(b"not a nifti")
    state.error = None
    popup.report(state, open_file, files / "bad.nii.gz")
    assert state.error and "bad.nii.gz" in state.error
    assert state.volume.data.shape == (48, 48, 48)       # still showing the old scene


def test_save_labels_as_a_mask_folder_says_what_it_wrote(state, files):
    files_actions.save_labels_file(state, f"{files / 'masks'}/")
    assert state.status == f"saved masks/ ({len(state.object_values())} masks)"
    assert len(list((files / "masks").glob("*.nii.gz"))) == len(state.object_values())
    files_actions.save_labels_file(state, files / "one.seg.nrrd")
    assert state.status == "saved one.seg.nrrd"


def test_lut_round_trip_in_the_three_formats(state, tmp_path):
    lut_actions.rename(state, 7, "lesionA")      # Slicer tables cannot hold spaces in names
    lut_actions.set_colour(state, 7, (0.2, 0.4, 0.6, 0.8))
    for name in ("t.json", "t.ctbl", "t.label"):
        files_actions.save_lut_file(state, tmp_path / name)
        lut_actions.set_colour(state, 7, (1.0, 1.0, 1.0, 1.0))
        files_actions.load_lut_file(state, tmp_path / name)
        r, g, b, a = state.lut.entry(7).rgba
        assert (round(r * 255), round(g * 255), round(b * 255)) == (51, 102, 153), name
        assert state.lut.entry(7).name == "lesionA"
        undo_actions.undo(state)                               # loading a LUT is one undo step
        assert state.lut.entry(7).rgba == (1.0, 1.0, 1.0, 1.0)
        undo_actions.redo(state)


def test_lut_presets(state):
    files_actions.apply_lut_preset(state, "figure17")
    assert state.lut.entry(3).rgba != (1.0, 0.0, 0.0, 1.0)
    undo_actions.undo(state)
    assert state.lut.entry(3).rgba == (1.0, 0.0, 0.0, 1.0)
    lut = load_lut_arg("totalseg", np.array([0, 5]))
    assert lut.entry(5).name == "liver"
    with pytest.raises(TagcastError):
        preset_lut("rainbow")


def test_real_ct_with_its_labels(totalseg_dir):
    s = ViewerState()
    open_file(s, totalseg_dir / "example_ct_sm.nii.gz", "volume")
    open_file(s, totalseg_dir / "example_seg.nii.gz", "labels")
    assert len(s.object_values()) == 41
    stats = s.object_stats()
    liver = s.labels.compact_of(5)
    assert stats.ml[liver] == pytest.approx(stats.counts[liver] * 27 / 1000)
    img = slices_actions.slice_image(s, "axial")
    assert img.shape == (101, 122, 4)                  # rows = y, cols = x
