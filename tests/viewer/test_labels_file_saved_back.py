"""Labels opened from a file are saved back to it: after ``tagcast view CT --labels
work.seg.nrrd`` the Edit tab's *save labels* field was empty and Ctrl+Q proposed a new
``CT-labels.seg.nrrd`` beside the volume (WALK4, docs/walk-session7.md "Left as found").  Now
the field holds the opened file and Save replaces it with *overwrite* ticked (as a typed
existing scene: refused, file untouched, without it); the close prompt proposes it and saves
over it, as it does the open scene."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.io import load_labels, write_labels
from tagcast.model.state import ViewerState
from tagcast.scene_open import open_scene
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.close_prompt import NothingLost
from tagcast.viewer.headless_ui import HeadlessUI

from tests.viewer.imgui_calls import calls_in_one_frame
from tests.viewer.opening import open_file
from tests.viewer.test_nothing_lost import _paint
from tests.viewer.test_scene_file_tab import _scene_on_file

SIZE = (1100, 900)


def _on_disk(tmp_path):
    """mr.nii.gz and its labels, work.seg.nrrd (objects 2 and 9)."""
    vol, labels, lut = _scene_on_file(tmp_path)
    write_labels(labels, str(tmp_path / "work.seg.nrrd"), lut=lut, like=vol)
    return tmp_path / "mr.nii.gz", tmp_path / "work.seg.nrrd"


def _viewed_with_labels(volume, labels) -> ViewerState:
    """The state ``tagcast view VOLUME --labels LABELS`` shows (cli/commands/view.py)."""
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(str(volume), str(labels)))
    return st


def _save_field(ui, monkeypatch) -> str:
    """The text of the Edit tab's save labels field, as drawn in one frame."""
    texts = [args[1] for args in calls_in_one_frame(ui, monkeypatch, "input_text")
             if args and args[0] == "##editsave"]
    assert len(texts) == 1
    return texts[0]


def _edit_ui(st, gl_ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    ui = HeadlessUI(st, SIZE, ctx=gl_ctx)
    ui.frame_ui.panel.tab = "Edit"
    ui.frame()
    ui.frame()
    return ui


def test_view_with_labels_fills_the_save_field_and_save_replaces_that_file(gl_ctx, tmp_path,
                                                                          monkeypatch):
    volume, labels = _on_disk(tmp_path)
    before = labels.read_bytes()
    st = _viewed_with_labels(volume, labels)
    ui = _edit_ui(st, gl_ctx, tmp_path, monkeypatch)
    try:
        assert _save_field(ui, monkeypatch) == str(labels)       # was ''
        _paint(st, 9, (2, 2, 2))                                  # an edit, then Save
        assert not ui.frame_ui.panel.force_overwrite
        ui.click_widget("edit:save")                              # as for a typed scene:
        ui.frame()
        assert "overwrite" in (st.error or "")                    # refused, the tick named
        assert labels.read_bytes() == before
        ui.click_widget("error_ok")
        ui.click_widget("overwrite:edit")
        assert ui.frame_ui.panel.force_overwrite
        ui.click_widget("edit:save")
        ui.frame()
        assert st.error is None, st.error
        back = load_labels(str(labels), like=st.volume).original()
        assert back[2, 2, 2] == 9 and back[5, 5, 5] == 2          # the opened file, edited
        assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".seg.nrrd")) \
            == ["work.seg.nrrd"]                                   # no second copy beside it
    finally:
        ui.release()


def test_the_close_prompt_proposes_the_opened_labels_file(tmp_path):
    volume, labels = _on_disk(tmp_path)
    st = _viewed_with_labels(volume, labels)
    _paint(st, 9, (2, 2, 2))
    guard = NothingLost()
    assert not guard.may_close(st)
    assert guard.path == str(labels)                  # was .../mr-labels.seg.nrrd
    assert guard.save(st, guard.path)                 # no overwrite tick: it is the same file
    assert load_labels(str(labels), like=st.volume).original()[2, 2, 2] == 9
    assert not (tmp_path / "mr-labels.seg.nrrd").exists()


def test_labels_opened_in_the_file_tab_fill_the_field_too(gl_ctx, tmp_path, monkeypatch):
    volume, labels = _on_disk(tmp_path)
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(str(volume)))
    ui = _edit_ui(st, gl_ctx, tmp_path, monkeypatch)
    try:
        assert _save_field(ui, monkeypatch) == ""         # no labels file yet
        open_file(st, labels, "labels")
        assert _save_field(ui, monkeypatch) == str(labels)
    finally:
        ui.release()


def test_another_existing_file_still_needs_the_overwrite_tick(gl_ctx, tmp_path, monkeypatch):
    volume, labels = _on_disk(tmp_path)
    other = tmp_path / "other.seg.nrrd"
    other.write_bytes(labels.read_bytes())
    before = other.read_bytes()
    st = _viewed_with_labels(volume, labels)
    ui = _edit_ui(st, gl_ctx, tmp_path, monkeypatch)
    try:
        _paint(st, 9, (2, 2, 2))
        ui.frame_ui.panel.paths["save_labels"] = str(other)     # typed over the proposed name
        ui.click_widget("edit:save")
        ui.frame()
        assert "already exists" in (st.error or "")
        assert other.read_bytes() == before
        assert _save_field(ui, monkeypatch) == str(other)        # what was typed stays
    finally:
        ui.release()


def test_a_read_only_labels_file_is_not_proposed(tmp_path, monkeypatch):
    """WALK5 (docs/walk-session8.md): ``--labels`` of the read-only shared example made the
    close prompt propose saving over it.  A file or folder marked read-only is not proposed:
    a new name in the working folder instead (the volume's folder is read-only too)."""
    volume, labels = _on_disk(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    labels.chmod(0o444)
    tmp_path.chmod(0o555)
    try:
        st = _viewed_with_labels(volume, labels)
        _paint(st, 9, (2, 2, 2))
        guard = NothingLost()
        assert not guard.may_close(st)
        assert guard.path == str(work / "mr-labels.seg.nrrd")   # was .../work.seg.nrrd
    finally:
        tmp_path.chmod(0o755)
        labels.chmod(0o644)
