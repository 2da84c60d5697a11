"""The ``"sobel-watershed"`` grow method: scikit-image's marker watershed on the Sobel gradient.

The same flood as the correction benchmark's ``watershed`` peer (``skimage.filters.sobel`` of
the image, ``skimage.segmentation.watershed`` from the seeds, 1-connected) under the grow
contract of :class:`.grow.SeedGrower`: seed voxels keep their value, the ``background`` value
becomes 0, a mask and kept ``labels`` wall the flood in (they are the watershed's ``mask``), and
``model_only`` seeds do not grow.  It has no object models and no incremental re-grow: every
grow is a full flood on the gradient computed once per grower.  It is a candidate of the
``"auto"`` choice (:mod:`.grow_auto`), which measured where it beats ``"adaptive"``
(docs/grow.md "A choice by seed cross-validation").

A barrier (``barrier=``: voxels one object may not take) cannot be said to skimage's watershed,
which has one mask for all markers.  So it floods once without it, then every voxel an object
took although it is barred for it is flooded again by the other labels alone (a second
watershed whose mask leaves that object's voxels out, so no path crosses it): it goes to a
neighbour, the background, or stays 0 where only that object touches it
(:func:`reflood_barred`).  Unlike the flood's barrier (:mod:`.grow_kernels`) the first pass may
still have carried the object *through* its barred voxels to the far side; those voxels stay
its.
"""

from __future__ import annotations

import numpy as np

from .errors import Cancelled, SegmentationError
from .grow_features import as_grid


class WatershedGrow:
    """The ``"sobel-watershed"`` body of a :class:`.grow.SeedGrower` (its checks, mask, locking
    and output composition are the grower's; the flood is skimage's)."""

    def __init__(self, grower, image):
        self.grower = grower
        self._image = image          # the validated float32 image, 2D or 3D as given
        self._relief = None
        self.last_was_incremental = False

    def _gradient(self):
        """skimage's Sobel magnitude of the image as given (a 2D image as one slice)."""
        if self._relief is None:
            from skimage.filters import sobel

            relief = sobel(self._image)
            self._relief = as_grid(relief)
            self._image = None   # the gradient is all the flood reads from now on
        return self._relief

    def reset_front(self):
        """Nothing to reset: every grow is a full flood."""

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=(), barrier=None):
        """Flood the seeds on the gradient; labels in the seeds' values (background → 0).
        ``seeds``, ``values`` (the seed values) and ``existing`` (the labels on the 3D grid) as
        :meth:`.grow.SeedGrower.grow` checked them; the other arguments are its own."""
        from skimage.segmentation import watershed

        p = self.grower
        if cancel is not None and cancel():
            raise Cancelled("grow cancelled")
        model_only = tuple(sorted({int(v) for v in model_only} & set(values) - {background}))
        growing = [v for v in values if v not in model_only]
        locked = p._locked(None if overwrite else existing, growing)
        vals = np.asarray(values)
        grid_seeds = as_grid(seeds)
        pushed = (grid_seeds != 0) & ~locked
        if model_only:
            pushed &= ~np.isin(grid_seeds, model_only)
        if not pushed.any():
            raise SegmentationError("no seeds inside the mask (or outside the kept labels)")
        if background is not None and not np.any(pushed & (grid_seeds != background)):
            raise SegmentationError("no object seeds inside the mask (or outside the kept "
                                    "labels): paint inside the area that may grow")
        markers = np.zeros(p._grid, np.int32)
        markers[pushed] = np.searchsorted(vals, grid_seeds[pushed]) + 1
        relief = self._gradient()
        if progress is not None:
            progress(0.25)
        flood = watershed(relief, markers=markers, mask=~locked if locked.any() else None)
        if barrier is not None:
            from .grow import barred_labels

            flood = reflood_barred(flood, relief, barred_labels(barrier, values), pushed,
                                   ~locked)
        if cancel is not None and cancel():
            raise Cancelled("grow cancelled")
        if progress is not None:
            progress(1.0)
        run = {"values": vals, "locked": locked}
        # watershed label k is value k - 1; 0 (walled off, unreached) reads the appended 0
        return p._compose(run, flood.ravel().astype(np.int64) - 1, seeds, existing, background)


def reflood_barred(flood, relief, barred, seeds, free):
    """``flood`` (watershed labels, value index + 1; 0 none) with each voxel that a label took
    although ``barred`` (flat label index per voxel, -1 none; or None) bars it, and that is no
    seed, flooded again from the other labels' voxels on ``relief`` inside ``free``, never
    through that label's own voxels; 0 where no other label reaches it."""
    if barred is None:
        return flood
    from skimage.segmentation import watershed

    bar = barred.reshape(flood.shape)
    flood = flood.copy()
    for b in np.unique(bar[bar >= 0]):
        taken = (flood == b + 1) & (bar == b) & ~seeds
        if not taken.any():
            continue
        mask = free & ((flood != b + 1) | taken)
        markers = np.where(mask & ~taken, flood, 0).astype(np.int32)
        again = watershed(relief, markers=markers, mask=mask)
        flood[taken] = again[taken]
    return flood
