"""Phases 1.1–1.2b of :func:`segmentation.segment`: the features, then the map's k centres.

:func:`preprocess` crops the image to the mask's bounding box, filters it and scales it into
the feature bundle :class:`Features` that every later phase works on; :func:`som_centres`
trains the map on a sample of it, picks k and the k centres, and corrects the shading (1.2b).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bias import correct_bias, fit_shading, unit_coords
from .busyness import busyness_factor
from .centres import map_centres, sample_davies_bouldin
from .errors import SegmentationError
from .modality import hu_centres
from .preprocess import equalize, highpass, lowpass, unit_range
from .som import propose_k, train_som

_SOM_SAMPLE = 60_000  # voxels the map is trained on and its hits are counted on
_SHADING_DB_TOLERANCE = 1.05  # a field may raise the sample's Davies–Bouldin index by ≤ 5 %
# (camera photo: +47 %, coffee: +13 % — layout taken for shading; a phantom draw whose field
# was right: +2 %)
_HU_AIR = -500.0  # an image with values below this is CT in HU: no bias-field correction


@dataclass(eq=False)
class Features:
    """What the phases share about the voxels they segment (the mask's bounding box).

    The big arrays (``X``, ``grey``, ``edges``, ``labels``) live only here: a phase that is
    done with one sets it to None, so it is freed where the single-function pipeline freed it.
    """

    box: tuple  # the crop of the image's spatial axes that is segmented
    shape: tuple  # its spatial shape
    n_ch: int  # colour channels (1 = grey)
    d: int  # features per voxel: the channels (+ 1 for the busyness factor)
    mask: np.ndarray | None  # the mask on the crop, or None (every voxel)
    valid: np.ndarray | None  # the same, flat (n,) and contiguous
    X: np.ndarray | None  # (n, d) float32 features; channels in [-1, 1]
    grey: np.ndarray | None  # the crop's grey features (mean of the channels)
    shading: bool  # the bias-field correction runs (X is clipped to [-1, 1] only after it)
    edges: np.ndarray | None = None  # 1.5 voxels the vote leaves alone
    labels: np.ndarray | None = None  # cluster per voxel from 1.3, object ID from 1.6 on

    @property
    def n(self) -> int:
        """Voxels in the crop."""
        return int(np.prod(self.shape))

    @property
    def n_selected(self) -> int:
        """Voxels in the crop that are segmented (inside the mask)."""
        return self.n if self.mask is None else int(np.count_nonzero(self.mask))


def bbox(mask):
    """The bounding box of a boolean array's True voxels, as a tuple of slices."""
    sl = []
    for ax in range(mask.ndim):
        other = tuple(a for a in range(mask.ndim) if a != ax)
        idx = np.flatnonzero(mask.any(axis=other))
        sl.append(slice(int(idx[0]), int(idx[-1]) + 1))
    return tuple(sl)


def _skip_shading(arr, params, report) -> bool:
    """Whether the bias-field correction runs; says in ``report.bias_note`` why not for CT."""
    shading = params.bias_degree > 0
    if shading and float(np.min(arr)) < _HU_AIR:
        # CT in Hounsfield units is calibrated: there is no multiplicative shading to remove,
        # and a field fitted to its body histogram (all soft tissue within ~6 % of HU + 1000)
        # only shifts tissues by tens of HU (bone Dice 0.63 → 0.37 on the shared CT)
        shading = False
        report.bias_note = ("skipped: the image holds values below -500 (CT in Hounsfield "
                            "units has no multiplicative shading)")
    return shading


def _filtered(work, mask_c, n_ch, params):
    """1.1 equalisation, low-pass and high-pass of the crop, as ``params`` asks."""
    sub_shape = work.shape[:-1]
    if params.equalize != "none":
        work = equalize(work if n_ch > 1 else work[..., 0], method=params.equalize,
                        clip=params.clahe_clip, mask=mask_c,
                        channel_axis=-1 if n_ch > 1 else None).reshape(sub_shape + (n_ch,))
    if params.lowpass != "none":
        work = lowpass(work[..., 0] if n_ch == 1 else work, method=params.lowpass,
                       sigma=params.lowpass_sigma, size=params.median_size,
                       channel_axis=-1 if n_ch > 1 else None).reshape(sub_shape + (n_ch,))
    if params.highpass_amount > 0:
        work = highpass(work[..., 0] if n_ch == 1 else work, amount=params.highpass_amount,
                        sigma=params.highpass_sigma,
                        channel_axis=-1 if n_ch > 1 else None).reshape(sub_shape + (n_ch,))
    return work


def preprocess(image, arr, spatial, mask, params, report) -> Features:
    """Phase 1.1: crop to the mask's box, filter, scale to [-1, 1], build the features.

    ``image`` is the caller's input (its shape goes into the error messages), ``arr`` the
    validated ``spatial + (channels,)`` view of it.  Writes ``report.intensity_range`` and
    ``report.bias_note``.
    """
    n_ch = arr.shape[-1]
    shading = _skip_shading(arr, params, report)
    box = bbox(mask) if mask is not None else tuple(slice(0, s) for s in spatial)
    mask_c = mask[box] if mask is not None else None
    work = _filtered(arr[box], mask_c, n_ch, params)
    sub_shape = work.shape[:-1]
    n = int(np.prod(sub_shape))
    try:
        feats, lo, hi = unit_range(work, percentiles=params.clip_percentiles,
                                   mask=None if mask_c is None else np.broadcast_to(
                                       mask_c[..., None], work.shape), seed=params.seed,
                                   clip=not shading)
    except SegmentationError:
        if params.lowpass == "none" and params.equalize == "none":
            raise
        # the input has at least two values (checked below on the raw image) but the filters
        # flattened it: e.g. the 3×3 median removes objects one voxel wide
        raw_values = np.unique(arr[box].reshape(-1, n_ch)[:1000], axis=0)
        if len(raw_values) < 2 and len(np.unique(arr[box])) < 2:
            raise
        raise SegmentationError(
            f"image of shape {np.asarray(image).shape} is constant after the low-pass / "
            f"equalisation (lowpass={params.lowpass!r}: structures one voxel wide vanish); "
            "use SegmentParams(lowpass='none')") from None
    del work
    report.intensity_range = (lo, hi)
    grey = feats[..., 0] if n_ch == 1 else np.ascontiguousarray(feats.mean(-1, dtype=np.float32))
    use_df = params.busyness_weight > 0
    d = n_ch + int(use_df)
    if d == 1:
        X = feats.reshape(n, 1)  # a view: no copy for the common grey case
    else:
        X = np.empty((n, d), np.float32)
        X[:, :n_ch] = feats.reshape(n, n_ch)
        if use_df:
            n_diag = 4 if len(sub_shape) == 2 else 8
            X[:, n_ch] = busyness_factor(grey).reshape(n) * np.float32(params.busyness_weight / n_diag)
    del feats  # grey: X and grey are views of it, so it goes with them (1.5 and 1.6)
    valid = None if mask_c is None else np.ascontiguousarray(mask_c.reshape(n))
    return Features(box=box, shape=sub_shape, n_ch=n_ch, d=d, mask=mask_c, valid=valid, X=X,
                    grey=grey, shading=shading)


def _sample(valid, n_rows, n, seed):
    """Indices of up to n random valid rows (rejection sampling: no index array of size N)."""
    rng = np.random.default_rng(seed)
    if valid is None:
        return rng.integers(0, n_rows, n) if n_rows > n else np.arange(n_rows)
    n_valid = int(np.count_nonzero(valid))
    if n_valid <= n:
        return np.flatnonzero(valid)
    frac = n_valid / valid.shape[0]
    got = np.empty(0, np.int64)
    for _ in range(20):
        cand = rng.integers(0, valid.shape[0], int(2 * n / frac) + 16)
        got = np.concatenate([got, cand[valid[cand]]])
        if got.size >= n:
            return got[:n]
    return np.flatnonzero(valid)[rng.integers(0, n_valid, n)]


def _distinct_rows(a):
    """``np.unique(a, axis=0)``, with the fast 1-D path for grey features (60 000 rows: ~1 ms
    instead of ~40 ms)."""
    if a.shape[1] == 1:
        return np.unique(a[:, 0])[:, None]
    return np.unique(a, axis=0)


def _k_for_input(k_eff, f, arr, idx, report):
    """k lowered to the number of distinct INPUT values when there are fewer (pre-processing
    may have created new values, but clusters beyond the input's own values would only split
    noise); a warning says so."""
    raw = arr[f.box]  # a view; only the sample is gathered (no copy of the crop)
    n_distinct = len(np.unique(raw[np.unravel_index(idx, f.shape)], axis=0))
    if n_distinct < k_eff:  # rare: then the exact count over the region is worth its cost
        rows = raw.reshape(f.n, f.n_ch)
        n_distinct = len(np.unique(rows if f.valid is None else rows[f.valid], axis=0))
        k_eff = k_within_distinct(k_eff, n_distinct, report)
    return k_eff


def k_within_distinct(k_eff, n_distinct, report):
    """``k_eff``, or the input's ``n_distinct`` values when there are fewer (a warning says
    so); a constant input is refused.  Shared by both engines."""
    if n_distinct < 2:
        lo = report.intensity_range[0]
        raise SegmentationError(f"image is constant inside the region (value {lo:g}); "
                                "segmentation needs at least two distinct values")
    if n_distinct < k_eff:
        report.warnings.append(f"k={k_eff} is more than the {n_distinct} distinct values; "
                               f"using k={n_distinct}")
        return n_distinct
    return k_eff


def hu_start(centres, k_eff, report):
    """``centre_init='hu'``: tissue HU ranges as the starting centres instead of the map's (CT
    is calibrated); the map's ``centres``, with a warning, where there are none for ``k_eff``.
    Shared by both engines."""
    hu = hu_centres(k_eff, *report.intensity_range)
    if hu is None:
        report.warnings.append(f"centre_init='hu' has tissue values for k <= 8, not "
                               f"k={k_eff}: the map's centres are used")
        return centres
    report.bright_tail_voxels = 0
    report.centre_rule = "hu"
    return hu


def som_centres(f: Features, arr, k, params, report):
    """Phase 1.2 (and 1.2b): the map on a sample of ``f.X``, k, and the k starting centres.

    With ``f.shading`` the shading is corrected in ``f.X`` (:func:`_correct_shading`), which
    is clipped to [-1, 1] afterwards either way.  Returns ``(centres, k_eff, codebook, hits)``
    and writes the ``som_*``, ``bias_*``, tail and centre-rule fields of ``report``.
    """
    n_ch, shading = f.n_ch, f.shading
    idx = _sample(f.valid, f.n, _SOM_SAMPLE, params.seed)
    data = np.ascontiguousarray(f.X[idx])  # unclipped when the bias field is corrected below

    def train(sample):
        return train_som(sample, rows=params.som_rows, cols=params.som_cols,
                         steps=params.som_steps, refine_steps=params.som_refine_steps,
                         seed=params.seed, n_colour=n_ch)

    codebook, hits, qe = train(np.clip(data, -1.0, 1.0) if shading else data)
    k_eff = propose_k(codebook, hits, k_max=params.auto_k_max, hit_power=params.hit_power) \
        if k is None else int(k)
    k_eff = _k_for_input(k_eff, f, arr, idx, report)
    distinct = _distinct_rows(data)
    if len(distinct) <= k_eff:
        k_eff = len(distinct)
        centres = distinct[np.argsort(distinct[:, :n_ch].mean(1), kind="stable")].astype(np.float64)
        if shading:
            np.clip(f.X[:, :n_ch], -1.0, 1.0, out=f.X[:, :n_ch])
    else:
        centres, info = map_centres(data, codebook, hits, distinct, k_eff, params, n_ch,
                                    clip=shading)
        if shading:
            codebook, hits, qe, centres, info = _correct_shading(
                f.X.reshape(f.shape + (f.d,)), data, idx, (codebook, hits, qe, centres, info),
                k_eff, params, n_ch, report, train)
        for name, value in info.items():  # bright_tail_voxels, centre_rule, centre_scores
            setattr(report, name, value)
        if params.centre_init == "hu" and n_ch == 1:
            centres = hu_start(centres, k_eff, report)
    report.som_quantisation_error = qe
    report.som_nodes_with_hits = int(np.count_nonzero(hits))
    del data
    return centres, k_eff, codebook, hits


def _correct_shading(features, data, idx, first, k_eff, params, n_ch, report, train):
    """Phase 1.2b: fit the bias field on the SOM sample, retrain the map on the corrected sample,
    and divide every voxel of ``features`` (spatial + (d,), in place) by the field — unless the
    field raises the Davies–Bouldin index of the sample's clusters by more than 5 %; then the
    first map stays.  Either way the colour features are clipped to [-1, 1] at the end.

    ``first`` and the return value are maps as ``(codebook, hits, qe, centres, info)`` (``info``
    from :func:`segmentation.centres.map_centres`); only ``report.bias_*`` is written here.
    """
    X = features.reshape(-1, features.shape[-1])
    coef, bounds, refit, note = shading_refit(data, idx, features.shape[:-1], first, k_eff,
                                              params, n_ch, train)
    kept = first
    if refit is not None:
        report.bias_field_range = correct_bias(
            features, coef, degree=params.bias_degree, reference=-1.0, n_colour=n_ch,
            bounds=bounds, log_field=params.bias_method == "sharpen")
        kept = refit
    else:
        report.bias_note = note
    np.clip(X[:, :n_ch], -1.0, 1.0, out=X[:, :n_ch])
    return kept


def shading_refit(data, idx, sub_shape, first, k_eff, params, n_ch, train):
    """Phase 1.2b's fit, shared by both engines: the bias field fitted on the SOM sample ``data``
    (voxels ``idx`` of a grid of ``sub_shape``) and the map retrained on the corrected sample.

    Returns ``(coef, bounds, refit, note)``: ``refit`` the new map as ``(codebook, hits, qe,
    centres, info)`` when the field is kept, else None with ``note`` saying why it is not (the
    field raised the Davies–Bouldin index of the sample's clusters by more than the tolerance).
    """
    coords = [unit_coords(c, s) for c, s in zip(np.unravel_index(idx, sub_shape), sub_shape)]
    centres, info = first[3], first[4]
    db_before = sample_davies_bouldin(np.clip(data, -1.0, 1.0), centres,
                                      tail=info["bright_tail_voxels"] > 0, n_colour=n_ch)[0]
    rounds = 1 if params.bias_method == "sharpen" else params.bias_iterations
    for _ in range(rounds):
        coef, bounds, field_s = fit_shading(
            data, centres, coords, degree=params.bias_degree, method=params.bias_method,
            n_colour=n_ch, tail=info["bright_tail_voxels"] > 0)
        data_c = data.copy()
        data_c[:, :n_ch] = -1.0 + (data[:, :n_ch] + 1.0) / field_s[:, None]
        np.clip(data_c[:, :n_ch], -1.0, 1.0, out=data_c[:, :n_ch])
        codebook, hits, qe = train(data_c)  # the map again, on the corrected sample
        centres, info = map_centres(data_c, codebook, hits, _distinct_rows(data_c), k_eff,
                                    params, n_ch, clip=False)
    db_after = sample_davies_bouldin(data_c, centres, tail=info["bright_tail_voxels"] > 0,
                                     n_colour=n_ch)[0]
    if db_after <= db_before * _SHADING_DB_TOLERANCE:
        return coef, bounds, (codebook, hits, qe, centres, info), None
    # the field made the clusters clearly less distinct (Davies–Bouldin index up by more than
    # the tolerance): it took real contrast for shading — a photo's sky over its grass — so it
    # is not used
    return coef, bounds, None, (f"rejected: the fitted field (range {bounds[0]:.3f}–"
                                f"{bounds[1]:.3f}) raised the Davies–Bouldin index of the "
                                f"sample's clusters from {db_before:.3f} to {db_after:.3f}")
