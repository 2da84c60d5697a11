"""The 3D view recognises the labels it showed the scan alone for (``ViewerState._scan_alone``,
read by ``keep_scan_as_context``) by the labels themselves, not by ``id()``: a LabelVolume
freed when a scene is opened over the editor's empty labels (``load_scene`` clears the undo
history, the last holder) can hand its id to the labels opened next — then the opened scene
was taken for objects drawn into the editor's labels and got "context" turned on."""

import builtins
import gc
import weakref

import numpy as np

from tagcast.model import state as state_module
from tagcast.model.labels import LabelVolume
from tagcast.model.state import ViewerState

SHAPE = (8, 8, 8)


def _labels(*, drawn: bool, source: str) -> LabelVolume:
    ids = np.zeros(SHAPE, np.uint8)
    if drawn:
        ids[2:4, 2:4, 2:4] = 1
    return LabelVolume(ids=ids, values=np.array([0, 5], np.int64), affine=np.eye(4),
                       spacing=(1.0, 1.0, 1.0), metadata={"source": source})


def _shown_alone(st: ViewerState) -> None:
    """A 3D frame while no object has voxels: the view shows the scan alone."""
    assert st.labels is None or st.labels_empty()
    assert st.effective_settings().mode == "baseline"


def test_labels_opened_with_the_freed_labels_id_are_not_taken_for_drawn_ones(monkeypatch):
    st = ViewerState()
    st.labels = _labels(drawn=False, source="editor")      # New object: the editor's labels
    _shown_alone(st)
    freed_id = id(st.labels)
    st.labels = None                                       # freed (the history let go of it)
    gc.collect()
    opened = _labels(drawn=True, source="file")            # a scene opened over them
    # CPython may place the new object where the freed one was: make it so, for the state module
    monkeypatch.setattr(state_module, "id",
                        lambda o: freed_id if o is opened else builtins.id(o), raising=False)
    st.labels = opened
    st.labels_changed(None)
    assert not st.keep_scan_as_context()
    assert not st.settings.context


def test_objects_drawn_into_the_labels_shown_alone_keep_the_scan(monkeypatch):
    st = ViewerState()
    st.labels = _labels(drawn=False, source="editor")
    _shown_alone(st)
    st.labels.ids[3, 3, 3] = 1                             # the first stroke, in place
    st.labels_changed(None)
    assert st.keep_scan_as_context()
    assert st.settings.context and "faint context" in st.status
    assert not st.keep_scan_as_context()                   # once


def test_the_editor_s_labels_made_over_none_keep_the_scan_and_opened_ones_do_not():
    for source, kept in (("editor", True), ("file", False)):
        st = ViewerState()
        _shown_alone(st)                                   # a scan, no labels
        st.labels = _labels(drawn=True, source=source)
        st.labels_changed(None)
        assert st.keep_scan_as_context() is kept
        assert st.settings.context is kept


def test_the_labels_shown_alone_are_not_kept_alive_by_it():
    st = ViewerState()
    st.labels = _labels(drawn=False, source="editor")
    _shown_alone(st)
    gone = weakref.ref(st.labels)
    st.labels = None
    gc.collect()
    assert gone() is None
