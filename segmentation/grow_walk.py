"""``"adaptive-walk"``: the ``"adaptive"`` flood, its boundary band re-decided by a random walk.

Why (docs/grow.md, "Why the random walker wins on the atlases" and "A walk on the boundary band
where several objects touch"): on the atlases — several small objects that touch with no
intensity border between them — the random walker's smoothness prior takes corrections better
than the flood, which gives object rims to the background (83–99 % of those errors within two
voxels of a boundary).  GROWRW's walk on the flood's boundary band (session 6, code at b629db5)
gained where many objects touch and lost where one object sits in the background (lesions, two
tissues).  So the walk runs only when at least :data:`MIN_OBJECTS` object values are seeded;
with fewer it is the ``"adaptive"`` grow voxel for voxel.

The walk (Grady's random walker, solved only on the band): the band is the voxels on a face
between two different flood labels and those within ``WIDTH`` − 1 voxels of one, less the
seeds and the locked voxels; the rest of the flood's labels are its Dirichlet boundary; edge
weights between 6-neighbours are ``exp(-(ΔI / SCALE)²) + 1e-6`` on the flood's own smoothed
intensity in noise steps.  Each label's system is solved (numba Jacobi-PCG,
:mod:`.grow_walk_kernels`) on the band voxels within ``WIDTH + 1`` of it in its bounding box; a
band voxel takes the label of highest probability.  It is a deterministic function of the
flood's labels and the cached features, so a continued front gives the continued flood, walked,
and a full re-grow what a fresh grower gives.  Seeds are fixed: they never change label.

A re-grow solves only the labels whose systems changed (:class:`WalkMemo`,
:mod:`.grow_walk_plan`): every other label keeps the solution it had, which is what a full walk
gives it (its system is the same), so the re-grow equals a full grow voxel for voxel.  The walk
honours ``cancel`` between labels and every few solver iterations, and reports its share of
``progress``.

>>> import numpy as np
>>> lab = np.zeros((1, 1, 12), np.int32); lab[..., 4:] = 1          # flood boundary at 4
>>> img = np.zeros((1, 1, 12), np.float32); img[..., 8:] = 50.0    # the edge is at 8
>>> fixed = np.zeros(lab.shape, bool); fixed[..., 0] = fixed[..., -1] = True
>>> refine_band(lab, fixed, img, width=5, scale=2.0)[0, 0].tolist()
[0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1]
"""

from __future__ import annotations

import numpy as np

from .errors import Cancelled, SegmentationError
from .grow_delegate import DelegatingGrow
from .grow_kernels import FREE
from .grow_walk_kernels import STATE, pcg_steps, vote, walk_system, warm
from .grow_walk_plan import Solved, WalkMemo, boundary_band, dilated, grown, plan_walk, within  # noqa: F401

BASE = "adaptive"
# Chosen on tuning-7 only (the 33 seen cases; adaptive beside each variant in one process,
# round 0 / round 5 / drops, adaptive 0.6849 / 0.7928 / 38; docs/grow.md "A walk on the
# boundary band where several objects touch"): width 1 / scale 1.5 0.6884 / 0.8019 / 42, width 1
# / 2 0.6885 / 0.8058 / 41, width 1 / 1 0.6872 / 0.8039 / 39, width 2 / 2 0.6779 / 0.8081 / 43,
# width 2 / 1.5 0.6815 / 0.8093 / 36, **width 2 / 1 0.6830 / 0.8101 / 35**, width 2 / 0.7
# 0.6844 / 0.8047 / 39, width 3 / 1.5 0.6681 / 0.8048 / 33.  Two objects walked too (MIN_OBJECTS
# 2, width 2 / 1): 0.6786 / 0.8037 / 36 — MNI grey/white falls 0.821 -> 0.604 (the walk hands the
# thin grey ribbon to the white matter, GROWRW's finding again).
MIN_OBJECTS = 3   # object values seeded (background excluded) before the walk runs
WIDTH = 2         # band half-width in voxels
SCALE = 1.0       # intensity step (noise steps) at which an edge's weight falls to 1/e
WALK_SHARE = 0.2  # the walk's part of a grow's progress bar (the flood has the rest)
CANCEL_STEPS = 25  # conjugate-gradient iterations between two cancel checks


def _solve_label(labels, band, intensity, value, box, opts, check, barred=None):
    """Label ``value``'s system on ``box`` (its band voxels within ``width + 1`` of it, less
    those ``barred`` for it), solved with ``check()`` every :data:`CANCEL_STEPS` iterations: a
    :class:`.grow_walk_plan.Solved`."""
    shape, pad = labels.shape, int(opts["width"]) + 1
    # ``box`` is the label's bounding box grown by ``pad``: every voxel of the label lies inside
    # it, so its dilation on ``box`` alone is exact (no wider crop to dilate and cut back)
    near = dilated(labels[box] == value, pad)
    inside = band[box] & near
    if barred is not None:   # a voxel barred for this label is its Dirichlet 0: never its vote
        inside &= barred[box] != value
    count = int(np.count_nonzero(inside))
    if count == 0:
        return Solved(box)
    if count >= 2**31 - 1:   # the system's neighbour indices are int32
        raise SegmentationError(f"the walk's system for one object has {count} unknowns; it "
                                "takes fewer than 2**31: grow a crop, or use method 'adaptive'")
    crop = grown(box, 1, shape)                     # the unknowns' face neighbours
    inside_crop = np.zeros(tuple(s.stop - s.start for s in crop), bool)
    inside_crop[within(box, crop)] = inside
    at, nb, wt, deg, rhs, prob = walk_system(
        np.asarray(inside_crop.shape, np.int64), inside_crop.ravel(),
        np.ascontiguousarray(labels[crop]).ravel(), np.ascontiguousarray(intensity[crop]).ravel(),
        value, 1.0 / (opts["scale"] ** 2), np.array([s.start for s in crop], np.int64),
        np.asarray(shape, np.int64))
    work, state = np.zeros((4, prob.size)), np.zeros(STATE)   # prob[-1]: the 0 row
    while not pcg_steps(nb, wt, deg, rhs, prob, work, state, opts["tol"], opts["maxiter"],
                        CANCEL_STEPS):
        check()
    prob = prob[:-1]
    prob[deg == 0.0] = np.nan      # an unknown with no conducting neighbour: no vote, it keeps its label
    return Solved(box, at, prob)


def _combine(labels, solved):
    """Each band voxel's label of highest probability over ``solved`` (label ->
    :class:`.grow_walk_plan.Solved`; the lowest label on a tie)."""
    best_p = np.full(labels.size, -1.0)
    best_l = np.ascontiguousarray(labels).ravel().copy()
    for value in sorted(solved):
        vote(best_p, best_l, solved[value].at, solved[value].prob, value)
    return best_l.reshape(labels.shape)     # only band voxels are unknowns: the rest is labels


def refine_band(labels, fixed, intensity, *, width=1, scale=2.0, tol=1e-3, maxiter=300,
                skip=None, memo=None, cancel=None, progress=None, barred=None):
    """Labels with the band around the boundaries re-decided by a random walker.

    Parameters
    ----------
    labels : ndarray of int, 3D
        The flood's labels as indices ≥ 0 (-1 = none: kept as it is, does not conduct).
    fixed : ndarray of bool
        Voxels that keep their label (seeds, locked voxels).
    intensity : ndarray of float
        The smoothed image in noise steps (what the edge weights compare).
    width : int
        Band half-width in voxels (1: the voxels on a face between two labels).
    scale : float
        Intensity step (noise steps) at which an edge's weight falls to 1/e.
    tol, maxiter : the conjugate gradients' relative residual and iteration cap.
    skip : int, optional
        A label (the background's index) whose faces are not walked: only faces between two
        other labels make the band.
    memo : WalkMemo, optional
        The last call's solutions (updated in place once this call has finished): only the
        labels whose systems a change reaches are solved again (:mod:`.grow_walk_plan`); the
        result is the same as without it, voxel for voxel.
    cancel : callable() -> bool, optional
        Checked between labels and every :data:`CANCEL_STEPS` solver iterations; True raises
        :class:`.errors.Cancelled` (``memo`` then stays as the last finished call left it).
    progress : callable(fraction), optional
        Called with 0..1 as the labels are solved.
    barred : ndarray of int like ``labels``, optional
        Per voxel the label index barred from it (-1: none): a barred voxel is left out of that
        label's unknowns (probability 0 for it), so the walk never gives it that label.

    Returns
    -------
    ndarray like ``labels``; voxels outside the band, fixed ones and unlabelled ones unchanged.

    Each label's walk is solved only where it can matter: on the band voxels within
    ``width + 1`` voxels of that label, inside the label's bounding box (so a voxel takes part
    in the systems of the two or three labels around it, not in all of them).  A band voxel
    takes the label of highest probability (the lowest index on a tie).
    """
    def check():
        if cancel is not None and cancel():
            raise Cancelled("grow cancelled")

    labels = np.asarray(labels)
    fixed = np.asarray(fixed, bool)
    opts = {"width": width, "scale": scale, "tol": tol, "maxiter": maxiter}
    key = (labels.shape, width, scale, tol, maxiter, skip)
    check()
    barred = None if barred is None else np.asarray(barred)
    band, work, solved = plan_walk(labels, fixed, memo, key, intensity, width, skip, barred)
    for done, (value, box) in enumerate(sorted(work.items())):
        check()
        solved[value] = _solve_label(labels, band, intensity, value, box, opts, check, barred)
        if progress is not None:
            progress((done + 1) / len(work))
    if progress is not None:
        progress(1.0)
    if memo is not None:
        memo.key, memo.intensity, memo.band, memo.solved = key, intensity, band, solved
        memo.labels, memo.fixed, memo.systems = labels.copy(), fixed.copy(), len(work)
        memo.barred = None if barred is None else barred.copy()
    if not any(s.at.size for s in solved.values()):
        return labels
    return _combine(labels, solved)


def walks(values, background) -> bool:
    """Whether a grow with these seed values re-decides its band: at least
    :data:`MIN_OBJECTS` object values (the background value excluded)."""
    return len([v for v in values if background is None or int(v) != int(background)]) \
        >= MIN_OBJECTS


class WalkGrow(DelegatingGrow):
    """The ``"adaptive-walk"`` grow body: one ``"adaptive"`` grower, then :func:`refine_band`
    on its labels where :func:`walks` says so, re-solving only what changed since the last
    walk (:class:`WalkMemo`).

    ``grower_class`` is :class:`.grow.SeedGrower` (passed in: this module does not import
    :mod:`.grow`); ``options`` are the adaptive options it reads."""

    base_method = BASE

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options)
        self.memo = WalkMemo()
        self._intensity = None    # the flood's smoothed intensity, one array for the memo

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=(), barrier=None):
        """The adaptive grow of ``seeds``, its band re-decided when :func:`walks` (``values``
        and ``existing`` as :meth:`.grow.SeedGrower.grow` checked them; the other arguments are
        its own; ``barrier``, per voxel an object value barred from it, goes to the flood, and
        the flood's barred label indices to the walk)."""
        warm()           # the walk's kernels compile with the flood's, whatever the seeds
        walk = walks(values, background)
        share = 1.0 - WALK_SHARE if walk else 1.0
        flood = (lambda f: progress(share * f)) if progress and walk else progress
        bar = {} if barrier is None else {"barrier": barrier}
        out = self.base.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                             progress=flood, cancel=cancel, model_only=model_only, **bar)
        if not walk:
            return out
        base, run = self.base, self.base._last
        grid = base._grid
        if self._intensity is None:
            self._intensity = base._ir[:, 0].reshape(grid)
        fixed = (run["state"] != FREE).reshape(grid)
        barred = run.get("barred")
        label = refine_band(run["label"].reshape(grid), fixed, self._intensity, width=WIDTH,
                            scale=SCALE, memo=self.memo, cancel=cancel,
                            barred=None if barred is None else barred.reshape(grid),
                            progress=(lambda f: progress(share + WALK_SHARE * f))
                            if progress else None)
        return base._compose(run, label.ravel(), seeds, existing, background)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-walk"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return WalkGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
