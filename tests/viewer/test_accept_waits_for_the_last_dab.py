"""Accept pressed right after a correction dab keeps the dab (WALK, session 4).  Accept took the
preview on show and cancelled the re-grow the dab had started, so the organ was accepted as it
was before the correction (and a quick re-grow's preview, before its exact follow-up, was
accepted as it was).  Accept now waits for the grow of the last strokes: what is kept is what
Grow gives for the seeds as they are, voxel for voxel — on a crop of the shared real CT."""

import numpy as np
from tagcast.viewer.editor import grow_preview
from tagcast.viewer.editor import state as es
from tagcast.viewer.editor.seeds import SeedsEffect

from tests.viewer.test_live_regrow_exact import _fresh_grow, _grown_organs, _settle, _stroke, ct  # noqa: F401


def test_accept_right_after_a_correction_dab_keeps_what_grow_gives(ct):  # noqa: F811
    st, truth = ct
    organs = _grown_organs(st, truth, 2)
    shown = st.labels.original()
    # a background dab on a voxel the first organ took, away from its seeds
    taken = np.argwhere((shown == organs[0]) & (truth != organs[0]))
    if not len(taken):
        taken = np.argwhere(shown == organs[0])
    dab = tuple(int(c) for c in taken[len(taken) // 2])
    _stroke(st, es.BACKGROUND_SEED, dab)
    want = _fresh_grow(st)                       # Grow for the seeds as they are now
    assert want[dab] == 0 and shown[dab] == organs[0]
    SeedsEffect().poll(st)                       # the live re-grow of the dab starts ...
    steps = len(st.history.undo_stack)
    grow_preview.accept(st)                      # ... and the user presses Accept at once
    _settle(st)
    assert st.editor.preview is None and len(st.history.undo_stack) == steps + 1
    assert st.labels.original()[dab] == 0
    assert np.array_equal(st.labels.original(), want)
