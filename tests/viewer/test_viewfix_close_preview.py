"""Closing the window while a grow preview is on show: the prompt says so and what Save saves
— the accepted objects and the seeds, never the preview the user has not accepted — and
*Accept and save* keeps the preview first.  Before, Save wrote the preview into the file as if
accepted (note9, 'Noticed and left alone'), and with nothing else unsaved the window closed
without asking, dropping the preview."""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
from tagcast.io import load_labels
from tagcast.viewer.editor import objects

from tests.viewer.imgui_calls import calls_in_one_frame
from tests.viewer.test_edit_menus_after_reopen import _seed, live  # noqa: F401
from tests.viewer.test_walk9_autosave_preview import _free_voxel, _grow_preview


def _third_previewed(st):
    """New object 'third', a stroke for it, Grow: its preview on show, not accepted."""
    accepted = st.labels.original().copy()
    third = objects.create_object(st, "third")
    at = _free_voxel(st)
    _seed(st, third, at)
    _grow_preview(st)
    shown = st.labels.original().copy()
    assert (shown == third).sum() > 1 and not (accepted == third).any()
    return third, at, accepted, shown


def _close_prompt_texts(ui, monkeypatch, path):
    """Ask to close; the prompt's path set to ``path``; the wrapped lines it shows."""
    ui.state.quit_requested = True
    assert ui.step(), "closed without asking while a grow preview was on show"
    ui.frame()
    ui.nothing_lost.path = str(path)
    return [str(a[0]) for a in calls_in_one_frame(ui, monkeypatch, "text_wrapped")]


def test_save_from_the_close_prompt_keeps_the_preview_out_and_says_so(live, monkeypatch,  # noqa: F811
                                                                     tmp_path):
    ui, out = live, tmp_path / "closed.seg.nrrd"
    third, at, accepted, shown = _third_previewed(ui.state)
    lines = " ".join(_close_prompt_texts(ui, monkeypatch, out))
    assert "grow preview of third is on show and not accepted" in lines, lines
    assert "Save writes the accepted objects and the seeds without it" in lines
    assert "unsaved:accept_save" in ui.frame_ui.panel.rects
    ui.click_widget("unsaved:save")
    ui.frame()
    assert not ui.step(), ui.nothing_lost.message          # saved: it closes
    got = load_labels(str(out), like=ui.state.volume)
    saved = got.original()
    assert np.array_equal(saved, accepted)                  # the accepted work, not the preview
    assert not (saved == third).any()
    assert int(got.metadata["seeds"][at]) == third          # the seed kept: Grow brings it back


def test_accept_and_save_writes_the_preview_as_accepted(live, monkeypatch, tmp_path):  # noqa: F811
    ui, out = live, tmp_path / "accepted.seg.nrrd"
    third, _, _, shown = _third_previewed(ui.state)
    _close_prompt_texts(ui, monkeypatch, out)
    ui.click_widget("unsaved:accept_save")
    ui.frame()
    assert not ui.step(), ui.nothing_lost.message
    assert np.array_equal(load_labels(str(out), like=ui.state.volume).original(), shown)
    assert ui.state.history.undo_stack[-1].description == "grow from seeds"   # one Accept step


def test_a_preview_alone_asks_before_closing(live):  # noqa: F811
    ui = live
    _third_previewed(ui.state)
    ui.state.history.mark_saved()            # the stroke saved: only the preview is new
    ui.state.quit_requested = True
    assert ui.step()                         # the prompt is up, the window open
    assert ui.nothing_lost.asking


def test_the_prompts_save_writes_the_accepted_labels_and_leaves_the_preview_on_show(live,  # noqa: F811
                                                                                  tmp_path):
    st, out = live.state, tmp_path / "direct.seg.nrrd"
    third, _, accepted, shown = _third_previewed(st)
    assert live.nothing_lost.save(st, str(out)), live.nothing_lost.message
    assert np.array_equal(load_labels(str(out), like=st.volume).original(), accepted)
    assert np.array_equal(st.labels.original(), shown)      # still on show until the window goes


def test_save_labels_and_save_scene_leave_the_preview_out_and_say_so(live, tmp_path):  # noqa: F811
    from tagcast.scene_file import segmentation_path
    from tagcast.viewer.actions import files, scene_file

    st = live.state
    third, _, accepted, shown = _third_previewed(st)
    files.save_labels_file(st, str(tmp_path / "tab.seg.nrrd"))          # the Edit/File tab's Save
    assert "grow preview of third on show is not in it" in st.status, st.status
    assert np.array_equal(load_labels(str(tmp_path / "tab.seg.nrrd"), like=st.volume).original(),
                          accepted)
    manifest = scene_file.save_scene(st, str(tmp_path / "s.tagcast.json"))   # Save scene, Ctrl+S
    assert "grow preview of third on show is not in it" in st.status, st.status
    seg = segmentation_path(manifest)
    assert np.array_equal(load_labels(str(seg), like=st.volume).original(), accepted)
    assert np.array_equal(st.labels.original(), shown)                  # still on show
