"""The autosave's Restore offer says how the edits came to be kept, truly for a crash and for a
close without saving alike.  CT walk (docs/walk-ct-tools.md, 'Left as found'): after kill -9 it
said they "were kept when the viewer last closed without saving them"."""

from __future__ import annotations

import json
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

from tagcast.viewer import autosave
from tagcast.viewer.close_prompt import NothingLost

from tests.viewer.test_nothing_lost import _paint, _state

SIZE = (1100, 800)


def _offer_text(make_ui, monkeypatch):
    """The lines of the Restore modal as drawn when the same volume is opened again."""
    ui = make_ui(SIZE)
    assert ui.nothing_lost.autosave.offer is not None
    lines = []
    reals = {name: getattr(ui.imgui, name) for name in ("text", "text_wrapped")}
    for name, real in reals.items():                 # a line drawn either way
        def record(text, *args, _real=real, **kwargs):
            lines.append(text)
            return _real(text, *args, **kwargs)

        monkeypatch.setattr(ui.imgui, name, record)
    ui.frame()
    for name, real in reals.items():
        monkeypatch.setattr(ui.imgui, name, real)
    assert "restore:restore" in ui.frame_ui.panel.rects
    return [t for t in lines if t.startswith(("This volume has", "They were", "The viewer"))]


def test_after_a_crash_the_offer_does_not_say_the_viewer_closed(make_ui, monkeypatch):
    crashed = _state()
    _paint(crashed)
    autosave.Autosave().save_now(crashed)       # the periodic snapshot; then kill -9: no close
    lines = _offer_text(make_ui, monkeypatch)
    assert len(lines) == 2 and lines[0].startswith("This volume has unsaved edits from")
    assert "closed without saving" not in lines[1]
    assert lines[1].startswith("The viewer stopped without closing (a crash, or it was killed)")
    assert "any made after that were not kept" in lines[1]


def test_after_a_close_without_saving_the_offer_says_so(make_ui, monkeypatch):
    closed = _state()
    _paint(closed)
    NothingLost().closing(closed)               # closed with unsaved work (the prompt not seen)
    lines = _offer_text(make_ui, monkeypatch)
    assert lines[1] == "They were kept when the viewer closed without saving them."


def test_a_snapshot_from_before_the_field_makes_no_claim(make_ui, monkeypatch):
    old = _state()
    _paint(old)
    autosave.Autosave().save_now(old)
    manifest = next(autosave.root().glob("*/manifest.json"))
    info = json.loads(manifest.read_text())
    del info["ended"]                           # as written before this change
    manifest.write_text(json.dumps(info))
    lines = _offer_text(make_ui, monkeypatch)
    assert lines[1].startswith("They were autosaved at ") and "not saved to a file" in lines[1]


def test_after_another_volume_was_opened_over_them_the_offer_says_so(make_ui, monkeypatch,
                                                                      tmp_path):
    import nibabel as nib
    import numpy as np

    from tests.viewer.opening import open_file

    first = _state()
    _paint(first)
    other = tmp_path / "other.nii.gz"
    nib.save(nib.Nifti1Image(np.zeros((8, 8, 8), np.int16), np.eye(4)), str(other))
    open_file(first, other, "volume")           # snapshots the unsaved edits first
    assert "unsaved edits are kept" in first.status, first.status
    lines = _offer_text(make_ui, monkeypatch)
    assert lines[1] == ("They were kept when another volume was opened in the viewer without "
                        "saving them.")
