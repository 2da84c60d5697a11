"""Two more views whose labels are a coarse level of the labels they came from (FIXSCENE left
them, session 8).  (1) An OME-Zarr's own label image shown at level L > 0 with
--no-brick-cache: painting it used to work, but the labels saved from there are on level L's
grid, which the image does not take back (reopening them with the image is refused at every
budget), so the first stroke is now refused in one line that says what works instead.
(2) An autosave Restore of such labels used to drop the record of where they came from, so
the restored coarse labels were editable again; the autosave's manifest now carries it."""

from __future__ import annotations

import os
import re

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports PyOpenGL

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.io import load_labels, load_volume  # noqa: E402
from tagcast.io.zarr_io import labels_path  # noqa: E402
from tagcast.model.state import ViewerState  # noqa: E402
from tagcast.scene_file import open_scene_file, write_scene  # noqa: E402
from tagcast.scene_open import open_scene  # noqa: E402
from tagcast.viewer import autosave  # noqa: E402
from tagcast.viewer.actions import popup  # noqa: E402
from tagcast.viewer.actions import scene as scene_actions  # noqa: E402
from tagcast.viewer.actions.scene_file import show_scene  # noqa: E402
from tagcast.viewer.editor import state as es  # noqa: E402
from tagcast.viewer.editor import tools  # noqa: E402

from tests.viewer.test_refine_viewer import _write  # noqa: E402

LABEL_IMAGE = ("editing is off in this view: its labels are level 1 (48×40×32) of the 96×80×64 "
               "label image labels/labels of img.ome.zarr")
SEG_FILE = ("editing is off in this view: its labels are level 1 (48×40×32) of the 96×80×64 "
            "labels file s.seg.nrrd")


@pytest.fixture(autouse=True)
def _own_dirs(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))    # no user's recent files
    monkeypatch.setenv("TAGCAST_AUTOSAVE_DIR", str(tmp_path / "autosave"))


@pytest.fixture(scope="module")
def image(tmp_path_factory):
    """A 96×80×64 OME-Zarr (3 levels) with its own label image, and a scene of it whose labels
    are s.seg.nrrd."""
    folder = tmp_path_factory.mktemp("coarse_more")
    path = _write(folder / "img.ome.zarr")
    vol = load_volume(str(path))
    write_scene(folder / "s.tagcast.json", volume=vol,
                labels=load_labels(str(labels_path(path)), like=vol))
    return path


def _label_image_view(path, budget_mb):
    st = ViewerState()
    scene_actions.show_opened(st, open_scene(path, budget_mb=budget_mb, brick_cache=False))
    return st


def _scene_view(path, budget_mb):
    st = ViewerState()
    show_scene(st, *open_scene_file(os.path.join(os.path.dirname(path), "s.tagcast.json"),
                                    budget_mb=budget_mb))
    return st


def _stroke(st):
    """A paint stroke of object 3 as the mouse sends it (errors go to the popup)."""
    tools.set_tool(st, "paint")
    es.set_value(st, 3)
    for i, p in enumerate([(2, 2, 4), (3, 2, 4), (4, 2, 4)]):
        popup.report(st, tools.move if i else tools.press, p, plane_axis=2)
    popup.report(st, tools.end_stroke)


def _assert_refused(st, start):
    before = st.labels.ids.copy()
    _stroke(st)
    line = st.error
    assert line is not None and "\n" not in line and line.startswith(start), line
    assert np.array_equal(st.labels.ids, before)
    return line


def _assert_paints(st):
    before = st.labels.ids.copy()
    _stroke(st)
    assert st.error is None, st.error
    assert not np.array_equal(st.labels.ids, before)


def test_a_label_image_at_a_coarse_level_without_the_brick_cache_refuses_the_first_stroke(image):
    st = _label_image_view(image, 1)
    assert st.volume.data.shape == (48, 40, 32) and st.multiscale is None
    line = _assert_refused(st, LABEL_IMAGE)
    assert "without --no-brick-cache" in line and "'Edit region here'" in line
    assert "--gpu-budget" in line and st.history.undo_stack == []
    from tagcast.viewer.fine_levels import edit_refusal, fine_levels

    st = ViewerState()                    # what the line says: without --no-brick-cache ...
    scene_actions.show_opened(st, open_scene(image, budget_mb=1, brick_cache=True))
    assert fine_levels(st) is not None and "'Edit region here'" in edit_refusal(st)
    # that view's own line no longer sends to --no-brick-cache's coarse level: it names the budget
    need = re.search(r"--gpu-budget (\d+) or more", line).group(1)
    assert f"--no-brick-cache --gpu-budget {need} or more, where level 0 fits whole" \
        in edit_refusal(st)
    budget = float(need)
    st = _label_image_view(image, budget)  # ... or the budget it names: level 0, which paints
    assert st.volume.data.shape == (96, 80, 64)
    _assert_paints(st)


def test_a_label_image_whose_level_0_fits_still_paints(image):
    st = _label_image_view(image, 100)
    assert st.volume.data.shape == (96, 80, 64)
    _assert_paints(st)


def _restored(st_made, open_again):
    """The state's labels autosaved, then a fresh viewer (``open_again``) restores them."""
    autosave.Autosave().save_now(st_made)
    st = open_again()
    snap = autosave.find(st.volume)
    assert snap is not None
    autosave.restore(st, snap)
    assert "restored" in st.status
    return st


def test_a_restored_autosave_of_a_coarse_seg_nrrd_scene_is_still_refused(image):
    st = _restored(_scene_view(image, 1), lambda: _scene_view(image, 1))
    assert st.volume.data.shape == (48, 40, 32)
    _assert_refused(st, SEG_FILE)


def test_a_restored_autosave_of_a_coarse_label_image_is_still_refused(image):
    st = _restored(_label_image_view(image, 1), lambda: _label_image_view(image, 1))
    _assert_refused(st, LABEL_IMAGE)


def test_a_restored_autosave_made_at_level_0_still_paints(image):
    st = _restored(_scene_view(image, 100), lambda: _scene_view(image, 100))
    assert st.volume.data.shape == (96, 80, 64)
    _assert_paints(st)
