"""A busy clinician's walkthrough of the viewer (issue 23): fast wheel scrolling, un-solo,
rulers, quick keys and typing, focus, buttons that stay put, status lines that say what happened,
the 1-based readout, the "3D view only" picture — each clicked, typed or scrolled through the
headless UI (``make_ui`` in conftest.py: the whole viewer drawn into an EGL framebuffer)."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest

from tests.viewer.test_actions import synthetic_scene
from tests.waiting import HANG_S


def _three_objects():
    """The synthetic scene with a third object (9 'rib') beside the liver and the lesion."""
    from tagcast.model.labels import labels_from_array

    vol, labels, lut = synthetic_scene()
    data = labels.original()
    data[30:40, 8:14, 4:10] = 9
    lab = labels_from_array(data, affine=labels.affine, spacing=labels.spacing)
    lut.entries[9] = type(lut.entries[3])(9, "rib", (0.0, 0.0, 1.0, 1.0))
    return vol, lab, lut


def _visible(ui):
    return {v: ui.state.lut.entry(v).visible for v in (3, 7, 9)}


def test_unsolo_brings_back_only_what_was_shown_before_the_solo(make_ui):
    ui = make_ui((1280, 800), scene=_three_objects(), shading=True)
    ui.click_widget("visible:9")                 # hide the rib
    assert _visible(ui) == {3: True, 7: True, 9: False}
    ui.click_widget("solo:3")                    # the liver alone
    assert _visible(ui) == {3: True, 7: False, 9: False}
    ui.click_widget("solo:3")                    # solo again: as before the solo, rib hidden
    assert _visible(ui) == {3: True, 7: True, 9: False}
    ui.click_widget("solo:3")
    ui.click_widget("visible:7")                 # a visibility change after the solo ...
    ui.click_widget("visible:7")
    ui.click_widget("solo:3")                    # ... and the solo memory is not trusted
    assert _visible(ui) == {3: True, 7: True, 9: True}


def test_the_voxel_readout_counts_from_1_like_the_sliders(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Slices")
    ui.state.cursor[:] = (20, 31, 12)
    ui.frame()
    tab = ui.frame_ui.panel.tabs["Slices"]
    assert tab.readout.startswith("voxel (21, 32, 13):")
    assert (tab.plane_numbers["sagittal"], tab.plane_numbers["coronal"],
            tab.plane_numbers["axial"]) == (21, 32, 13)


def test_the_overwrite_refusal_names_the_switch_as_its_checkbox_reads(make_ui, tmp_path):
    from tagcast.viewer.actions import files

    ui = make_ui((1280, 800), shading=True)
    target = tmp_path / "table.json"
    target.write_text("keep me")
    ui.frame_ui.panel.paths["lut"] = str(target)
    ui.click_widget("save_lut")
    assert f"tick '{files.OVERWRITE_LABEL}' (next to the Save button)" in ui.state.error
    assert files.OVERWRITE_LABEL == "overwrite"     # what the checkbox beside Save reads
    ui.click_widget("error_ok")


def test_the_screenshot_window_forgets_saved_after_a_refused_save(make_ui, tmp_path):
    ui = make_ui((1280, 800), shading=True)
    ui.click_widget("screenshot")
    ui.frame()
    windows = ui.frame_ui.panel.windows
    windows.size = [64, 48]
    windows.path = str(tmp_path / "view.png")
    ui.click_widget("shot:save")
    assert windows.last_saved == str(tmp_path / "view.png")
    ui.click_widget("shot:save")                   # exists, overwrite off: refused
    assert "already exists" in ui.state.error
    assert windows.last_saved is None              # no "saved …" beside the refused Save


def _at(ui, view, fu, fv):
    r = ui.frame_ui.slice_rects[view]
    return r.x + fu * r.w, r.y + fv * r.h


def test_a_stray_ruler_click_keeps_the_measurement_and_measurements_can_be_deleted(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Slices")
    ui.click_widget("tool:ruler")
    x0, y = _at(ui, "axial", 0.25, 0.5)
    x1, _ = _at(ui, "axial", 0.75, 0.5)
    ui.drag(x0, y, x1, y, steps=6)
    tools = ui.frame_ui.slice_views
    ruler = tools.ruler
    assert ruler.mm > 20
    ui.click(*_at(ui, "axial", 0.4, 0.3))            # one stray click with the ruler
    assert tools.ruler is ruler and tools.ruler.mm == ruler.mm      # not a "0.0 mm" ruler
    ui.click_widget("measure:delete:ruler")
    ui.frame()
    assert tools.ruler is None and "measure:delete:ruler" not in ui.frame_ui.panel.rects
    ui.click_widget("tool:box")
    ui.drag(*_at(ui, "axial", 0.3, 0.3), *_at(ui, "axial", 0.6, 0.7), steps=6)
    region = tools.region
    assert region.stats.voxels > 50
    ui.click(*_at(ui, "axial", 0.5, 0.5))
    assert tools.region is region
    ui.click_widget("measure:delete:region")
    assert tools.region is None


def test_the_ruler_hint_leaves_the_status_line_with_the_tool(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Slices")
    ui.click_widget("tool:ruler")
    r = ui.frame_ui.view3d_rect
    ui.click(r.x + 3, r.y + 3)                         # the black corner: no surface there
    assert ui.state.status == "ruler: click on an object's surface"
    ui.click_widget("tool:none")
    assert ui.state.status == ""
    ui.frame()
    assert "ruler" not in ui.state.status


def test_fast_wheel_notches_each_move_one_slice(make_ui):
    ui = make_ui((1280, 800), shading=True)
    ui.mouse(*_at(ui, "axial", 0.5, 0.5))
    ui.frame()
    ui.state.cursor[2] = 5                       # axial 6 of 48
    for _ in range(10):                          # 10 notches 10 ms apart: one frame takes them all
        ui.wheel(1)
    ui.frame()
    assert ui.state.cursor[2] == 15              # axial 16 (was 6 -> 7: one slice per frame)
    for _ in range(40):
        ui.wheel(-1)
    ui.frame()
    assert ui.state.cursor[2] == 0               # 40 fast notches from 16 stop at 1, not 6
    for _ in range(3):                           # a touchpad's fractions add up to whole slices
        ui.wheel(0.5)
        ui.frame()
    assert ui.state.cursor[2] == 1


def test_27_quick_view_keys_are_all_handled_in_the_next_frame(make_ui):
    from tagcast.viewer.actions import keys as keys_actions

    ui = make_ui((1280, 800), shading=True)
    ui.mouse(*(lambda r: (r.x + r.w / 2, r.y + r.h / 2))(ui.frame_ui.view3d_rect))
    ui.frame()
    seen = []
    real = keys_actions.set_view

    def counting(state, name):
        seen.append(name)
        real(state, name)

    keys_actions.set_view = counting
    try:
        typed = ("123456" * 5)[:27]
        for ch in typed:                          # down and up, before any frame is drawn
            ui.key_event(f"_{ch}", True)
            ui.key_event(f"_{ch}", False)
        ui.frame()
    finally:
        keys_actions.set_view = real
    assert len(seen) == 27                        # all of them in one frame (was 1 a frame)
    assert seen[-1] == keys_actions.KEY_VIEWS[typed[-1]]


def _filter_field(ui):
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["filter"]
    ui.click((x0 + x1) / 2, (y0 + y1) / 2)


def test_36_typed_characters_arrive_in_one_frame(make_ui):
    ui = make_ui((1280, 800), shading=True)
    _filter_field(ui)
    text = "abcdefghijklmnopqrstuvwxyz0123456789"
    ui.type_text(text, keys=True)                 # a↓ 'a' a↑ b↓ 'b' b↑ … as a window sends them
    frames = 0
    while ui.state.filter_text != text and frames < 60:
        ui.frame()
        frames += 1
    assert ui.state.filter_text == text
    assert frames <= 2                            # 36 frames before (one character a frame)


def test_a_rolled_quick_ctrl_a_selects_all(make_ui):
    ui = make_ui((1280, 800), shading=True)
    _filter_field(ui)
    ui.type_text("kidney")
    ui.frame()
    ui.key_event("left_ctrl", True)
    ui.frame()                                    # Ctrl went down in the frame before
    ui.key_event("a", True)
    ui.key_event("left_ctrl", False)              # released before A, both in one frame
    ui.key_event("a", False)
    for _ in range(3):
        ui.frame()
    ui.type_text("x")
    ui.frame()
    ui.frame()
    assert ui.state.filter_text == "x"            # was "kidneyx": the A came without Ctrl


def test_view_keys_over_the_3d_view_leave_the_text_field(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="File")
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["volume_path"]
    ui.click((x0 + x1) / 2, (y0 + y1) / 2)
    ui.type_text("/data/ct.nii.gz", keys=True)
    ui.frame()
    ui.frame()
    assert ui.frame_ui.panel.paths["volume"] == "/data/ct.nii.gz"
    r = ui.frame_ui.view3d_rect
    ui.mouse(r.x + r.w / 2, r.y + r.h / 2)        # the user moves to the 3D view ...
    ui.frame()
    azimuth = ui.state.camera.azimuth
    ui.type_text("3", keys=True)                  # ... and presses 3: the left view
    ui.frame()
    ui.frame()
    assert ui.frame_ui.panel.paths["volume"] == "/data/ct.nii.gz"   # nothing typed into it
    assert ui.state.camera.azimuth != azimuth
    ui.type_text("1", keys=True)                  # the field no longer has the keyboard
    ui.frame()
    assert ui.frame_ui.panel.paths["volume"] == "/data/ct.nii.gz"


def test_typing_in_a_window_over_the_3d_view_reaches_its_field(make_ui):
    # the Screenshot window floats over the 3D view: its file field lost the keyboard at every
    # key (they became view keys), so no file name could be typed there
    ui = make_ui((1280, 800), shading=True)
    ui.click_widget("screenshot")
    ui.frame()
    windows = ui.frame_ui.panel.windows
    windows.path = "shot"
    x0, y0, x1, y1 = ui.frame_ui.panel.rects["shot:path"]
    x, y = x0 + 10, (y0 + y1) / 2
    assert ui.frame_ui.view3d_rect.contains(x, y)
    ui.click(x, y)
    ui.key("end")
    azimuth = ui.state.camera.azimuth
    ui.type_text("3.png", keys=True)               # '3' is also the left-view key
    ui.frame()
    ui.frame()
    assert windows.path == "shot3.png" and ui.state.camera.azimuth == azimuth


def test_the_top_row_buttons_stay_put_when_the_undo_count_gains_digits(make_ui):
    from tagcast.viewer.actions import lut as lut_actions

    ui = make_ui((1280, 800), shading=True)
    where = []
    for count in (9, 10, 100):
        while len(ui.state.history.undo_stack) < count:
            n = len(ui.state.history.undo_stack)
            lut_actions.set_opacity(ui.state, 3, 0.2 + 0.5 * (n % 2), merge=False)
        ui.frame()
        rects = ui.frame_ui.panel.rects
        where.append((rects["help"], rects["screenshot"]))
    assert where[0] == where[1] == where[2]


def test_the_islands_click_and_split_say_what_they_did(tmp_path, monkeypatch):
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.actions import undo
    from tagcast.viewer.editor import islands
    from tagcast.viewer.editor import state as es

    from tests.viewer.test_editor import _two_piece_scene

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    st = ViewerState()
    scene_actions.load_scene(st, *synthetic_scene())
    _two_piece_scene(st)                    # the liver (3) in three pieces: box, 4³, one voxel
    st.status = "deleted 7 lesion"          # what the last step said
    es.editor(st).island_click = "remove"
    islands.island_click(st, (41, 41, 41), background=False)
    assert st.status == "liver: removed the piece at voxel (42, 42, 42) (64 voxels)"
    undo.undo(st)
    es.editor(st).min_voxels = 2
    made = islands.split_islands(st, 3, background=False)
    assert made == [(8, 64)]
    assert st.status.startswith("liver split into 2 objects: 3 liver (")
    assert "8 liver 2 (64)" in st.status and "1 piece under 2 voxels removed" in st.status


def test_the_transfer_function_hint_fits_the_panel(make_ui):
    ui = make_ui((1280, 800), shading=True, tab="Render")
    ui.frame()
    rects = ui.frame_ui.panel.rects
    x0, y0, x1, y1 = rects["tf_hint"]
    panel = ui.frame_ui.panel.rects["tf_editor"]      # the histogram spans the panel's width
    assert x1 <= panel[2] + 1                          # wrapped, not cut at the right edge
    assert y1 - y0 > 20                                # (two lines at this width)


def test_a_released_headless_ui_leaves_no_gl_error_for_the_next_one(gl_ctx, tmp_path):
    """Item 3: every framebuffer the viewer releases (its 3D view's on a resize, the "3D view
    only" screenshot's, the UI's own) leaves a live one bound, so moderngl's re-bind after the
    next ``ctx.framebuffer()`` is valid and PyOpenGL (ImGui) finds no error to raise — the
    headless UI no longer reads moderngl's error before its PyOpenGL check."""
    from OpenGL import GL
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene as scene_actions
    from tagcast.viewer.headless_ui import HeadlessUI

    _ = gl_ctx.error
    st = ViewerState()
    scene_actions.load_scene(st, *synthetic_scene())
    ui = HeadlessUI(st, (640, 400), ctx=gl_ctx)
    ui.frame()
    ui.size = (700, 420)                 # the 3D view's framebuffer is replaced
    ui.frame()
    ui.frame_ui.save_3d_view(tmp_path / "view.png", (32, 24))
    ui.frame()
    ui.release()
    tex = gl_ctx.texture((4, 4), 4)
    fbo = gl_ctx.framebuffer(color_attachments=[tex])   # moderngl re-binds its last framebuffer
    assert GL.glGetError() == GL.GL_NO_ERROR
    fbo.release()
    tex.release()
    ui2 = HeadlessUI(ViewerState(), (64, 64), ctx=gl_ctx)   # its PyOpenGL check, unaided
    ui2.frame()
    ui2.release()


def test_the_totalseg_preset_button_names_mr_labels_from_the_mr_table(make_ui, totalseg_dir):
    from tagcast.io import load_labels, load_volume

    vol = load_volume(totalseg_dir / "example_mr_sm.nii.gz")
    labels = load_labels(totalseg_dir / "example_seg_mr.nii.gz", like=vol)
    from tagcast.model.lut import LookupTable

    ui = make_ui((1280, 800), scene=(vol, labels, LookupTable.for_labels(labels)), shading=True)
    ui.click_widget("lut_preset:totalseg")
    names = {v: ui.state.lut.entry(v).name for v in (21, 23, 46)}
    # (not urinary_bladder, kidney_cyst_left, vertebrae_C5 from the CT table)
    assert names == {21: "spinal_cord", 23: "aorta", 46: "autochthon_left"}


def _slab_scene():
    """A thin slab, as a 30-slice crop is: 64 × 48 × 4 voxels of 3 mm, one blue object."""
    from tagcast.model.labels import labels_from_array
    from tagcast.model.lut import LookupTable
    from tagcast.model.volume import Volume

    lab = np.zeros((64, 48, 4), np.uint8)
    lab[2:62, 2:46, :] = 5
    affine = np.diag([3.0, 3.0, 3.0, 1.0])
    vol = Volume(np.where(lab > 0, 100, -1000).astype(np.int16), (3.0, 3.0, 3.0), affine)
    labels = labels_from_array(lab, affine=affine, spacing=(3.0, 3.0, 3.0))
    lut = LookupTable.for_values(labels.values)
    lut.update(5, rgba=(0.0, 0.0, 1.0, 1.0))
    return vol, labels, lut


def test_the_3d_view_only_picture_frames_the_slab_and_shows_crosshair_and_ruler(make_ui, tmp_path):
    from PIL import Image
    from tagcast.model import slices
    from tagcast.viewer.actions import slices as slices_actions

    ui = make_ui((1280, 800), scene=_slab_scene(), shading=True)
    st = ui.state
    tools = ui.frame_ui.slice_views
    centre = slices_actions.cursor_world(st)
    tools.ruler_3d = [centre - np.array([40.0, 0, 0]), centre + np.array([40.0, 20.0, 0])]
    tools.ruler_3d_mm = float(np.linalg.norm(tools.ruler_3d[1] - tools.ruler_3d[0]))
    st.camera.azimuth, st.camera.elevation = 30.0, 25.0   # oblique: all three lines show
    ui.frame()
    path = ui.frame_ui.save_3d_view(tmp_path / "slab.png", (384, 216))
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    blue = (img[..., 2] > 150) & (img[..., 0] < 80) & (img[..., 1] < 80)
    rows, cols = np.nonzero(blue)
    # the slab fills the frame's limiting side (it sat small in the middle before)
    assert max((cols.max() - cols.min()) / 384, (rows.max() - rows.min()) / 216) > 0.8
    for colour in slices.VIEW_COLOURS.values():              # the crosshair's three lines
        near = (np.abs(img - np.array(colour)).max(-1) <= 2).sum()
        assert near >= 4, colour
    cyan = (np.abs(img - np.array([0x40, 0xE0, 0xFF])).max(-1) <= 2).sum()
    assert cyan > 50                                         # the ruler's line and ends
    st.show_crosshair = False
    path = ui.frame_ui.save_3d_view(tmp_path / "plain.png", (384, 216))
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    axial = np.array(slices.VIEW_COLOURS["axial"])
    assert (np.abs(img - axial).max(-1) <= 2).sum() == 0    # no crosshair when it is off


def test_the_edit_tab_buttons_stay_put_when_the_grow_preview_ends(ui_edit):
    from tagcast.viewer.editor import grow_preview

    from tests.viewer.test_editor import _seed

    ui = ui_edit
    names = ("edit:clear_seeds", "edit:accept", "edit:discard", "edit:grow")

    def where():
        ui.frame()
        rects = ui.frame_ui.panel.rects
        return {n: rects[n] for n in names if n in rects}, rects

    before, _ = where()
    _seed(ui.state, 7, (30, 30, 24))
    ui.click_widget("edit:grow")
    assert ui.state.editor.job.wait(HANG_S)
    during, rects = where()
    assert grow_preview.active(ui.state)
    bottom = during["edit:clear_seeds"][3]
    below = [n for n, r in rects.items() if n.startswith("edit:") and r[1] > bottom]
    ui.click_widget("edit:discard")
    after, rects_after = where()
    assert not grow_preview.active(ui.state)
    assert during == after == before                 # the progress bar's place is kept
    for name in below:                               # and so is everything under it
        if name in rects_after:
            assert rects_after[name][1] == rects[name][1], name


@pytest.fixture
def ui_edit(gl_ctx, tmp_path, monkeypatch):
    from tagcast.model.state import ViewerState
    from tagcast.viewer.actions import scene
    from tagcast.viewer.headless_ui import HeadlessUI

    from tests.viewer.test_editor import StandInGrower

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    st = ViewerState()
    scene.load_scene(st, *synthetic_scene())
    h = HeadlessUI(st, (1280, 1000), ctx=gl_ctx)
    h.frame_ui.panel.tab = "Edit"
    h.frame()
    h.frame_ui.panel.tabs["Edit"].grower_factory = StandInGrower
    yield h
    h.release()
