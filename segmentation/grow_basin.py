"""``"adaptive-basin"``: ``"adaptive-agree"``, and a background stroke takes a lone object's
voxels only where the Sobel watershed's background takes them too.

Why (docs/grow.md, "Corrections bounded by the watershed's basins"): on tuning-9 (the 39 seen
cases) 31 of the default's 48 drops are on the 13 one-object cases, and every one of them is a
new stroke's own reach: the voxels that went wrong lie in a changed region touching the new
disc (a locality rule would remove none of them).  About two thirds are a background disc,
painted on a false positive next to the lesion, flooding the lesion's own voxels from its edge;
the rest an object disc leaking into the background.  The Sobel marker watershed has 7 drops
on those 13 cases — a disc floods only its own basin — but it fails outright on some lesions
(it keeps little more than the seeds: the brain MR lesion, lung GTV 2 and the ROBEX brain at
round 0, lung GTV 1 after one round).  ``"adaptive-agree"`` already cuts the object's leaks to
the watershed's object where the two agree; it cannot undo a background disc's flood.

The rule, where exactly one object value ``v`` is seeded and the ``"adaptive-walk"`` object
``W`` and the ``"sobel-watershed"`` object ``S`` agree (Dice ≥ :data:`.grow_agree.AGREE`, as
``"adaptive-agree"``): ``B`` is the ``"adaptive-walk"`` object grown (full flood) from the seeds
less the background *strokes* (26-connected background seeds of at least
:data:`.grow_bgedge.MIN_VOXELS` voxels; single background dots stay; with no dot left, ``B``
grows with no background); the object is
``(W ∪ B) ∩ S`` and its seeds.  So a background stroke removes a voxel from the object only
where the watershed gives it to the background too (its reach ends at the watershed's basin
edge), and the object keeps only what the watershed gives it (agree's cut).  Where the two do
not agree, and with two or more object values, it is ``"adaptive-walk"`` voxel for voxel.  No
parameter of its own: the agreement level and the stroke size are those of ``"adaptive-agree"``
and ``"adaptive-bgedge"``, chosen on tuning-8.

It is a deterministic function of the seeds and the cached features: the walk grower continues
its front as ``"adaptive-walk"`` does, the watershed and ``B`` are full floods every time, so
after ``reset_front()`` a grow is what a fresh grower gives.  Seeds never change label.

>>> import numpy as np
>>> seeds = np.zeros((5, 1, 1), int); seeds[0] = 9; seeds[3:5] = 9   # a dot and a stroke
>>> background_strokes(seeds, 9).ravel().tolist()
[False, False, False, True, True]
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

from . import grow_agree
from .grow_bgedge import MIN_VOXELS
from .grow_lone import lone_object

BASE = "adaptive-walk"


def background_strokes(seeds, background):
    """Boolean mask of the background seeds in 26-connected components of at least
    :data:`.grow_bgedge.MIN_VOXELS` voxels (the strokes; single dots are left out)."""
    on_bg = np.asarray(seeds) == background
    comps, n = ndi.label(on_bg, np.ones((3,) * on_bg.ndim, bool))
    if n == 0:
        return on_bg
    big = np.bincount(comps.ravel()) >= MIN_VOXELS
    big[0] = False
    return big[comps]


def bounded_object(walked, bare, shed, seeds, value):
    """``walked`` with object ``value`` set to ``(walked ∪ bare) ∩ shed`` (each the voxels
    that grow gives ``value``) and ``value``'s seeds; other labels' voxels as in ``walked``
    (a voxel that only ``bare`` gave ``value`` comes from the background)."""
    keep = (((walked == value) | (bare == value)) & (shed == value)) | (np.asarray(seeds) == value)
    out = walked.copy()
    out[walked == value] = 0
    out[keep] = value
    return out


class BasinGrow(grow_agree.AgreeGrow):
    """The ``"adaptive-basin"`` grow body: :class:`.grow_agree.AgreeGrow`'s walk and watershed
    growers, and a second ``"adaptive-walk"`` grower (made on the first grow that needs it) for
    the object grown without the background strokes."""

    base_method = BASE

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options)
        self._make_bare = lambda: grower_class(image, spacing=spacing, mask=mask, method=BASE,
                                               **{k: v for k, v in (options or {}).items()
                                                  if v is not None})
        self.bare = None
        self.last_bounded = False   # whether the last grow applied the rule

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=(), **extra):
        """The ``"adaptive-walk"`` grow of ``seeds``; a lone object bounded by
        :func:`bounded_object` where the walk and the watershed agree (the arguments as
        :meth:`.grow.SeedGrower.grow` checked them)."""
        del existing
        kw = {"background": background, "labels": labels, "overwrite": overwrite,
              "cancel": cancel, "model_only": model_only}
        walked = self.base.grow(seeds, progress=progress, **kw, **extra)
        self.last_agreement, self.last_bounded = None, False
        if not lone_object(values, background) or model_only:
            return walked
        value = next(int(v) for v in values if background is None or int(v) != background)
        shed = self.shed.grow(seeds, **kw)
        self.last_agreement = grow_agree.dice_of(walked == value, shed == value)
        if self.last_agreement < grow_agree.AGREE:
            return walked
        self.last_bounded = True
        strokes = background_strokes(seeds, background) if background is not None else None
        if strokes is None or not strokes.any():
            return bounded_object(walked, walked, shed, seeds, value)
        if self.bare is None:
            self.bare = self._make_bare()
        self.bare.reset_front()   # a full flood: B is a function of the seeds alone
        bare_seeds = np.where(strokes, 0, seeds)
        # every background seed in a stroke (no dots): B grows with no background at all
        bare_kw = kw if (bare_seeds == background).any() else {**kw, "background": None}
        bare = self.bare.grow(bare_seeds, **bare_kw)
        return bounded_object(walked, bare, shed, seeds, value)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-basin"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return BasinGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
