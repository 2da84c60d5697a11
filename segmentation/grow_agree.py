"""``"adaptive-agree"``: the default ``"adaptive-walk"`` grow; a lone object is kept to the
voxels the Sobel watershed gives it too, where the two grows agree.

Why (docs/grow.md, "A lone object cut where the watershed disagrees"): on the one-object cases
of tuning-8 (lesions, GTVs, the hippocampus, the head brain) the default's errors are mostly
background taken by the object — a front that leaks through a weak rim the relief does not see
across thick slices (lung1 73 of its 73 error voxels at round 0, brain2 711 of 746, breast1 84
of 86) — and the background's correction discs then flood back into the lesion (drops).  The
plain marker watershed on the Sobel gradient stops at those rims, but on some lesions it fails
outright (it keeps little more than the seeds: brain MR lesion, lung GTV 2 at round 0, GTV 1
after corrections).  So where exactly one object value is seeded, both grow; if their objects
agree (Dice ≥ :data:`AGREE`), the object is cut to the voxels both give it (its seeds always
stay); otherwise the default's grow stands.  With two or more object values it is
``"adaptive-walk"`` voxel for voxel.

It is a deterministic function of the seeds and the cached features: the walk grower continues
its front as ``"adaptive-walk"`` does, the watershed is a full flood every time, so after
``reset_front()`` a grow is what a fresh grower gives.  Seeds never change label.

>>> round(dice_of(np.array([1, 1, 0, 0], bool), np.array([1, 0, 0, 0], bool)), 4)
0.6667
"""

from __future__ import annotations

import numpy as np

from .grow_delegate import DelegatingGrow
from .grow_lone import lone_object

BASE = "adaptive-walk"
# Chosen on tuning-8 only: its 12 one-object cases (the only ones it changes), round 0 / round 5
# / drops, the default 0.7453 / 0.8021 / 28 (docs/grow.md "A lone object cut where the watershed
# disagrees"): cut at agreement 0.35 0.7601 / 0.8012 / 18 (brain MR lesion 0.699 -> 0.424),
# **0.5 0.7601 / 0.8217 / 19**, 0.6 0.7500 / 0.8108 / 20, 0.7 0.7500 / 0.8117 / 24 (brain2's gain
# lost above 0.5); the watershed's object outright at 0.5 0.7263 / 0.7891 / 14; the union at 0.7
# 0.7209 / 0.7980 / 29.
AGREE = 0.5


def dice_of(a, b) -> float:
    """Dice of two boolean masks (1.0 when both are empty)."""
    total = int(np.count_nonzero(a)) + int(np.count_nonzero(b))
    return 2.0 * int(np.count_nonzero(a & b)) / total if total else 1.0


def cut_to_agreement(walked, shed, seeds, value, agree=None):
    """``walked`` with object ``value``'s voxels that ``shed`` does not give it set to 0, when
    the two objects' Dice is ≥ ``agree``; ``walked`` itself otherwise.  Voxels seeded with
    ``value`` keep it (``agree``: :data:`AGREE` when None)."""
    mine, theirs = walked == value, shed == value
    if dice_of(mine, theirs) < (AGREE if agree is None else agree):
        return walked
    out = walked.copy()
    out[mine & ~theirs & (seeds != value)] = 0
    return out


class AgreeGrow(DelegatingGrow):
    """The ``"adaptive-agree"`` grow body: an ``"adaptive-walk"`` grower (``self.base``, whose
    front :meth:`reset_front` and ``last_was_incremental`` answer for: the watershed's grow is
    a full flood every time) and a ``"sobel-watershed"`` grower on the image; the watershed
    grows only for a lone object.  ``grower_class`` is :class:`.grow.SeedGrower` (passed in:
    this module does not import :mod:`.grow`); ``options`` are the adaptive options the walk
    grower reads."""

    base_method = BASE

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options)
        self.shed = grower_class(image, spacing=spacing, mask=mask, method="sobel-watershed")
        self.last_agreement = None   # the last lone-object grow's Dice between the two

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The ``"adaptive-walk"`` grow of ``seeds``, a lone object cut by
        :func:`cut_to_agreement` (``values`` and ``existing`` as :meth:`.grow.SeedGrower.grow`
        checked them; the other arguments are its own)."""
        del existing
        kw = {"background": background, "labels": labels, "overwrite": overwrite,
              "cancel": cancel, "model_only": model_only}
        walked = self.base.grow(seeds, progress=progress, **kw)
        self.last_agreement = None
        if not lone_object(values, background) or model_only:
            return walked
        value = next(int(v) for v in values if background is None or int(v) != background)
        shed = self.shed.grow(seeds, **kw)
        self.last_agreement = dice_of(walked == value, shed == value)
        return cut_to_agreement(walked, shed, np.asarray(seeds), value)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-agree"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return AgreeGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
