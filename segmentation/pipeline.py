"""The pipeline: the paper's Phase 1 (Fig. 5) chained, timed, reported and cancellable.

    1.1 preprocess → scale to [-1, 1] → 1.2 SOM centres (→ 1.2b bias-field correction and
    the map again, ours) → 1.3 k-means rounds (+ busyness) → 1.4 Fisher (optional) → 1.5 edges
    → 1.6 majority vote + epsilon split → 2.1 object table

The work is restricted to ``mask`` (cropped to its bounding box first, so a small region is
cheap).  Everything outside the mask, and the background cluster, get the anonymous ID 0.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .bias import correct_bias, fit_shading, unit_coords
from .busyness import busyness_factor
from .edges import sobel_edges
from .errors import Cancelled, SegmentationError
from .fisher import fisher_refine
from .kmeans import kmeans_rounds
from .objects import ObjectInfo, object_table
from .params import SegmentParams
from .preprocess import equalize, highpass, lowpass, unit_range
from .recombine import majority_vote
from .centres import map_centres, sample_davies_bouldin
from .som import propose_k, train_som
from .split import epsilon_split
from . import _kernels

PHASES = ("preprocess", "som", "kmeans", "fisher", "edges", "recombine", "split", "objects")
_INVALID = 255
_SOM_SAMPLE = 60_000  # voxels the map is trained on and its hits are counted on
_SHADING_DB_TOLERANCE = 1.05  # a field may raise the sample's Davies–Bouldin index by ≤ 5 %
# (camera photo: +47 %, coffee: +13 % — layout taken for shading; a phantom draw whose field
# was right: +2 %)
_HU_AIR = -500.0  # an image with values below this is CT in HU: no bias-field correction


@dataclass
class SegmentReport:
    """What the pipeline did, with numbers; ``to_dict()`` is JSON-serialisable."""

    phase_seconds: dict = field(default_factory=dict)
    total_seconds: float = 0.0
    k_requested: int | None = None
    k_used: int = 0
    intensity_range: tuple = (0.0, 0.0)
    som_quantisation_error: float = 0.0
    som_nodes_with_hits: int = 0
    bright_tail_voxels: int = 0  # SOM-sample voxels of a bright mode the map missed (0 = none)
    bias_field_range: tuple | None = None  # (min, max) of the corrected shading field; None = off
    bias_note: str = ""  # why the bias-field correction did not run, when it was asked for
    centre_rule: str = ""  # which codebook → centres rule centres="select" kept
    centre_scores: dict = field(default_factory=dict)  # its Davies–Bouldin index per rule
    tail_protected: int = 0  # voxels of that mode's cluster the vote left alone
    kmeans_inertia: list = field(default_factory=list)
    fisher_reading: str = "off"
    j_before: float | None = None
    j_after: float | None = None
    fisher_moves: int = 0
    edge_fraction: float = 0.0
    vote_changes: list = field(default_factory=list)
    split_created: int = 0
    n_objects: int = 0
    warnings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain JSON types only."""
        d = asdict(self)
        d["intensity_range"] = list(d["intensity_range"])
        if d["bias_field_range"] is not None:
            d["bias_field_range"] = list(d["bias_field_range"])
        return d


@dataclass
class SegmentResult:
    """Output of :func:`segment`.

    Attributes
    ----------
    labels : ndarray uint8 (uint16 above 255 objects), the image's spatial shape; 0 = anonymous.
    objects : list of ObjectInfo, one per non-zero ID present.
    report : SegmentReport
    som_codebook : ndarray (rows, cols, features) float32 — the trained map, features in [-1, 1].
    som_hits : ndarray (rows, cols) int64
    centres : ndarray (k_used, features) — final cluster centres, brightness order.
    params : SegmentParams — what was used.
    """

    labels: np.ndarray
    objects: list
    report: SegmentReport
    som_codebook: np.ndarray
    som_hits: np.ndarray
    centres: np.ndarray
    params: SegmentParams

    def to_dict(self) -> dict:
        """Report, params and object table as JSON-ready data (labels left out)."""
        return {"report": self.report.to_dict(), "params": self.params.to_dict(),
                "objects": [o.to_dict() for o in self.objects]}


class _Phases:
    """Times phases, reports progress, honours cancel between phases."""

    def __init__(self, report, progress, cancel):
        self.report, self.progress, self.cancel = report, progress, cancel
        self.name, self.t0 = None, 0.0

    def start(self, name):
        self.check()
        self.name, self.t0 = name, time.perf_counter()
        self.tick(0.0)

    def tick(self, fraction):
        if self.progress is not None:
            self.progress(self.name, float(min(max(fraction, 0.0), 1.0)))

    def sub(self):
        return lambda f: self.tick(f)

    def end(self):
        self.report.phase_seconds[self.name] = time.perf_counter() - self.t0
        self.tick(1.0)

    def check(self):
        if self.cancel is not None and self.cancel():
            raise Cancelled("segmentation cancelled")


def _validate_image(image, channel_axis):
    arr = np.asarray(image)
    if arr.dtype.kind == "b":
        arr = arr.astype(np.uint8)
    if arr.dtype.kind not in "iuf":
        raise SegmentationError(f"image must be numeric, got dtype {arr.dtype} (shape {arr.shape})")
    if channel_axis is not None:
        if not isinstance(channel_axis, (int, np.integer)) or not -arr.ndim <= channel_axis < arr.ndim:
            raise SegmentationError(f"channel_axis={channel_axis!r} is out of range for an image "
                                    f"of shape {arr.shape}")
        arr = np.moveaxis(arr, int(channel_axis), -1)
        n_ch = arr.shape[-1]
        if not 1 <= n_ch <= 8:
            raise SegmentationError(f"channel_axis={channel_axis} has {n_ch} entries in an image "
                                    f"of shape {np.asarray(image).shape}; a colour axis has 1–8 "
                                    "(RGB = 3) — is it the right axis?")
        spatial = arr.shape[:-1]
    else:
        spatial = arr.shape
        arr = arr[..., None]
    if len(spatial) not in (2, 3):
        raise SegmentationError(f"image of shape {np.asarray(image).shape} is not 2D or 3D "
                                f"(channel_axis={channel_axis}); pass channel_axis for colour")
    if min(spatial) < 1:
        raise SegmentationError(f"image of shape {np.asarray(image).shape} is empty")
    if int(np.prod(spatial)) < 2:
        raise SegmentationError(f"image of shape {np.asarray(image).shape} has a single voxel; "
                                "segmentation needs at least two")
    if arr.dtype.kind == "f":
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        if bad:
            raise SegmentationError(f"image contains {bad} NaN or infinite value(s) (shape "
                                    f"{np.asarray(image).shape}); replace them first, e.g. "
                                    "np.nan_to_num")
    return arr, tuple(spatial)


def _validate_rest(k, spacing, mask, spatial, params):
    if params is None:
        params = SegmentParams()
    elif not isinstance(params, SegmentParams):
        raise SegmentationError(f"params must be a SegmentParams, got {type(params).__name__}")
    else:
        params.validate()
    if k is not None and (isinstance(k, bool) or not isinstance(k, (int, np.integer))
                          or not 2 <= k <= 254):
        raise SegmentationError(f"k={k!r} must be an integer in 2..254 (or None to let the map "
                                "propose k)")
    if spacing is None:
        spacing = (1.0,) * len(spatial)
    spacing = tuple(float(s) for s in np.ravel(spacing))
    if len(spacing) != len(spatial) or not all(math.isfinite(s) and s > 0 for s in spacing):
        raise SegmentationError(f"spacing {spacing} must hold {len(spatial)} positive numbers "
                                f"for an image of spatial shape {spatial}")
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != spatial:
            raise SegmentationError(f"mask shape {m.shape} differs from the image's spatial shape "
                                    f"{spatial}; resample the mask onto the image grid")
        mask = m.astype(bool, copy=False)
        if np.count_nonzero(mask) < 2:
            raise SegmentationError(f"mask selects {np.count_nonzero(mask)} voxel(s); it needs at "
                                    "least two")
    return params, spacing, mask


def _bbox(mask):
    sl = []
    for ax in range(mask.ndim):
        other = tuple(a for a in range(mask.ndim) if a != ax)
        idx = np.flatnonzero(mask.any(axis=other))
        sl.append(slice(int(idx[0]), int(idx[-1]) + 1))
    return tuple(sl)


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


def _compact_members(labels, cluster, least):
    """Voxels of ``cluster`` with at least ``least`` neighbours (8 in 2D, 26 in 3D) of it too.

    The bright-tail cluster (a lesion) is small: the plain vote erodes its whole surface layer
    pass after pass.  Its members that sit inside a compact blob are protected from the vote;
    isolated ones (noise in the tail of the bone intensities) are still voted away.
    """
    from scipy import ndimage as ndi

    mine = labels == cluster
    if not mine.any():
        return mine
    box = tuple(slice(max(int(i.min()) - 1, 0), int(i.max()) + 2) for i in np.nonzero(mine))
    sub = mine[box].astype(np.float32)
    n_nb = ndi.uniform_filter(sub, size=3, mode="constant") * np.float32(3 ** sub.ndim) - sub
    out = np.zeros_like(mine)
    out[box] = (sub > 0) & (n_nb >= least - 0.5)
    return out


def _correct_shading(features, data, idx, first, k_eff, params, n_ch, report, train):
    """Phase 1.2b: fit the bias field on the SOM sample, retrain the map on the corrected sample,
    and divide every voxel of ``features`` (spatial + (d,), in place) by the field — unless the
    field raises the Davies–Bouldin index of the sample's clusters by more than 5 %; then the
    first map stays.  Either way the colour features are clipped to [-1, 1] at the end.

    ``first`` and the return value are maps as ``(codebook, hits, qe, centres, info)`` (``info``
    from :func:`segmentation.centres.map_centres`); only ``report.bias_*`` is written here.
    """
    sub_shape = features.shape[:-1]
    X = features.reshape(-1, features.shape[-1])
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
    kept = first
    if db_after <= db_before * _SHADING_DB_TOLERANCE:
        report.bias_field_range = correct_bias(
            features, coef, degree=params.bias_degree, reference=-1.0, n_colour=n_ch,
            bounds=bounds, log_field=params.bias_method == "sharpen")
        kept = (codebook, hits, qe, centres, info)
    else:
        # the field made the clusters clearly less distinct (Davies–Bouldin index up by more
        # than the tolerance): it took real contrast for shading — a photo's sky over its
        # grass — so it is not used
        report.bias_note = (f"rejected: the fitted field (range {bounds[0]:.3f}–"
                            f"{bounds[1]:.3f}) raised the Davies–Bouldin index of the "
                            f"sample's clusters from {db_before:.3f} to {db_after:.3f}")
    np.clip(X[:, :n_ch], -1.0, 1.0, out=X[:, :n_ch])
    return kept


def segment(image, *, k: int | None = 5, params: SegmentParams | None = None, spacing=None,
            channel_axis: int | None = None, mask=None, progress=None, cancel=None) -> SegmentResult:
    """Segment a 2D grey, 2D colour or 3D image into objects (the paper's Phase 1).

    Parameters
    ----------
    image : ndarray
        2D ``(rows, cols)``, 3D ``(X, Y, Z)``, or either with a colour axis (``channel_axis``).
        Any numeric dtype; NaN/inf are an error.
    k : int or None
        Number of intensity clusters including the background one (2..254).  None lets the SOM
        propose k (2..``params.auto_k_max``).  If the image has fewer distinct values than k,
        k is lowered to that number (a warning in ``report.warnings``).
    params : SegmentParams or None
        All other options (defaults measured best, see docs/segmentation.md).
    spacing : sequence of float or None
        mm per spatial axis; used for ``volume_ml`` and the epsilon split (default 1 mm).
    channel_axis : int or None
        The colour axis of a colour image.
    mask : bool ndarray of the spatial shape, or None
        Only voxels inside are segmented; outside is ID 0.
    progress : callable(phase: str, fraction: float) or None
        Called at the start (0.0) and end (1.0) of each phase in ``PHASES`` and in between.
    cancel : callable() -> bool or None
        Polled between phases and inside long loops; True raises :class:`Cancelled`.

    Returns
    -------
    SegmentResult

    Examples
    --------
    >>> img = np.zeros((40, 40), np.float32); img[5:15, 5:15] = 100; img[25:35, 20:35] = 200
    >>> res = segment(img, k=3)
    >>> sorted(np.unique(res.labels).tolist()), [round(o.mean_intensity) for o in res.objects]
    ([0, 1, 2], [100, 200])
    """
    t_start = time.perf_counter()
    arr, spatial = _validate_image(image, channel_axis)
    params, spacing, mask = _validate_rest(k, spacing, mask, spatial, params)
    report = SegmentReport(k_requested=None if k is None else int(k))
    ph = _Phases(report, progress, cancel)
    nd = len(spatial)
    n_ch = arr.shape[-1]

    # ---- 1.1 pre-processing, then features in [-1, 1]
    ph.start("preprocess")
    shading = params.bias_degree > 0
    if shading and float(np.min(arr)) < _HU_AIR:
        # CT in Hounsfield units is calibrated: there is no multiplicative shading to remove,
        # and a field fitted to its body histogram (all soft tissue within ~6 % of HU + 1000)
        # only shifts tissues by tens of HU (bone Dice 0.63 → 0.37 on the shared CT)
        shading = False
        report.bias_note = ("skipped: the image holds values below -500 (CT in Hounsfield "
                            "units has no multiplicative shading)")
    box = _bbox(mask) if mask is not None else tuple(slice(0, s) for s in spatial)
    work = arr[box]
    mask_c = mask[box] if mask is not None else None
    sub_shape = work.shape[:-1]
    n = int(np.prod(sub_shape))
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
            n_diag = 4 if nd == 2 else 8
            X[:, n_ch] = busyness_factor(grey).reshape(n) * np.float32(params.busyness_weight / n_diag)
    if n_ch > 1:
        del feats
    valid = None if mask_c is None else np.ascontiguousarray(mask_c.reshape(n))
    ph.end()

    # ---- 1.2 SOM → k centres
    ph.start("som")
    idx = _sample(valid, n, _SOM_SAMPLE, params.seed)
    data = np.ascontiguousarray(X[idx])  # unclipped when the bias field is corrected below

    def train(sample):
        return train_som(sample, rows=params.som_rows, cols=params.som_cols,
                         steps=params.som_steps, refine_steps=params.som_refine_steps,
                         seed=params.seed, n_colour=n_ch)

    codebook, hits, qe = train(np.clip(data, -1.0, 1.0) if shading else data)
    k_eff = propose_k(codebook, hits, k_max=params.auto_k_max, hit_power=params.hit_power) \
        if k is None else int(k)
    # k above the number of distinct INPUT values: lower k (pre-processing may have created
    # new values, but clusters beyond the input's own values would only split noise)
    raw = arr[box]  # a view; only the sample is gathered (no copy of the crop)
    n_distinct = len(np.unique(raw[np.unravel_index(idx, sub_shape)], axis=0))
    if n_distinct < k_eff:  # rare: then the exact count over the region is worth its cost
        rows = raw.reshape(n, n_ch)
        n_distinct = len(np.unique(rows if valid is None else rows[valid], axis=0))
        if n_distinct < 2:
            raise SegmentationError(f"image is constant inside the region (value {lo:g}); "
                                    "segmentation needs at least two distinct values")
        if n_distinct < k_eff:
            report.warnings.append(f"k={k_eff} is more than the {n_distinct} distinct values; "
                                   f"using k={n_distinct}")
            k_eff = n_distinct
    del raw
    distinct = _distinct_rows(data)
    if len(distinct) <= k_eff:
        k_eff = len(distinct)
        centres = distinct[np.argsort(distinct[:, :n_ch].mean(1), kind="stable")].astype(np.float64)
        if shading:
            np.clip(X[:, :n_ch], -1.0, 1.0, out=X[:, :n_ch])
    else:
        centres, info = map_centres(data, codebook, hits, distinct, k_eff, params, n_ch,
                                    clip=shading)
        if shading:
            codebook, hits, qe, centres, info = _correct_shading(
                X.reshape(sub_shape + (d,)), data, idx, (codebook, hits, qe, centres, info),
                k_eff, params, n_ch, report, train)
        for name, value in info.items():  # bright_tail_voxels, centre_rule, centre_scores
            setattr(report, name, value)
    report.som_quantisation_error = qe
    report.som_nodes_with_hits = int(np.count_nonzero(hits))
    del data
    ph.end()

    # ---- 1.3 few rounds of k-means
    ph.start("kmeans")
    fixed = None
    if report.bright_tail_voxels:  # anchor the tail centre (the brightest): a rare mode's mean
        # is dragged into the big neighbouring class's tail and the lesion is lost
        fixed = np.zeros(len(centres), np.bool_)
        fixed[int(np.argmax(centres[:, :n_ch].mean(1)))] = True
    labels, centres, counts, inertia = kmeans_rounds(X, centres, rounds=params.kmeans_rounds,
                                                     valid=valid, fixed=fixed, cancel=cancel,
                                                     progress=ph.sub())
    report.kmeans_inertia = inertia
    # drop empty clusters and order the rest by brightness
    present = np.flatnonzero(counts > 0)
    order = present[np.argsort(centres[present, :n_ch].mean(1), kind="stable")]
    remap = np.full(256, _INVALID, np.uint8)
    remap[order] = np.arange(len(order), dtype=np.uint8)
    labels = remap[labels]
    centres = centres[order]
    counts = counts[order]
    k_used = len(order)
    if k_used < k_eff:
        report.warnings.append(f"{k_eff - k_used} cluster(s) came out empty; using k={k_used}")
    report.k_used = k_used
    ph.end()

    # ---- 1.4 Fisher refinement (optional)
    ph.start("fisher")
    report.fisher_reading = params.fisher
    if params.fisher != "off" and k_used >= 2:
        cand = None
        if params.fisher_scope == "ambiguous":
            amb = np.empty(n, np.float32)
            _kernels.ambiguity(X, np.ones(n, np.bool_) if valid is None else valid, centres, amb)
            cand = amb >= params.fisher_ambiguity
            del amb
        labels, info = fisher_refine(X, labels, k=k_used, reading=params.fisher,
                                     sweeps=params.fisher_sweeps, tol=params.fisher_tol,
                                     min_fraction=params.fisher_min_fraction, candidates=cand,
                                     nearest_only=params.fisher_targets == "nearest",
                                     cancel=cancel, progress=ph.sub())
        report.j_before, report.j_after = info["j_before"], info["j_after"]
        report.fisher_moves = info["moves"]
        counts = info["counts"]
        centres[counts > 0] = info["centres"][counts > 0]  # refined (the vote gate uses them)
    ph.end()

    labels = labels.reshape(sub_shape)

    # ---- 1.5 edges
    ph.start("edges")
    edges = None
    if params.edges and params.vote_iterations > 0:
        edges = sobel_edges(grey, threshold=params.edge_threshold, gap=params.edge_gap,
                            min_length=params.edge_min_length, mask=mask_c)
        report.edge_fraction = float(np.count_nonzero(edges)) / max(
            n if mask_c is None else int(np.count_nonzero(mask_c)), 1)
    del grey
    ph.end()

    # ---- 1.6 majority vote, then background → 0, then the epsilon split
    ph.start("recombine")
    if params.vote_iterations > 0 and report.bright_tail_voxels and params.tail_protect > 0:
        keep = _compact_members(labels, k_used - 1, params.tail_protect)
        report.tail_protected = int(np.count_nonzero(keep))
        edges = keep if edges is None else (edges | keep)
    if params.vote_iterations > 0:
        gated = params.vote_gate > 0
        labels, changes = majority_vote(labels, edges=edges, iterations=params.vote_iterations,
                                        min_votes=params.vote_min, invalid=_INVALID,
                                        features=X.reshape(sub_shape + (d,)) if gated else None,
                                        centres=centres if gated else None,
                                        gate=params.vote_gate, cancel=cancel, return_changes=True)
        report.vote_changes = changes
    del edges, X
    counts = np.bincount(labels.ravel(), minlength=256)[:k_used]  # 255 (outside) is dropped
    if params.background == "darkest":
        bg = 0
    elif params.background == "largest":
        bg = int(np.argmax(counts))
    else:
        bg = None
    id_of = np.zeros(256, np.uint8)  # cluster → object ID; invalid → 0
    cluster_of = [bg if bg is not None else -1]  # ID → cluster (ID 0: the background cluster)
    nxt = 1
    for c in range(k_used):
        if c == bg:
            continue
        id_of[c] = nxt
        cluster_of.append(c)
        nxt += 1
    labels = id_of[labels]
    ph.end()

    ph.start("split")
    if params.epsilon_mm is not None:
        labels, parent, created = epsilon_split(
            labels, epsilon_mm=params.epsilon_mm, spacing=spacing,
            min_fraction=params.split_min_fraction, min_voxels=params.split_min_voxels,
            cancel=cancel)
        report.split_created = created
        cluster_of = [cluster_of[int(p)] for p in parent]
    ph.end()

    # ---- 2.1 object table on the input intensities (grey = mean of the channels)
    ph.start("objects")
    raw = arr[box]
    raw_grey = raw[..., 0] if n_ch == 1 else raw.mean(-1, dtype=np.float32)
    objects = object_table(labels, raw_grey, spacing=spacing, cluster_of=cluster_of)
    offset = [s.start for s in box]
    if any(offset):
        objects = [ObjectInfo(id=o.id, voxel_count=o.voxel_count, volume_ml=o.volume_ml,
                              bbox=(tuple(a + b for a, b in zip(o.bbox[0], offset)),
                                    tuple(a + b for a, b in zip(o.bbox[1], offset))),
                              centroid=tuple(a + b for a, b in zip(o.centroid, offset)),
                              mean_intensity=o.mean_intensity, cluster=o.cluster)
                   for o in objects]
    if mask is not None:
        full = np.zeros(spatial, labels.dtype)
        full[box] = labels
        labels = full
    report.n_objects = len(objects)
    ph.end()
    report.total_seconds = time.perf_counter() - t_start
    return SegmentResult(labels=labels, objects=objects, report=report, som_codebook=codebook,
                         som_hits=hits, centres=centres.astype(np.float32), params=params)
