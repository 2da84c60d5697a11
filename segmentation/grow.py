"""Grow from seeds: every painted seed value grows into the object with that value.

Four methods (:data:`METHODS`), each a competitive shortest-path front on the voxel grid
(:mod:`.grow_kernels`):

``"adaptive"`` (the default until session 10; :data:`DEFAULT_METHOD` is now ``"adaptive-walk"``,
    this flood then a random walk on its boundary band: :mod:`.grow_walk`)
    The flood on the gradient with per-object intensity/texture models refitted from every seed
    (:mod:`.grow_models`): the cost of a label is how much worse its model explains a voxel than
    the best-explaining object's, so the models weigh in only where they separate the objects —
    each pair weighed by how well their models tell the pair's own held-out seeds apart
    (:func:`.grow_models.pair_reliability`).  26-connected by default (:data:`CONNECTIVITY`; 6 and 18 are options).
``"geodesic"``
    A watershed-style flood on the image's gradient magnitude (Gaussian σ = 0.6 voxel) in which
    each object may only claim voxels whose texture looks like its seeds': per object, a band
    of local standard deviation from its seed voxels (and optionally of smoothed intensity;
    :mod:`.grow_features`).
    Voxels no object may reach and no background seed claims stay 0.  The bands say *what* an
    object looks like, the flood says *where* it can reach (the spatial prior).
``"growcut"``
    Slicer's FastGrowCut: the path cost is the sum of ``|I_p - I_q|`` alone.
``"blobs"``
    The geodesic flood with dark valleys made walls as well: the relief also holds the depth of
    the valley a voxel lies in (the Hessian's largest eigenvalue, σ 1 voxel), which is where
    bright touching blobs (nuclei, cells) meet.  For bright objects on a darker background;
    on the CT it loses to the default (docs/grow.md).

All re-grow incrementally in :class:`SeedGrower`: after strokes are only added, the old
distance map is kept and only the new seed voxels are pushed (the object bands or models stay
as fitted; they are refitted, with a full grow, when an object's seed count has doubled —
``"adaptive"``: grown 1.5× — since its fit or a new object value appears).  docs/grow.md has
the correction benchmark (``benchmarks/interactive_bench.py``) that chose the default.

>>> import numpy as np
>>> img = np.zeros((1, 20, 20)); img[0, :, 10:] = 100.0
>>> seeds = np.zeros(img.shape, np.uint8); seeds[0, 5, 2] = 3; seeds[0, 5, 17] = 9
>>> out = grow_from_seeds(img, seeds, background=9)
>>> int(out[0, 15, 5]), int(out[0, 15, 15])
(3, 0)
"""

from __future__ import annotations

import importlib
import time

import numpy as np
from scipy import ndimage as ndi

from . import grow_features as gf
from . import grow_kernels as gk
from . import grow_models as gm
from . import seed_ridge
from .errors import Cancelled, SegmentationError
from .grow_methods import DEFAULT_METHOD, DELEGATED, METHOD_HELP, METHODS  # noqa: F401 (re-exported)
from .grow_methods import MULTI_SCALE

VALLEY_WEIGHT = 1.0   # "blobs": weight of the valley depth in the relief (docs/grow.md)
_SLICE_SECONDS = 0.2  # front work between progress / cancel checks
_REFIT_GROWTH = 2.0   # refit an object's bands (full grow) once its seed count has doubled
RELIEF_SIGMA = 0.6    # voxels: the gradient scale of the flood (measured: docs/grow.md)
PATH_WEIGHT = 0.05    # "adaptive": weight of the path sum against the highest ridge crossed
CONNECTIVITY = 26     # "adaptive": neighbours of a voxel (6 / 18 / 26; chosen on the tuning cases: docs/grow.md)
_ADAPTIVE_REFIT = 1.5  # "adaptive": refit the models (full grow) once a seed count grew 1.5×
#: the methods that honour ``barrier=`` (an object kept out of its cut voxels); the others
#: (choices and votes over several growers) refuse a barrier that bars anything
BARRIER_METHODS = ("adaptive", "geodesic", "growcut", "blobs", "sobel-watershed",
                   "adaptive-lone", "adaptive-walk", "adaptive-bgedge")


def _validate_image(image):
    img = np.asarray(image)
    if img.ndim not in (2, 3):
        raise SegmentationError(f"image must be a 2D or 3D grey array, got shape {img.shape}")
    if img.size == 0:
        raise SegmentationError("image is empty")
    if not (np.issubdtype(img.dtype, np.number) or img.dtype == bool):
        raise SegmentationError(f"image must be numeric, got dtype {img.dtype}")
    if np.iscomplexobj(img):   # the cast below would drop the imaginary part without a word
        raise SegmentationError(f"image must be real, got dtype {img.dtype}; grow on its "
                                "magnitude (numpy.abs) or its real part")
    floating = img.dtype.kind == "f"   # integers and bools are finite, in float32 too
    if floating and not np.isfinite(img).all():
        raise SegmentationError("image has NaN or infinite values; replace them first")
    with np.errstate(over="ignore"):
        img32 = img.astype(np.float32, copy=False)
    # finite float64 beyond float32's range (±3.4e38); float16 and float32 cannot overflow
    if floating and img.dtype.itemsize > 4 and not np.isfinite(img32).all():
        raise SegmentationError(f"image values reach {float(np.abs(img).max()):.3g}, beyond the "
                                "float32 range (±3.4e38) grow works in; rescale the image first")
    return img32


def no_edges_reason(lo, hi) -> str | None:
    """Why a grow cannot run on an image whose values span ``lo`` … ``hi`` (None: it can).
    A grow follows the image's edges; an image of one value has none, and every method split
    it at random (two symmetric seeds: 3995 of 4000 voxels to one of them, without a word).
    The one rule for ``tagcast grow``, ``tagcast.grow``, :class:`SeedGrower` and the viewer's
    Grow button."""
    if lo != hi:
        return None
    value = lo.item() if hasattr(lo, "item") else lo
    return (f"every voxel is {value:g}: a grow follows the image's edges and this one has none; "
            "give the scan the seeds were painted on")


def _refuse_unread_options(method, given) -> None:
    """Refuse each option of ``given`` (name → whether it was given, not the default) that
    ``method`` does not read (:data:`.grow_methods.OPTIONS`): it was silently ignored."""
    from .grow_methods import OPTIONS, option_refused

    for name, is_given in given.items():
        if is_given and name not in OPTIONS.get(method, ()):
            raise SegmentationError(option_refused(method, name))


def _widest_sigma(shape) -> float:
    """The largest relief σ (voxels) accepted: past the image's size a Gaussian has flattened
    everything (and its kernel, 8σ voxels long, no longer fits in memory for absurd σ)."""
    return float(max(64, max(shape)))


def _validate_like(name, arr, shape, *, integer):
    a = np.asarray(arr)
    if a.shape != tuple(shape):
        raise SegmentationError(f"{name} shape {a.shape} differs from the image shape "
                                f"{tuple(shape)}; they must be on the same grid")
    if integer and not (np.issubdtype(a.dtype, np.integer) or a.dtype == bool):
        raise SegmentationError(f"{name} must hold integer label values, got dtype {a.dtype}")
    return a


def _validate_spacing(spacing, ndim):
    if spacing is None:
        return np.ones(3)
    sp = np.asarray(spacing, float).ravel()
    if sp.size != ndim or not np.all(np.isfinite(sp)) or np.any(sp <= 0):
        raise SegmentationError(f"spacing must be {ndim} positive numbers, got {spacing!r}")
    return np.concatenate([[sp.min()], sp]) if ndim == 2 else sp


def _nonzero_values(seeds):
    """The distinct non-zero values of ``seeds``, ascending: counted (``np.bincount``, half of
    ``np.unique``'s time on a volume) when they are small non-negative integers."""
    flat = np.ravel(seeds)
    if flat.size and (flat.dtype.kind in "bi" or (flat.dtype.kind == "u" and flat.itemsize < 8)):
        low, high = int(flat.min()), int(flat.max())
        if low >= 0 and high < 1 << 16:
            values = np.flatnonzero(np.bincount(flat, minlength=1))
            return values[values != 0]
    values = np.unique(flat)
    return values[values != 0]


def _seed_values(seeds, background):
    values = _nonzero_values(seeds)
    if values.size == 0:
        raise SegmentationError("seeds are empty: paint at least one stroke (non-zero value)")
    if background is not None and background not in values:
        raise SegmentationError(f"background value {background} is not among the seed values "
                                f"({', '.join(str(int(v)) for v in values[:12])}); paint it or "
                                "leave the background unset")
    objects = [int(v) for v in values if background is None or v != background]
    if not objects:
        raise SegmentationError(f"seeds hold only the background value {background}: paint at "
                                "least one object stroke")
    return [int(v) for v in values]


def relief_sigmas(sig, floor):
    """The per-axis σ (voxels) of the ``"adaptive"`` relief: ``sig`` with every σ below
    ``floor`` raised to it (``floor`` None: ``sig`` as it is)."""
    sig = tuple(float(v) for v in sig)
    return sig if floor is None else tuple(max(v, float(floor)) for v in sig)


def _positive_number(value):
    if isinstance(value, (bool, np.bool_)):   # True would read as 1 voxel
        return False
    try:
        v = float(value)
    except (TypeError, ValueError):
        return False
    return bool(np.isfinite(v) and v > 0)


def _noise_scale(img):
    """Median absolute step between neighbours along the last axis: the intensity unit."""
    step = np.abs(np.diff(img[:: max(1, img.shape[0] // 16)], axis=-1)).ravel()
    step = step[step > 0]
    return float(np.median(step)) if step.size else 1.0


class SeedGrower:
    """Grow seeds on one image, re-using features and the last front between strokes.

    Parameters
    ----------
    image : ndarray, 2D or 3D
        Grey image; a 2D image is treated as one slice.
    spacing : sequence of float, optional
        Voxel size per axis (filter scales and path lengths honour it); default isotropic.
    mask : ndarray of bool, optional
        Where the objects may grow; outside it the result is 0 (or the ``labels`` value).
    method : str
        One of :data:`METHODS` (default :data:`DEFAULT_METHOD`).
    texture_band, intensity_band : float or None
        ``"geodesic"`` and ``"blobs"``: half-widths of an object's local-std and
        smoothed-intensity bands, in robust standard deviations of its seed voxels; None
        switches a band off (defaults :data:`.grow_features.TEXTURE_BAND`,
        :data:`.grow_features.INTENSITY_BAND`).
    relief_sigma : float or sequence of float
        ``"geodesic"`` and ``"blobs"``: Gaussian σ (voxels of the finest axis) of the gradient
        it floods; several values flood the sum of their gradient magnitudes (``(0.5, 1.0)``
        holds up better on very noisy images, at some cost on the CT: docs/grow.md).
    connectivity : {6, 18, 26}, optional
        ``"adaptive"``: the neighbours of a voxel in the front (default :data:`CONNECTIVITY`);
        the other methods are 6-connected.
    relief_floor : float, optional
        ``"adaptive"``: the least Gaussian σ, in voxels of each axis, of the relief the flood
        waits at (None: as before, σ = ``relief_sigma`` voxels of the finest axis on every
        axis).  On thick slices that σ is a fraction of a slice (0.14 on 5 mm slices of
        1.14 mm pixels), where a Gaussian derivative is 0 to float precision: the relief then
        has no edge across slices at all.  A floor gives it one; axes whose σ is already at
        or above it (every axis of an isotropic volume) are filtered as before, so such
        volumes grow exactly as without it.  docs/grow.md ("Why the watershed wins on small
        lesions, measured") has the measurements.
    seed_relief : {None, "voxel", "stroke"}
        ``"adaptive"``: the ridge a seed's paths start at (:mod:`.seed_ridge`).  None (the
        default): 0, its own relief not counted — a stroke painted on an edge, e.g. a
        correction dab at an object's boundary, then floods the neighbouring basin below that
        object's own ridges.  ``"voxel"``: each seed voxel's own relief; ``"stroke"``: the
        lowest relief of its stroke (its 26-connected seeds of one value).  docs/grow.md ("One
        background dab that shrinks the liver, measured").

    An option the method does not read (:data:`.grow_methods.OPTIONS`) is refused with one
    line — e.g. ``relief_floor`` or ``seed_relief`` for ``"growcut"`` or ``"geodesic"`` —
    instead of being ignored; ``"auto"`` hands the adaptive ones to its adaptive candidate.

    Notes
    -----
    Features are computed on the first :meth:`grow` (so that call can be cancelled).  Not
    thread-safe: one grower per thread (the viewer keeps one per image, used by its job).
    """

    def __init__(self, image, *, spacing=None, mask=None, method=DEFAULT_METHOD,
                 texture_band=gf.TEXTURE_BAND, intensity_band=gf.INTENSITY_BAND,
                 relief_sigma=RELIEF_SIGMA, connectivity=None, relief_floor=None,
                 seed_relief=None):
        if method not in METHODS:
            raise SegmentationError(f"unknown grow method {method!r}; use one of "
                                    f"{', '.join(METHODS)}")
        img = _validate_image(image)
        self._no_edges = no_edges_reason(img.min(), img.max())   # refused by grow() (seeds known)
        self.shape = img.shape
        self.spacing = _validate_spacing(spacing, img.ndim)
        self.mask = None
        if mask is not None:
            m = _validate_like("mask", mask, img.shape, integer=False).astype(bool)
            if not m.any():
                raise SegmentationError("mask has no voxels set: nothing to grow into")
            self.mask = gf.as_grid(m)
        for name, width in (("texture_band", texture_band), ("intensity_band", intensity_band)):
            if width is not None and not width > 0:
                raise SegmentationError(f"{name} must be positive or None, got {width!r}")
        scales = np.atleast_1d(np.asarray(relief_sigma, float))
        widest = _widest_sigma(img.shape)
        if scales.ndim != 1 or scales.size == 0 or not np.all(scales > 0):
            raise SegmentationError(f"relief_sigma must be positive (one value or several), got "
                                    f"{relief_sigma!r}")
        if not np.all(scales <= widest):   # was a MemoryError allocating the Gaussian kernel
            raise SegmentationError(f"relief_sigma must be at most {widest:g} voxels (wider, a "
                                    f"Gaussian has flattened the image), got {relief_sigma!r}; "
                                    "use a few voxels")
        if relief_floor is not None and not _positive_number(relief_floor):
            raise SegmentationError(f"relief_floor must be a positive number of voxels or None, "
                                    f"got {relief_floor!r}")
        if relief_floor is not None and float(relief_floor) > widest:
            raise SegmentationError(f"relief_floor must be at most {widest:g} voxels (wider, a "
                                    f"Gaussian has flattened the image), got {relief_floor!r}; "
                                    "use a few voxels (thick slices: about 0.5-1)")
        if seed_relief not in (None,) + seed_ridge.MODES:
            raise SegmentationError(f"seed_relief must be None or one of "
                                    f"{', '.join(seed_ridge.MODES)}, got {seed_relief!r}")
        _refuse_unread_options(method, {
            "texture_band": texture_band != gf.TEXTURE_BAND,
            "intensity_band": intensity_band != gf.INTENSITY_BAND,
            "relief_sigma": tuple(scales) != (RELIEF_SIGMA,),
            "connectivity": connectivity is not None, "relief_floor": relief_floor is not None,
            "seed_relief": seed_relief is not None})
        if scales.size > 1 and method not in MULTI_SCALE:   # adaptive used the first, silently
            raise SegmentationError(f"the {method!r} grow method takes one relief_sigma, got "
                                    f"{relief_sigma!r}; several scales are for "
                                    f"{' and '.join(MULTI_SCALE)}")
        connectivity = CONNECTIVITY if connectivity is None else connectivity
        if connectivity not in (6, 18, 26):
            raise SegmentationError(f"connectivity must be 6, 18 or 26, got {connectivity!r}")
        if img.size > gk.MAX_VOXELS:
            raise SegmentationError(f"image has {img.size} voxels; grow takes at most "
                                    f"{gk.MAX_VOXELS}: crop it or grow inside a mask's box")
        self.method = method
        self.connectivity = int(connectivity)
        self.relief_sigma = tuple(float(v) for v in scales)
        self.relief_floor = None if relief_floor is None else float(relief_floor)
        self.seed_relief = seed_relief
        self.widths = (intensity_band, texture_band)  # the order of gf.FEATURES
        self._img = gf.as_grid(img)  # dropped once the features exist (they are all that is used)
        self._grid = self._img.shape
        self._noise = None
        self._image = self._relief = self._ir = self._bins = self._centres = None
        self._last = None
        # "adaptive": upper bounds of the pair weights, (K, K) or None; set by the
        # "adaptive-selftrain" body (grow_selftrain) for its second pass.  self._pair: the last
        # full grow's pair weights
        self.pair_limit = self._pair = None
        self._body = None   # "auto" / "sobel-watershed": grown by their own module, these checks
        if method in DELEGATED:
            body_for = importlib.import_module(f".{DELEGATED[method]}", __package__).body_for
            self._img = None
            self._body = body_for(self, img, spacing=spacing, mask=mask, options={
                "connectivity": connectivity, "relief_sigma": relief_sigma,
                "relief_floor": relief_floor, "seed_relief": seed_relief})

    # ----------------------------------------------------------------------------------------
    def _prepare(self, tick, check):
        if self._noise is not None:
            return
        noise = _noise_scale(self._img)
        n = self._img.size
        if self.method == "growcut":
            self._image = (self._img / noise).ravel().astype(np.float32)
            self._relief = np.zeros(1, np.float32)
            self._bins = np.zeros((n, 0), np.uint8).T
            self._centres = np.zeros((0, gf.N_BINS))
        elif self.method == "adaptive":
            self._prepare_adaptive(noise, tick, check)
        else:
            self._image = np.zeros(1, np.float32)
            relief = np.zeros(self._grid, np.float32)
            for scale in self.relief_sigma:  # several scales: their gradient magnitudes summed
                sig = gf.sigmas(self.spacing, scale)
                relief += gf.slabwise(lambda a, sig=sig: ndi.gaussian_gradient_magnitude(a, sig),
                                      self._img, sig[0], check=check)
            if self.method == "blobs":
                relief += VALLEY_WEIGHT * gf.valley_depth(self._img, spacing=self.spacing,
                                                          check=check)
            relief /= noise
            self._relief = relief.ravel()
            tick(0.1)
            check()
            feats = gf.feature_stack(self._img, spacing=self.spacing, check=check)
            tick(0.2)
            check()
            valid = None if self.mask is None else self.mask.ravel()
            self._bins, self._centres = gf.quantise(feats, valid)
        self._noise = noise
        self._img = None
        tick(0.25)

    def _prepare_adaptive(self, noise, tick, check):
        """Smoothed intensity (the path's |ΔI|), its gradient (the flood's ridges) and the
        quantised [smoothed intensity, local std] the object models are fitted on."""
        sig = gf.sigmas(self.spacing, self.relief_sigma[0])
        smooth, relief = gf.slabwise(lambda a: gf.smooth_and_gradient(a, sig), self._img,
                                     sig[0], check=check, n_out=2)
        floored = relief_sigmas(sig, self.relief_floor)
        if floored != sig:   # thick slices: the relief at a σ the slices can carry
            relief = gf.slabwise(lambda a: gf.smooth_and_gradient(a, floored)[1], self._img,
                                 floored[0], check=check)
        tick(0.1)
        check()
        texture = gf.feature_stack(self._img, spacing=self.spacing, check=check)[1]
        tick(0.2)
        check()
        valid = None if self.mask is None else self.mask.ravel()
        self._bins, self._centres = gf.quantise([smooth, texture], valid)
        del texture
        # intensity and relief side by side, in noise steps: the front reads both per neighbour
        self._ir = np.empty((smooth.size, 2), np.float32)
        np.divide(smooth.ravel(), noise, out=self._ir[:, 0])
        np.divide(relief.ravel(), noise, out=self._ir[:, 1])

    def grow(self, seeds, *, background=None, labels=None, overwrite=False, progress=None,
             cancel=None, model_only=(), barrier=None):
        """Grow the seeds; return labels in the seeds' values (background → 0).

        Parameters
        ----------
        seeds : ndarray of int, the image's shape
            Painted seeds; 0 is "not painted", every other value is one object.
        background : int, optional
            The seed value that marks background: it grows like an object and becomes 0.
        labels : ndarray of int, optional
            Existing labels: voxels with a value that no seed carries are kept and not grown
            into; voxels of seeded objects are re-grown.
        overwrite : bool
            Grow over the other objects of ``labels`` too (they stay only outside the mask).
        progress : callable(fraction), optional
        cancel : callable() -> bool, optional
            Checked at least every second; True raises :class:`Cancelled`.
        model_only : iterable of int
            ``"adaptive"``: seed values that do not grow but whose seeds still count for the
            object models (an accepted object: its voxels in ``labels`` stay locked as they
            are, and the other objects' costs still know what it looks like).  Their seeds are
            never pushed; without ``labels`` their voxels are free for the others.
        barrier : ndarray of int, the image's shape, optional
            Per voxel the one seed value barred from it (0: none): that object never takes
            the voxel nor grows through it, while every other object and the background may
            (voxels cut from an object V and V re-grown: only V is kept out).  A seed of V
            on a voxel barred for V stays V (the seed is the newer word).  The walk
            (:func:`.grow_walk.refine_band`) leaves a barred voxel out of V's system
            (probability 0 for V); ``"sobel-watershed"`` floods
            once with one mask for all markers, then hands each voxel that a barred object
            took to a second flood of the other labels (:mod:`.grow_watershed`).  Methods
            that cannot honour it refuse it (:data:`BARRIER_METHODS` take it).

        Returns
        -------
        ndarray, the image's shape, of a dtype that holds the seed and label values.
        """
        seeds = _validate_like("seeds", seeds, self.shape, integer=True)
        if background is not None:
            background = int(background)
        values = _seed_values(seeds, background)
        if self._no_edges is not None and not seeds.all():   # all painted: nothing to split
            raise SegmentationError(self._no_edges)
        existing = None
        if labels is not None:
            existing = gf.as_grid(_validate_like("labels", labels, self.shape, integer=True))
        extra = {}
        if barrier is not None:
            barrier = _validate_like("barrier", barrier, self.shape, integer=True)
            if barrier.any():
                if self.method not in BARRIER_METHODS:
                    raise SegmentationError(
                        f"the {self.method!r} grow method cannot keep an object out of its cut "
                        f"voxels (barrier); grow with one of {', '.join(BARRIER_METHODS)}")
                extra["barrier"] = barrier
        if self._body is not None:   # checked as every method is; grown by its own module
            return self._body.grow(seeds, values, existing, background=background,
                                   labels=labels, overwrite=overwrite, progress=progress,
                                   cancel=cancel, model_only=model_only, **extra)
        tick = (lambda f: progress(float(min(max(f, 0.0), 1.0)))) if progress else (lambda f: None)

        def check():
            if cancel is not None and cancel():
                raise Cancelled("grow cancelled")

        check()
        self._prepare(tick, check)
        model_only = tuple(sorted({int(v) for v in model_only} & set(values) - {background}))
        growing = [v for v in values if v not in model_only]
        locked = self._locked(None if overwrite else existing, growing)
        barred = barred_labels(extra.get("barrier"), values)
        run = self._plan(gf.as_grid(seeds), values, background, locked, model_only, barred)
        check()
        self._last = None  # a cancelled front leaves half-updated arrays: never continue it
        self._run_front(run, run["tables"], run["push"], lambda f: tick(0.25 + 0.7 * f), check)
        self._last = run
        label = self._fill_gaps(run, tick, check)
        tick(1.0)
        return self._compose(run, label, seeds, existing, background)

    def reset_front(self) -> None:
        """Make the next :meth:`grow` a full flood on the cached features — exactly what a
        fresh grower gives for the same seeds (a continued front keeps the object models fitted
        before the new strokes, and breaks ties in another order)."""
        self._last = None
        if self._body is not None:
            self._body.reset_front()

    @property
    def last_was_incremental(self) -> bool:
        """Whether the last :meth:`grow` continued the previous front (added strokes only)."""
        if self._body is not None:
            return bool(self._body.last_was_incremental)
        return bool(self._last is not None and self._last["incremental"])

    # ----------------------------------------------------------------------------------------
    def _locked(self, existing, values):
        locked = np.zeros(self._grid, bool) if self.mask is None else ~self.mask
        if existing is not None:
            locked |= (existing != 0) & ~np.isin(existing, values)
        return locked

    def _plan(self, seeds, values, background, locked, model_only=(), barred=None):
        """The front's arrays: the last run's, continued, when only seeds were added (and the
        barrier, ``barred``: :func:`barred_labels`, is the same)."""
        flat_seeds = seeds.ravel()
        painted = flat_seeds != 0
        fit_only = np.zeros(0, np.int64)
        if model_only:
            held = painted & np.isin(flat_seeds, model_only)
            fit_only = np.flatnonzero(held)
            painted &= ~held
        seed_index = np.flatnonzero(painted & ~locked.ravel())
        seed_vals = flat_seeds[seed_index]
        if background is not None and not np.any(seed_vals != background):
            raise SegmentationError("no object seeds inside the mask (or outside the kept "
                                    "labels): paint inside the area that may grow")
        if seed_index.size == 0:
            raise SegmentationError("no seeds inside the mask (or outside the kept labels)")
        vals = np.asarray(values)
        last = self._last
        if last is not None and last.get("model_only", ()) == model_only \
                and _same_barrier(last.get("barred"), barred) \
                and self._can_continue(last, seed_index, seed_vals, vals, background, locked):
            new = seed_index[~np.isin(seed_index, last["seed_index"], assume_unique=True)]
            last["dist"][new] = 0.0
            last["label"][new] = np.searchsorted(vals, flat_seeds[new])
            last["state"][new] = gk.SEED
            if last["ridge"] is not None:
                new = self._restart_seeds(last["ridge"], seed_index, seed_vals, new)
            last.update(seed_index=seed_index, seed_vals=seed_vals, push=new, incremental=True)
            return last
        lab_of_seed = np.searchsorted(vals, seed_vals).astype(np.int32)
        n = int(np.prod(self._grid))
        state = np.where(locked.ravel(), gk.LOCKED, gk.FREE).astype(np.uint8)
        state[seed_index] = gk.SEED
        dist = np.where(state == gk.FREE, np.float32(np.inf), np.float32(0.0))
        # (a locked voxel at distance 0 is skipped by the front before its state is read)
        label = np.full(n, -1, np.int32)
        label[seed_index] = lab_of_seed
        n_feat = self._bins.shape[0]
        at_seeds = np.stack([self._centres[f, self._bins[f, seed_index]]
                             for f in range(n_feat)]) if n_feat else np.zeros((0, 0))
        free = [int(np.searchsorted(vals, background))] if background is not None else []
        if self.method == "adaptive":  # models refitted from all seeds, corrections included
            fit = np.concatenate([seed_index, fit_only])
            fit_lab = np.concatenate([lab_of_seed, np.searchsorted(vals, flat_seeds[fit_only])])
            at_bins = np.stack([self._bins[f, fit] for f in range(n_feat)])
            weight = gm.seed_weights(self._ir[fit, 1])
            pair = None
            if gm.PAIR_FULL > 0:   # how well each pair's models tell their held-out seeds apart
                folds = gm.seed_folds(np.unravel_index(fit, self._grid), fit_lab)
                pair = gm.pair_reliability(at_bins, fit_lab, len(vals), self._centres,
                                           self._noise, folds, free=free, seed_weight=weight)
            if self.pair_limit is not None:   # "adaptive-selftrain"'s second pass
                pair = self.pair_limit if pair is None else np.minimum(pair, self.pair_limit)
            self._pair = pair
            tables = gm.margin_tables(at_bins, fit_lab.astype(np.int32), len(vals),
                                      self._centres, self._noise, free=free,
                                      seed_weight=weight, pair_weight=pair)
        else:
            tables = gf.band_tables(at_seeds, lab_of_seed, len(vals), self._centres,
                                    self._noise, widths=self.widths[:n_feat], free=free)
        return {"values": vals, "background": background, "locked": locked, "state": state,
                "dist": dist, "label": label, "tables": tables, "seed_index": seed_index,
                "seed_vals": seed_vals, "push": seed_index, "incremental": False,
                "fit_counts": np.bincount(lab_of_seed, minlength=len(vals)),
                "model_only": model_only, "barred": barred,
                "ridge": self._start_ridge(n, seed_index, seed_vals)
                if self.method == "adaptive" else None,
                "heap": None}

    def _start_ridge(self, n, seed_index, seed_vals):
        """The adaptive front's ridge array before a first flood: 0, and at the seeds the
        ridge their paths start at (``seed_relief``; 0 without it)."""
        ridge = np.zeros(n, np.float32)
        if self.seed_relief is not None:
            ridge[seed_index] = seed_ridge.start_ridge(self._ir[:, 1], seed_index, seed_vals,
                                                       self._grid, self.seed_relief)
        return ridge

    def _restart_seeds(self, ridge, seed_index, seed_vals, new):
        """A continued front: set the start ridge of the new seeds and of old ones whose
        stroke now reaches lower (a stroke's lowest relief only falls as it grows); the seeds to
        push."""
        if self.seed_relief is None:
            ridge[new] = 0.0
            return new
        start = seed_ridge.start_ridge(self._ir[:, 1], seed_index, seed_vals, self._grid,
                                       self.seed_relief)
        moved = seed_index[start != ridge[seed_index]]
        ridge[seed_index] = start
        return np.union1d(new, moved)

    def _can_continue(self, last, seed_index, seed_vals, vals, background, locked):
        if background != last["background"] or not np.array_equal(vals, last["values"]):
            return False
        if not np.array_equal(locked, last["locked"]):
            return False
        old_index, old_vals = last["seed_index"], last["seed_vals"]
        at = np.minimum(np.searchsorted(seed_index, old_index), seed_index.size - 1)
        if not (np.array_equal(seed_index[at], old_index)
                and np.array_equal(seed_vals[at], old_vals)):
            return False  # a seed was erased or repainted: distances may only grow → full grow
        counts = np.bincount(np.searchsorted(vals, seed_vals), minlength=len(vals))
        growth = _ADAPTIVE_REFIT if self.method == "adaptive" else _REFIT_GROWTH
        return bool(np.all(counts <= growth * last["fit_counts"]))

    def _fill_gaps(self, run, tick, check):
        """Labels with the voxels no band admitted (object rims, where the local spread
        peaks) given to the neighbouring object by the plain flood; the banded front is kept
        as it was for the next re-grow."""
        label = run["label"]
        if self.method == "adaptive":
            # soft costs only: every free voxel next to a labelled one was claimed, so no gap
            # touches a label (and the mixed front's distance-0 rule would not hold here)
            return label
        gaps = (label < 0) & (run["state"] == gk.FREE)
        if not gaps.any():
            return label
        grid = self._grid
        border = ndi.binary_dilation(gaps.reshape(grid)).ravel() & (label >= 0)
        fill = dict(run, label=label.copy(), dist=run["dist"].copy(),
                    ridge=None if run["ridge"] is None else run["ridge"].copy(),
                    state=np.where(label >= 0, gk.SEED, run["state"]).astype(np.uint8))
        fill["state"][gaps] = gk.FREE
        self._run_front(fill, np.zeros_like(run["tables"]), np.flatnonzero(border),
                        lambda f: tick(0.95 + 0.05 * f), check)
        return fill["label"]

    def _run_front(self, run, tables, push, tick, check):
        shape = np.asarray(self._grid, np.int64)
        steps = (self.spacing / self.spacing.min()).astype(np.float64)
        minimax = self.method != "growcut"
        dbits = run["dist"].view(np.uint32)  # the heap orders distances by their bits
        if run["heap"] is None:
            run["heap"] = gk.new_heap(dbits.size)
        heap, pos = run["heap"]
        heap, size = gk.push_seeds(heap, pos, dbits, 0, push)
        run["heap"] = (heap, pos)
        total = max(int(np.count_nonzero(run["state"] == gk.FREE)), 1)
        done_total, max_pops = 0, 100_000
        offsets, lengths = gk.neighbour_offsets(self.spacing, self.connectivity)
        # no barrier: the kernels' own default (None), so their no-barrier code is unchanged
        barred = () if run.get("barred") is None else (run["barred"],)
        while size > 0:
            t0 = time.perf_counter()
            if self.method == "adaptive":
                heap, size, done = gk.grow_front_mixed(
                    shape, offsets, lengths, self._ir, self._bins.T, tables, run["dist"],
                    dbits, run["ridge"], run["label"], heap, pos, size, PATH_WEIGHT, max_pops,
                    *barred)
            else:
                heap, size, done = gk.grow_front(
                    shape, steps, self._image, self._relief, self._bins.T, tables, run["state"],
                    run["dist"], dbits, run["label"], heap, pos, size, 1.0, 0.0, minimax,
                    max_pops, *barred)
            run["heap"] = (heap, pos)  # the heap array may have grown
            done_total += done
            elapsed = time.perf_counter() - t0
            if elapsed < _SLICE_SECONDS / 2:
                max_pops *= 2
            elif elapsed > _SLICE_SECONDS * 2:
                max_pops = max(max_pops // 2, 10_000)
            tick(min(done_total / total, 1.0))
            check()

    def _compose(self, run, label, seeds, existing, background):
        vals = run["values"]
        dtype = np.result_type(seeds.dtype, existing.dtype) if existing is not None \
            else seeds.dtype
        dtype = np.dtype(np.uint8) if np.dtype(dtype).kind == "b" else dtype
        table = vals.astype(dtype)
        if background is not None:
            table[vals == background] = 0
        out = np.append(table, table.dtype.type(0))[label]   # label -1 (unlabelled) reads the 0
        out = out.reshape(self._grid)
        if existing is not None:
            out[run["locked"]] = existing[run["locked"]]
        return out.reshape(self.shape)


def barred_labels(barrier, values):
    """The front's barrier: per flat voxel the label index (into the sorted seed ``values``)
    barred from it, -1 where none — or None when ``barrier`` (seed values per voxel, 0: none)
    bars no value that is seeded (nothing to keep out)."""
    if barrier is None:
        return None
    flat = gf.as_grid(barrier).ravel()
    vals = np.asarray(values)
    at = np.flatnonzero(flat)                     # barriers are sparse: only they are read
    at = at[np.isin(flat[at], vals)]
    if not at.size:
        return None
    out = np.full(flat.size, -1, np.int32)
    out[at] = np.searchsorted(vals, flat[at])
    return out


def _same_barrier(a, b) -> bool:
    """Whether two :func:`barred_labels` results bar the same labels from the same voxels."""
    if a is None or b is None:
        return a is b
    return bool(np.array_equal(a, b))


def grow_from_seeds(image, seeds, *, background=None, mask=None, labels=None, overwrite=False,
                    spacing=None, method=DEFAULT_METHOD, progress=None, cancel=None,
                    barrier=None, **options):
    """Grow every seed value of ``seeds`` into an object on ``image``; labels in seed values.

    Parameters
    ----------
    image : ndarray, 2D or 3D grey
    seeds : ndarray of int, same shape
        0 = unpainted; each other value is the label of the object it grows.
    background : int, optional
        Seed value that marks the background; it becomes 0 in the result.
    mask : ndarray of bool, optional
        Restricts where objects grow (e.g. a crop box); outside it the result is 0 (or the
        ``labels`` value).
    labels : ndarray of int, optional
        Existing labels; voxels of values no seed carries keep their label.
    overwrite : bool
        Grow over those other objects too (``labels`` then stays only outside the mask).
    spacing : sequence of float, optional
    method : str
        One of :data:`METHODS`.
    progress, cancel : callables, optional
        See :meth:`SeedGrower.grow`.
    barrier : ndarray of int, optional
        Per voxel the seed value barred from it (0: none); see :meth:`SeedGrower.grow`.
    **options
        ``texture_band``, ``intensity_band``, ``relief_sigma``, ``connectivity``,
        ``relief_floor``, ``seed_relief`` (:class:`SeedGrower`; each only for the methods that
        read it, others refuse it).

    Returns
    -------
    ndarray of the image's shape.

    Examples
    --------
    >>> img = np.zeros((30, 30)); img[10:20, 10:20] = 50.0
    >>> seeds = np.zeros((30, 30), np.int16); seeds[15, 15] = 4; seeds[2, 2] = 1
    >>> out = grow_from_seeds(img, seeds, background=1)
    >>> int(out[15, 15]), int(out[12, 17]), int(out[0, 0]), int(out[25, 5])
    (4, 4, 0, 0)
    """
    grower = SeedGrower(image, spacing=spacing, mask=mask, method=method, **options)
    return grower.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                       progress=progress, cancel=cancel, barrier=barrier)
