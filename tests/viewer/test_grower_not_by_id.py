"""The Edit tab's grower is made for one image array and reused while that array is on show.
It used to be recognised by ``id(state.volume.data)``: once a scene is closed its array is
freed and a new scene's array of the same shape can get the same id, so the next Grow ran on
the old scan's features — a silently wrong grow.  The editor's layers (seeds, preview,
grower) were tied to their volume by ``id(state.volume)`` the same way.  Both are now
recognised by a reference to the array or volume itself."""

from dataclasses import replace

import numpy as np
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene
from tagcast.viewer.editor import grow_preview
from tagcast.viewer.editor import state as editor_state

from tests.viewer.test_actions import synthetic_scene


class _CountingGrower:
    made = []

    def __init__(self, data, spacing=None, **kw):
        self.data = None            # like SeedGrower: its own features, not the array
        _CountingGrower.made.append(float(np.asarray(data).mean()))


def _state():
    st = ViewerState()
    scene.load_scene(st, *synthetic_scene())
    return st


def test_the_same_array_reuses_its_grower():
    st = _state()
    first = grow_preview._grower(st, _CountingGrower)
    assert grow_preview._grower(st, _CountingGrower) is first


def test_a_new_array_gets_a_new_grower_even_where_its_id_is_reused(monkeypatch):
    # id() made to collide: every object "has the same id", as a freed array's reuse looks.
    for module in (grow_preview, editor_state):
        monkeypatch.setattr(module, "id", lambda obj: 1, raising=False)
    st = _state()
    first = grow_preview._grower(st, _CountingGrower)
    other = np.ascontiguousarray(st.volume.data[::-1]) + 7
    st.volume = replace(st.volume, data=other)
    second = grow_preview._grower(st, _CountingGrower)
    assert second is not first
    assert _CountingGrower.made[-1] == float(other.mean())


def test_a_new_volume_clears_the_seed_layer_even_where_its_id_is_reused(monkeypatch):
    for module in (grow_preview, editor_state):
        monkeypatch.setattr(module, "id", lambda obj: 1, raising=False)
    st = _state()
    ed = editor_state.editor(st)
    ed.seeds = np.ones(st.volume.data.shape, np.int32)
    st.volume = replace(st.volume, data=st.volume.data + 1)
    assert editor_state.editor(st).seeds is None


def test_new_spacing_gets_a_new_grower():
    st = _state()
    first = grow_preview._grower(st, _CountingGrower)
    st.volume = replace(st.volume, spacing=tuple(2.0 * s for s in st.volume.spacing))
    assert grow_preview._grower(st, _CountingGrower) is not first
