"""The ``"sobel-watershed"`` grow method: scikit-image's marker watershed on the Sobel gradient.

The same flood as the correction benchmark's ``watershed`` peer (``skimage.filters.sobel`` of
the image, ``skimage.segmentation.watershed`` from the seeds, 1-connected) under the grow
contract of :class:`.grow.SeedGrower`: seed voxels keep their value, the ``background`` value
becomes 0, a mask and kept ``labels`` wall the flood in (they are the watershed's ``mask``), and
``model_only`` seeds do not grow.  It has no object models and no incremental re-grow: every
grow is a full flood on the gradient computed once per grower.  It is a candidate of the
``"auto"`` choice (:mod:`.grow_auto`), which measured where it beats ``"adaptive"``
(docs/grow.md "A choice by seed cross-validation").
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
             progress=None, cancel=None, model_only=()):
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
        if cancel is not None and cancel():
            raise Cancelled("grow cancelled")
        if progress is not None:
            progress(1.0)
        run = {"values": vals, "locked": locked}
        # watershed label k is value k - 1; 0 (walled off, unreached) reads the appended 0
        return p._compose(run, flood.ravel().astype(np.int64) - 1, seeds, existing, background)
