"""``"adaptive-fill"``: the default ``"adaptive-walk"`` grow, each object's rim filled out where
the plain |ΔI| path (``"growcut"``) gives it the voxel and the voxel looks like its seeds.

Why (docs/grow.md, "Rims the models refuse, filled where growcut agrees"): on tuning-9 the
default's round-0 errors are mostly an object's own voxels left to the background (obj→bg:
CHO nuclei t0 18 137 of 18 682 wrong voxels, the synthetic 3D nuclei 2 557 of 2 827, the real
3D nuclei 16 802 of 19 614, ROBEX 11 063 of 11 725): the object models, fitted on three small
discs at each object's core, refuse its darker parts and rims.  Slicer's cheapest |ΔI| path
has no models and takes them (it labels those voxels the object), but it also floods where the
models were right (shared CT organs, the lesions).  So a voxel the walk left unlabelled (0:
the background, or nothing) goes to object V when all three hold:

1. ``"growcut"``, grown from the same seeds, gives it V;
2. a face neighbour of it is V in the walk's grow (only the rim: one face step);
3. its intensity is near V's seed voxels, against the background's seed voxels, each measured
   in its own spread (median and 1.4826 × MAD): ``|I - m_V| / s_V < CLOSER · |I - m_bg| / s_bg``
   with :data:`CLOSER` = 0.5 (a correction disc moves a median less than a mean).

Seed voxels never change (a background seed stays background); with no background seed there
is nothing to compare with and the walk's grow stands.  ``model_only`` objects are not filled.

It is a deterministic function of the seeds and the cached features: the walk grower continues
its front as ``"adaptive-walk"`` does, the growcut grow is a full flood every time, so after
``reset_front()`` a grow is what a fresh grower gives.

Tried in session 12 and not posted as a candidate: on tuning-9 it passed T (round 5 0.8175
against the default's 0.8170, drops 47 against 48) and W, but its first grow at 256³ took 2.68×
the watershed's CPU (S asks ≤ 2×) — the growcut flood is full on every grow.

>>> walked = np.array([[[0, 1, 0, 0]]]); cut = np.array([[[1, 1, 1, 1]]])
>>> img = np.array([[[9., 10., 10., 0.]]]); seeds = np.array([[[0, 1, 0, 2]]])
>>> fill_rims(walked, cut, img, seeds, objects=[1], background=2).tolist()
[[[1, 1, 1, 0]]]
"""

from __future__ import annotations

import numpy as np

from .grow_delegate import DelegatingGrow
from .grow_features import as_grid

BASE = "adaptive-walk"
FILLER = "growcut"
# Chosen on tuning-9 only (docs/grow.md "Rims the models refuse ..."; interactive_bench's
# protocol, the default adaptive-walk r0 / r5 / drops 0.6953 / 0.8170 / 48 over the 39 cases):
# mean/SD, CLOSER 1.0: 0.7075 / 0.8232 / 53; mean/SD 0.5: 0.7038 / 0.8190 / 55; median/MAD 1.0:
# 0.7071 / 0.8156 / 42; **median/MAD 0.5: 0.7046 / 0.8175 / 47** (the one within T: r5 >= the
# default's, drops <= its + 1).  At round 0 only (mean/SD 1.0): a rim of 2 face steps 0.7097
# (6 cases lower than the default, against 4), no intensity test 0.7058 (15 cases lower).
CLOSER = 0.5
ROBUST = True    # the seeds' centre and spread as median and 1.4826 × MAD (else mean and SD)
_TINY = 1e-6   # a spread of one voxel value (one seed voxel, a flat background): no division by 0


def _face_neighbour_is(walked, cut):
    """True where a face neighbour of the voxel holds, in ``walked``, the voxel's ``cut`` value."""
    out = np.zeros(walked.shape, bool)
    for axis in range(walked.ndim):
        n = walked.shape[axis]
        if n < 2:
            continue
        lo = [slice(None)] * walked.ndim
        hi = [slice(None)] * walked.ndim
        lo[axis], hi[axis] = slice(0, n - 1), slice(1, n)
        lo, hi = tuple(lo), tuple(hi)
        out[lo] |= walked[hi] == cut[lo]     # the neighbour after
        out[hi] |= walked[lo] == cut[hi]     # the neighbour before
    return out


def _spread(values):
    """(centre, spread) of seed intensities: :data:`ROBUST` picks median/MAD or mean/SD."""
    if ROBUST:
        centre = float(np.median(values))
        return centre, max(1.4826 * float(np.median(np.abs(values - centre))), _TINY)
    return float(values.mean()), max(float(values.std()), _TINY)


def fill_rims(walked, cut, image, seeds, *, objects, background, closer=None):
    """``walked`` with the rim voxels of :mod:`this module <.grow_fill>`'s rule given to the
    object ``cut`` gives them: unlabelled (0) in ``walked``, not a seed, next to that object in
    ``walked`` (a face neighbour), and near its seeds' intensities against the background
    seeds' (rule 3 of the module; ``closer``: :data:`CLOSER` when None).  Only ``objects`` are filled; ``walked``
    itself when no background seed exists.  All arrays share one shape (3D, or 2D)."""
    closer = CLOSER if closer is None else float(closer)
    image, seeds = np.asarray(image), np.asarray(seeds)
    if background is None or not objects:
        return walked
    bg = image[seeds == background]
    if bg.size == 0:
        return walked
    mu_bg, sd_bg = _spread(bg.astype(np.float64))
    cand = (walked == 0) & (seeds == 0) & np.isin(cut, list(objects))
    if not cand.any():
        return walked
    cand &= _face_neighbour_is(walked, cut)
    at = np.flatnonzero(cand)
    if at.size == 0:
        return walked
    value = cut.reshape(-1)[at]
    x = image.reshape(-1)[at].astype(np.float64)
    keep = np.zeros(at.size, bool)
    for v in np.unique(value):
        mine = value == v
        own = image[seeds == v]
        if own.size == 0:
            continue
        mu, sd = _spread(own.astype(np.float64))
        keep[mine] = np.abs(x[mine] - mu) / sd < closer * np.abs(x[mine] - mu_bg) / sd_bg
    out = walked.copy()
    out.reshape(-1)[at[keep]] = value[keep]
    return out


class FillGrow(DelegatingGrow):
    """The ``"adaptive-fill"`` grow body: an ``"adaptive-walk"`` grower (``self.base``, whose
    front :meth:`reset_front` and ``last_was_incremental`` answer for) and a ``"growcut"``
    grower on the image (a full flood every grow).  ``grower_class`` is
    :class:`.grow.SeedGrower` (passed in: this module does not import :mod:`.grow`);
    ``options`` are the adaptive options the walk grower reads."""

    base_method = BASE

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options)
        self.filler = grower_class(image, spacing=spacing, mask=mask, method=FILLER)
        self.image = as_grid(np.asarray(image))   # the seeds' intensities (a view, no copy)
        self.last_filled = 0   # voxels the last grow's rule added

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The ``"adaptive-walk"`` grow of ``seeds``, its rims filled by :func:`fill_rims`
        (``values`` and ``existing`` as :meth:`.grow.SeedGrower.grow` checked them; the other
        arguments are its own)."""
        del existing
        kw = {"background": background, "labels": labels, "overwrite": overwrite,
              "cancel": cancel, "model_only": model_only}
        walked = self.base.grow(seeds, progress=progress, **kw)
        self.last_filled = 0
        skip = {int(v) for v in model_only}
        objects = [int(v) for v in values
                   if (background is None or int(v) != background) and int(v) not in skip]
        if background is None or not objects:
            return walked
        self.filler.reset_front()
        cut = self.filler.grow(seeds, **kw)
        shape = walked.shape
        out = fill_rims(as_grid(walked), as_grid(np.asarray(cut)), self.image,
                        as_grid(np.asarray(seeds)), objects=objects, background=background)
        self.last_filled = int(np.count_nonzero(out != as_grid(walked)))
        return out.reshape(shape)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-fill"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return FillGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
