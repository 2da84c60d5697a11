"""The pipeline: the paper's Phase 1 (Fig. 5) chained, timed, reported and cancellable.

    1.1 preprocess → scale to [-1, 1] → 1.2 SOM centres (→ 1.2b bias-field correction and
    the map again, ours) → 1.3 k-means rounds (+ busyness) → 1.4 Fisher (optional) → 1.5 edges
    → 1.6 majority vote + epsilon split → 2.1 object table

The work is restricted to ``mask`` (cropped to its bounding box first, so a small region is
cheap).  Everything outside the mask, and the background cluster, get the anonymous ID 0.

Here: the input checks, the report and :func:`segment`, which runs the phases in order; the
phases themselves are in :mod:`.phases_features` (1.1–1.2b) and :mod:`.phases_labels` (1.3–2.1).
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field

import numpy as np

from . import phases_features as feat
from . import phases_labels as lab
from .errors import Cancelled, SegmentationError
from .modality import detect_modality, resolve_params
from .params import SegmentParams

PHASES = ("preprocess", "som", "kmeans", "fisher", "edges", "recombine", "split", "objects")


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
    modality: str = ""  # the modality whose defaults filled the unset fields (params.modality)
    modality_reason: str = ""  # why: what the image showed, or "set in params"
    inner_background_voxels: int = 0  # background voxels away from the border, own cluster
    neck_split_created: int = 0  # objects the neck split added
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

    @contextmanager
    def phase(self, name):
        """``with ph.phase(name):`` = start, the body, end (no end when the body raises)."""
        self.start(name)
        yield
        self.end()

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
    if params.modality == "auto":
        report.modality, report.modality_reason = detect_modality(arr, spacing=spacing)
    else:
        report.modality, report.modality_reason = params.modality, "set in params"
    params = resolve_params(params, report.modality)
    ph = _Phases(report, progress, cancel)
    # the phases share the feature bundle ``f``, which alone holds the big arrays (features,
    # edges, labels): each phase drops what it no longer needs
    with ph.phase("preprocess"):  # 1.1, then features in [-1, 1]
        f = feat.preprocess(image, arr, spatial, mask, params, report)
    with ph.phase("som"):  # 1.2 SOM → k centres (1.2b shading)
        centres, k_eff, codebook, hits = feat.som_centres(f, arr, k, params, report)
    with ph.phase("kmeans"):  # 1.3 few rounds of k-means
        centres = lab.kmeans(f, centres, k_eff, params, report, ph)
    with ph.phase("fisher"):  # 1.4 Fisher refinement (optional)
        lab.fisher(f, centres, params, report, ph)
    with ph.phase("edges"):  # 1.5
        lab.edges(f, params, report)
    with ph.phase("recombine"):  # 1.6 majority vote, then background → 0
        cluster_of = lab.recombine(f, centres, params, report, ph)
        centres = lab.with_inner_background(centres, report)
    with ph.phase("split"):  # 1.6 the epsilon split
        cluster_of = lab.split(f, cluster_of, spacing, params, report, ph)
    with ph.phase("objects"):  # 2.1 object table on the input intensities
        labels, objects = lab.objects(f, arr, cluster_of, spacing, spatial)
        report.n_objects = len(objects)
    report.total_seconds = time.perf_counter() - t_start
    return SegmentResult(labels=labels, objects=objects, report=report, som_codebook=codebook,
                         som_hits=hits, centres=centres.astype(np.float32), params=params)
