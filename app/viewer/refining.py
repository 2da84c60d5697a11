"""The viewer's side of coarse-first refinement (:mod:`tagcast.renderer.refine`).

What is opened, and how far it must refine, is decided below the viewer
(:func:`tagcast.scene_open.open_scene`).  An :class:`~tagcast.scene_open.OpenedScene` reaches
the frame one way, from ``tagcast view`` and from the File tab alike: through
``state.opened_scene``.  The frame's :class:`Refiner` takes it (:meth:`Refiner.take_opened`),
pumps its refinement every frame (:meth:`Refiner.step`) until the renderer holds the finest
level that fits, then :func:`adopt` makes that level the state's volume (slices, picking,
editing all see it), and draws the level indicator (:meth:`Refiner.indicator`).
"""

from __future__ import annotations

import numpy as np
from tagcast.errors import TagcastError


def adopt(state, refinement) -> None:
    """Make the refined target level the state's volume and labels (the renderer holds it
    already); the crosshair keeps its place, the LUT gets rows for values new at this level."""

    old = np.array(state.volume.data.shape[:3], float)
    new = np.array(refinement.volume.data.shape[:3])
    cursor = np.asarray(state.cursor, float)
    state.cursor = np.minimum(((cursor + 0.5) * new / old).astype(int), new - 1)
    state.volume = refinement.volume
    state.labels = refinement.labels
    if state.labels is not None:
        if state.lut.add_missing(state.labels.values, state.settings.background):
            state.lut.revision += 1
    state.volume_revision += 1
    state.labels_changed(None)
    from tagcast.viewer.actions.scene import take_saved_seeds

    take_saved_seeds(state, state.labels)   # a saved scene's seeds, of the full-resolution grid


class Refiner:
    """The refinement a viewer frame runs: ``refinement`` (a Refinement or None) and the
    ``level_indicator`` of a big volume opened at a fixed coarser level ((volume, text) or None).

    The frame owns one and passes in what it knows each frame — its renderer, the revisions it
    uploaded, its last render stats; the refiner returns what changed and never touches the
    frame."""

    def __init__(self):
        self.refinement = None
        self.level_indicator = None
        self._view = None        # (camera key, LUT id, LUT revision) the order was made for
        self._budget_note = ""   # the brick cache's budget-full hint last put in the status line

    @property
    def active(self) -> bool:
        """True while a refinement still has blocks to bring in."""
        return self.refinement is not None and self.refinement.active

    def cancel(self) -> None:
        if self.refinement is not None:
            self.refinement.cancel()

    def take_opened(self, state) -> None:
        """Take a scene handed over in ``state.opened_scene`` (by ``tagcast view`` or the File
        tab): its refinement replaces the one running (whose reader is stopped and joined), its
        level indicator the old."""
        opened, state.opened_scene = state.opened_scene, None
        if opened is None or opened.volume is not state.volume:
            return          # nothing new, or already replaced by another scene
        old = self.refinement
        if old is not None and old is not opened.refinement:
            old.cancel()
        self.refinement = opened.refinement
        self.level_indicator = (opened.volume, opened.indicator) if opened.indicator else None

    def step(self, state, renderer, uploaded, last_stats):
        """One frame of the refinement (before the frame decides whether to draw), with
        ``uploaded`` = the (volume, labels) revisions the frame has on the GPU.  Returns
        ``(revision, uploaded)``: a revision that changes whenever the picture may have, and the
        revisions on the GPU after it (the adopted level is on the GPU already)."""
        self.take_opened(state)
        ref = self.refinement
        st = state
        if ref is None or not ref.active or renderer is None or renderer.volume is None:
            return (None if ref is None else ref.revision), uploaded
        if uploaded != (st.volume_revision, st.labels_revision):
            return ref.revision, uploaded   # the scene changed under it: stop_if_scene_changed stops it
        view = (st.camera.key(), id(st.lut), st.lut.revision)
        if ref.uploaded and view != self._view:
            ref.reorder(renderer, st.camera, st.lut)   # a camera move or focus edit re-orders what is left
        self._view = view
        if ref.notes and not ref.reader_started:
            st.status = f"refining level {ref.plan.target}: {'; '.join(ref.notes)}"
        try:
            shaded = (st.settings.shading and st.settings.mode != "baseline"
                      and st.settings.normals_from == "membership")
            ref.pump(renderer, st.camera, st.lut,
                     apply_ms=None if last_stats is None else last_stats.wall_ms, normals=shaded)
        except TagcastError as err:
            ref.error = str(err)
        note = getattr(ref, "budget_note", "")   # the brick cache: the budget, not the reader, limits
        if note and note != self._budget_note:
            st.status = note
        self._budget_note = note
        if ref.error:
            st.error = f"refinement stopped: {ref.error}"
            ref.cancel()
        elif ref.done:
            adopt(st, ref)
            uploaded = (st.volume_revision, st.labels_revision)
            if ref.warning:
                st.error = ref.warning
        return ref.revision, uploaded

    def stop_if_scene_changed(self, state, uploaded):
        """The user opened another scene or edited labels while refining: stop, and let the frame
        upload the state's scene plainly (the renderer's partial target level is dropped).
        Returns the revisions the frame should consider uploaded."""
        ref = self.refinement
        st = state
        # a brick cache that has every brick it wants is idle, not done: it still draws the
        # picture from its own atlases, so an edit must stop it as it would while loading
        attached = getattr(ref, "cache", None) is not None
        if ref is None or not (ref.active or attached):
            return uploaded
        if ref.reader_started:
            changed = uploaded != (st.volume_revision, st.labels_revision)
        else:   # not started yet: the frame has still to upload the coarse level it was made for
            changed = st.volume is not ref.coarse_volume or st.labels is not ref.coarse_labels
        if changed:
            ref.cancel()
            return (None, None)
        return uploaded

    def brick_cache_state(self, state, renderer=None) -> dict | None:
        """The zoom-following brick cache's state as numbers (``tagcast view --stats``'
        ``brick_cache``), or None when the state's scene is not drawn through one: bricks
        resident (in all and per level), pending, the finest level drawn and the finest the view
        wants, the GPU bytes held against the budget, the budget-full hint.  A budget too small
        for the cache (``fallback``) draws the renderer's own coarse level: 0 bricks, that level,
        the renderer's texture bytes (``renderer``, when given)."""
        from tagcast.renderer.zoom_cache import ZoomRefinement

        ref = self.refinement
        if not isinstance(ref, ZoomRefinement) or not self.indicator(state):
            return None
        cache = ref.cache
        out = {"fallback": ref.fallback is not None, "budget_bytes": ref.budget_bytes,
               "budget_note": ref.budget_note or None}
        if cache is None:       # the fallback (or not started): the coarse level, whole
            levels = getattr(getattr(ref.fallback, "sizing", None), "grid", None)
            drawn = next((L for L in range(levels.n_levels) if levels.level_shape(L)
                          == tuple(ref.coarse_volume.data.shape[:3])), None) if levels else None
            used = None if renderer is None else int(renderer.textures.gpu_bytes())
            out.update(resident_bricks=0, resident_by_level={}, pending_bricks=0,
                       finest_level_drawn=drawn, finest_level_wanted=None,
                       budget_bytes_used=used, over_budget=False)
            return out
        plan = cache.last_plan
        out.update(resident_bricks=len(cache.virtual.cache),
                   resident_by_level={str(L): n for L, n in sorted(cache.resident_levels().items())},
                   pending_bricks=int(cache.pending),
                   finest_level_drawn=int(cache.virtual.step_level),
                   finest_level_wanted=None if plan is None or plan.finest is None else int(plan.finest),
                   budget_bytes_used=int(cache.gpu_bytes()), over_budget=bool(cache.over_budget))
        return out

    def indicator(self, state) -> str:
        """The 3D view's level indicator: the refinement's progress, or the fixed level a big
        volume was opened at — only while the state still shows that scene."""
        ref = self.refinement
        if ref is not None and any(state.volume is v for v in (ref.coarse_volume, ref.volume)):
            return ref.status_text()
        fixed = self.level_indicator
        if fixed is not None and fixed[0] is state.volume:
            return fixed[1]
        return ""
