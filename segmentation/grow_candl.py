"""``"candl"``: the vote of ``"vote"`` where the two helpers are trusted, ``"adaptive"`` elsewhere.

``"vote"`` (:mod:`.grow_vote`) lets ``"sobel-watershed"`` and ``"growcut"`` outvote
``"adaptive"`` per voxel where the two agree with each other.  It took the lesions, vertebrae
and cells that the marker watershed wins after corrections (docs/grow.md "A consensus of
differently-built grows"), but two weak helpers that share a failure overrule the strong
member wholesale: the MNI grey/white ribbon (−0.21 after 5 rounds), a lesion the watershed's
background marker floods at round 0 (brain MR lesion: watershed 0.013, vote 0.479 against
adaptive's 0.545).  Those are objects the helpers get *wholly* wrong, not at the rim.

The rule here: a helper majority may move a voxel from one label to another only where both
labels are *trusted* — an object value is trusted when each helper's region of that value
overlaps ``adaptive``'s with a Dice of at least :data:`TRUST` (the background is always
trusted: it is what is left).  Where the helpers agree with ``adaptive`` on an object as a
whole, their consensus corrects its boundary; where they do not, ``adaptive`` stands.  The rest
is ``"vote"``'s: islands of taken voxels with no seed of their own value go back, the helpers
grow coarse above :data:`.grow_vote.COARSE_ABOVE` voxels, seeds keep their value, walled-off
voxels are never voted over, and the result is a function of the members' outputs (after
``reset_front()`` a fresh grower's, voxel for voxel).  Measured: docs/grow.md "A vote the
helpers must earn" — on tuning-7 it gains after 5 rounds (+0.0096) but drops in more rounds
than ``"adaptive"`` (41 against 38) and loses on the editor walkthrough's first grow (−0.015),
so it is selectable, not a candidate.
"""

from __future__ import annotations

import numpy as np

from .errors import SegmentationError
from .grow_features import as_grid
from .grow_vote import COARSE_ABOVE, VoteGrow, majority, return_islands

TRUST = 0.4   # Dice of a helper's object against adaptive's at which its votes count (tuning-7)


def trusted_values(base, helpers, values, trust=TRUST):
    """The object values (of ``values``, label values as in ``base``; 0 excluded) whose region
    in every one of ``helpers`` overlaps ``base``'s with a Dice ≥ ``trust``."""
    out = set()
    for v in values:
        v = int(v)
        if v == 0:
            continue
        mine = base == v
        n_mine = int(np.count_nonzero(mine))
        ok = True
        for h in helpers:
            theirs = h == v
            both = int(np.count_nonzero(mine & theirs))
            total = n_mine + int(np.count_nonzero(theirs))
            if total == 0 or 2.0 * both / total < trust:
                ok = False
                break
        if ok:
            out.add(v)
    return out


def gated_majority(base, first, second, trust=TRUST):
    """(votes, taken): :func:`.grow_vote.majority` of the three label arrays, kept only where
    the label it leaves and the label it takes are both 0 or trusted
    (:func:`trusted_values`)."""
    votes, taken = majority(base, first, second)
    if not taken.any():
        return votes, taken
    values = np.union1d(np.unique(base[taken]), np.unique(votes[taken]))
    ok = np.array(sorted(trusted_values(base, (first, second), values, trust) | {0}),
                  dtype=base.dtype)
    keep = taken & np.isin(base, ok) & np.isin(votes, ok)
    undo = taken & ~keep
    votes[undo] = base[undo]
    return votes, keep


class CandlGrow(VoteGrow):
    """The ``"candl"`` grow body: :class:`.grow_vote.VoteGrow`'s members and rules, its
    majority gated by :func:`gated_majority`."""

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None,
                 trust=TRUST, base_method=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options,
                         islands=True, coarse_above=COARSE_ABOVE)
        self.trust = float(trust)
        if base_method is not None:   # the adaptive member grown by another method (the study)
            self.base = grower_class(image, spacing=spacing, mask=mask, method=base_method)

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """The gated vote of the members' grows of ``seeds`` (``values`` and ``existing`` as
        :meth:`.grow.SeedGrower.grow` checked them; the other arguments are its own)."""
        part = (lambda lo, hi: (lambda f: progress(lo + (hi - lo) * f))) if progress \
            else (lambda lo, hi: None)
        base = self.base.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                              progress=part(0.0, 0.6), cancel=cancel, model_only=model_only)
        try:
            first, second = self._helper_labels(seeds, background=background, labels=labels,
                                                overwrite=overwrite, cancel=cancel,
                                                model_only=model_only)
        except SegmentationError:   # a helper cannot grow these seeds (coarse grid): adaptive
            return base
        grid_base = as_grid(base)
        votes, taken = gated_majority(grid_base, first.astype(base.dtype, copy=False),
                                      second.astype(base.dtype, copy=False), self.trust)
        held = {int(v) for v in model_only}
        locked = self._locked(existing, [v for v in values if v not in held], overwrite)
        if locked.any():
            votes[locked & taken] = grid_base[locked & taken]
            taken &= ~locked
        votes = return_islands(votes, grid_base, taken, as_grid(np.asarray(seeds)), background)
        if progress is not None:
            progress(1.0)
        return votes.reshape(base.shape)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"candl"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return CandlGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
