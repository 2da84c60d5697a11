"""The ``"auto"`` grow method: a per-grow choice among methods by seed cross-validation.

No method wins everywhere (docs/grow.md): ``"adaptive"`` on CT/MR organs and touching objects,
the plain marker watershed on the Sobel gradient (``"sobel-watershed"``, the benchmark's
``watershed`` peer) on small single lesions and touching nuclei after corrections.  ``"auto"``
asks the seeds themselves which one to use, without any truth:

1. each value's seeds (the background value included) are split into their strokes — the
   3D-connected pieces (26 neighbours) of that value, ordered by their first voxel;
2. fold ``k`` of :data:`FOLDS` leaves out the strokes ``k, k + FOLDS, …`` of every value with
   at least two strokes (each value keeps at least one);
3. every candidate (:data:`CANDIDATES`) grows from the remaining seeds, with the grow's own
   background, labels, mask and model-only seeds;
4. a candidate's score is the mean over folds of the mean over the left-out values of the
   fraction of the left-out voxels it gives their value (background → 0);
5. the best score wins; another candidate must beat ``"adaptive"`` by more than
   :data:`MARGIN` (ties go to ``"adaptive"``).  With no value of two strokes there is nothing to
   hold out and ``"adaptive"`` grows.

Corrections are strokes too, so the choice learns, round after round, where each method erred.
The choice is a function of the grow's inputs (seeds, background, labels, overwrite,
model-only values), cached under their digest: the same seeds give the same choice, whatever
came before.  The grow is then the chosen method's grow on its own grower, which continues its
last front after added strokes as that method alone does (:attr:`last_was_incremental`); after
``reset_front()`` it is a full grow — what a fresh grower gives for these seeds, voxel for
voxel.  Every grow with other seeds chooses again (a live re-grow after a stroke included: it
costs the folds' grows, see docs/grow.md for the measured cost).  On volumes over :data:`CV_MAX_VOXELS` the folds grow on a
grid coarsened by a whole factor per axis (block means; a block takes the value of its last
seed voxel) so that their cost stays bounded.
"""

from __future__ import annotations

import hashlib

import numpy as np
from .errors import Cancelled, SegmentationError
from .grow_features import as_grid
from .seed_ridge import stroke_ids

CANDIDATES = ("adaptive", "sobel-watershed")
DEFAULT_CHOICE = "adaptive"   # the choice when the seeds cannot tell, and the tie winner
FOLDS = 3                     # folds of left-out strokes (each costs one grow per candidate)
MARGIN = 0.2                  # a candidate must beat the default's score by more than this (tuning-2)
EVERY_FOLD = False            # ... and beat it in every fold
SCORE_BACKGROUND = True       # the background value's left-out strokes count in the score
CV_MAX_VOXELS = 1 << 17       # above: the folds grow on a coarsened grid (tuning-2: docs/grow.md)
_CACHE_SIZE = 8


def seed_strokes(seeds, values):
    """value → list of flat-index arrays, one per 3D-connected stroke of that value (26
    neighbours: :func:`.seed_ridge.stroke_ids`), ordered by their first (lowest) flat index.
    ``seeds`` is 3D."""
    flat = seeds.ravel()
    at = np.flatnonzero(flat)                 # ascending, so each stroke's first is its minimum
    held = flat[at]
    ids = stroke_ids(at, held, seeds.shape)
    out = {}
    for v in values:
        mine = held == v
        index, local = at[mine], ids[mine]
        order = np.argsort(local, kind="stable")
        strokes = np.split(index[order], np.flatnonzero(np.diff(local[order])) + 1) \
            if index.size else []
        strokes.sort(key=lambda s: int(s[0]))
        out[v] = strokes
    return out


def folds_of(strokes, folds=None):
    """The folds: a list of {value: flat indices left out}; empty when no value has two
    strokes.  Fold ``k`` of ``folds`` (default :data:`FOLDS`) leaves out strokes
    ``k, k + folds, …`` of every value with ≥ 2."""
    folds = FOLDS if folds is None else folds
    most = max((len(s) for s in strokes.values()), default=0)
    if most < 2:
        return []
    out = []
    for k in range(min(folds, most)):
        left = {v: np.concatenate(s[k::folds]) for v, s in strokes.items()
                if len(s) >= 2 and len(s[k::folds])}
        if left:
            out.append(left)
    return out


def cv_scores(growers, seeds, folds, *, background, kw, check=lambda: None):
    """candidate → score (mean over folds of the mean over left-out values of the fraction of
    left-out voxels given their value), growing each fold's remaining seeds with each grower."""
    per_fold = fold_scores(growers, seeds, folds, background=background, kw=kw, check=check)
    return {name: float(np.mean(f)) for name, f in per_fold.items() if f}


def fold_scores(growers, seeds, folds, *, background, kw, check=lambda: None):
    """candidate → list of its fold scores (the folds where every candidate could grow)."""
    per_fold = {name: [] for name in growers}
    for left in folds:
        train = seeds.copy()
        tr = train.reshape(-1)
        for idx in left.values():
            tr[idx] = 0
        try:
            outs = {}
            for name, grower in growers.items():
                grower.reset_front()
                outs[name] = grower.grow(train, background=background, **kw).reshape(-1)
                check()
        except SegmentationError:   # this fold left an object no seed that may grow: skip it
            continue
        scored = {v: idx for v, idx in left.items() if SCORE_BACKGROUND or v != background}
        for name, out in outs.items():
            fractions = [np.mean(out[idx] == (0 if v == background else v))
                         for v, idx in (scored or left).items()]
            per_fold[name].append(float(np.mean(fractions)))
    return per_fold


def pick(scores, default=DEFAULT_CHOICE, margin=None, per_fold=None):
    """The winning candidate: the best mean score, ``default`` unless beaten by more than
    ``margin`` (default :data:`MARGIN`) — and, with :data:`EVERY_FOLD` and ``per_fold`` given,
    in every fold."""
    margin = MARGIN if margin is None else margin
    if not scores or default not in scores:
        return default
    best = max(scores, key=lambda m: (scores[m], m == default))
    if not scores[best] > scores[default] + margin:
        return default
    if EVERY_FOLD and per_fold is not None and best != default:
        if not all(b > a for a, b in zip(per_fold[default], per_fold[best])):
            return default
    return best


def _digest(*arrays_and_values):
    h = hashlib.blake2b(digest_size=16)
    for a in arrays_and_values:
        if isinstance(a, np.ndarray):
            h.update(str((a.shape, a.dtype.str)).encode())
            h.update(np.ascontiguousarray(a).data)
        else:
            h.update(repr(a).encode())
        h.update(b"|")
    return h.digest()


def _coarse_factor(shape, limit=None):
    """Per-axis whole factors (equal where the axis allows) bringing the grid under ``limit``
    (default :data:`CV_MAX_VOXELS`) voxels; all 1 when it already is."""
    limit = CV_MAX_VOXELS if limit is None else limit
    n = int(np.prod(shape))
    f = 1
    while n / f ** 3 > limit and f < max(shape):
        f += 1
    return tuple(max(1, min(f, s // 4)) if f > 1 else 1 for s in shape)


def _block_mean(a, f):
    """Block means of ``a`` over blocks ``f`` (the trailing partial blocks averaged too)."""
    out = a.astype(np.float32)
    for axis, k in enumerate(f):
        if k == 1:
            continue
        n = out.shape[axis]
        starts = np.arange(0, n, k)
        sums = np.add.reduceat(out, starts, axis=axis)
        counts = np.diff(np.append(starts, n)).astype(np.float32)
        shape = [1] * out.ndim
        shape[axis] = counts.size
        out = sums / counts.reshape(shape)
    return out


def _coarse_seeds(seeds, f):
    """Seeds on the coarse grid: a block holds the value of its seed voxel of the highest flat
    index (seeds are sparse: only they are read)."""
    shape = tuple(-(-s // k) for s, k in zip(seeds.shape, f))
    out = np.zeros(shape, seeds.dtype)
    at = np.flatnonzero(seeds)
    coords = np.unravel_index(at, seeds.shape)
    out[tuple(c // k for c, k in zip(coords, f))] = seeds.ravel()[at]   # later writes win
    return out


def _coarse_nearest(a, f):
    """The first voxel of every block (labels, masks)."""
    return np.ascontiguousarray(a[tuple(slice(None, None, k) for k in f)])


def coarse_grid(image, spacing, mask, factor):
    """``(image, spacing, mask)`` on the grid coarsened by ``factor``: the image's block means
    (float32), the spacing times the factor, the mask's first voxel of every block (or None)."""
    small = _block_mean(as_grid(np.asarray(image)), factor)
    sp = tuple(float(s) * k for s, k in zip(spacing, factor))
    return small, sp, None if mask is None else _coarse_nearest(mask, factor)


class AutoGrow:
    """The ``"auto"`` body of a :class:`.grow.SeedGrower`: one grower per candidate on the image
    (features computed once each), the folds' choice cached per input digest."""

    def __init__(self, grower, image, *, spacing, mask, options):
        SeedGrower = type(grower)     # the grower's own class (this module does not import it)

        self.grower = grower
        self._options = dict(options)
        self.growers = {m: SeedGrower(image, spacing=spacing, mask=mask, method=m,
                                      **self._for(m)) for m in CANDIDATES}
        self._factor = _coarse_factor(grower._grid)
        self._image = image if any(k > 1 for k in self._factor) else None
        self._coarse = None         # the candidates' growers on the coarse grid, made once
        self._choices = {}          # input digest → (choice, scores)
        self.last_choice = None
        self.last_scores = None
        self._chosen = None

    def _for(self, method):
        """The grower options that ``method`` reads (:data:`.grow_methods.OPTIONS`: every one
        for adaptive — relief_floor and seed_relief were not handed on —, none for the
        watershed)."""
        from .grow_methods import OPTIONS

        return {k: v for k, v in self._options.items() if k in OPTIONS.get(method, ())}

    @property
    def last_was_incremental(self):
        """Whether the last grow continued the chosen method's previous front."""
        return bool(self._chosen is not None and self._chosen.last_was_incremental)

    def reset_front(self):
        for g in self.growers.values():
            g.reset_front()

    def _cv_growers(self, seeds, existing):
        """(growers, seeds, labels) the folds grow with: the full grid's, or the coarse one's."""
        if self._image is None:
            return self.growers, seeds, existing
        f = self._factor
        if self._coarse is None:
            SeedGrower = type(self.grower)
            small, sp, mask = coarse_grid(self._image, self.grower.spacing, self.grower.mask, f)
            self._coarse = {m: SeedGrower(small, spacing=sp, mask=mask, method=m,
                                          **self._for(m)) for m in CANDIDATES}
        small_seeds = _coarse_seeds(seeds, f)
        small_labels = None if existing is None else _coarse_nearest(existing, f)
        return self._coarse, small_seeds, small_labels

    def choose(self, seeds, *, background=None, labels=None, overwrite=False, model_only=(),
               check=lambda: None):
        """(choice, scores) for these grow inputs (cached); scores None when nothing could be
        held out."""
        grid_seeds = as_grid(np.asarray(seeds))
        existing = None if labels is None else as_grid(np.asarray(labels))
        key = _digest(grid_seeds, background, existing, bool(overwrite),
                      tuple(sorted(int(v) for v in model_only)))
        if key in self._choices:
            return self._choices[key]
        cv_growers, cv_seeds, cv_labels = self._cv_growers(grid_seeds, existing)
        held = {int(m) for m in model_only}
        values = [int(v) for v in np.unique(cv_seeds[cv_seeds != 0]) if int(v) not in held]
        folds = folds_of(seed_strokes(cv_seeds, values))
        if not folds:
            found = (DEFAULT_CHOICE, None)
        else:
            kw = {"labels": cv_labels, "overwrite": overwrite, "model_only": model_only}
            per_fold = fold_scores(cv_growers, cv_seeds, folds, background=background, kw=kw,
                                   check=check)
            scores = {name: float(np.mean(f)) for name, f in per_fold.items() if f}
            found = (pick(scores, per_fold=per_fold), scores)
        if len(self._choices) >= _CACHE_SIZE:
            self._choices.pop(next(iter(self._choices)))
        self._choices[key] = found
        return found

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=()):
        """Choose (:meth:`choose`), then the chosen method's grow of all the seeds (``seeds``,
        ``values``, ``existing`` as :meth:`.grow.SeedGrower.grow` checked them)."""
        del values, existing     # the candidates' growers check the inputs again themselves

        def check():
            if cancel is not None and cancel():
                raise Cancelled("grow cancelled")

        check()
        # the folds grow on these growers too: their last fronts are put back afterwards, so
        # that a re-grow after added strokes continues the chosen method's own front (as that
        # method alone would; reset_front() makes it a full grow)
        fronts = {m: g._last for m, g in self.growers.items()}
        try:
            choice, scores = self.choose(seeds, background=background, labels=labels,
                                         overwrite=overwrite, model_only=model_only,
                                         check=check)
        finally:
            for m, g in self.growers.items():
                g._last = fronts[m]
        self.last_choice, self.last_scores = choice, scores
        self._chosen = self.growers[choice]
        return self._chosen.grow(seeds, background=background, labels=labels,
                                 overwrite=overwrite, progress=progress, cancel=cancel,
                                 model_only=model_only)


def body_for(grower, image, *, spacing, mask, options):
    """The grow body of a :data:`.grow_methods.DELEGATED` method for ``grower``."""
    if grower.method == "sobel-watershed":
        from .grow_watershed import WatershedGrow

        return WatershedGrow(grower, image)
    return AutoGrow(grower, image, spacing=spacing, mask=mask, options=options)
