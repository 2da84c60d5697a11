"""``segment_chunked``: the pipeline of :func:`segmentation.segment` on a chunked (dask) volume.

The phases and the report are the in-memory ones (``pipeline.PHASES``); each phase is a pass of
block tasks over scratch zarr stores in ``scratch`` (a folder every worker can reach), and the
client keeps only small things: the samples (260 000 voxels), the centres, per-block sums and the
component table.  See the modules of this package for how each phase is chunked and where it
can differ from memory (k-means float sums; Fisher's visiting order).
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .. import phases_features as pf
from .. import phases_labels as pf_labels
from ..errors import SegmentationError
from ..params import SegmentParams
from ..pipeline import SegmentReport, _Phases
from . import components, labels as lab
from . import necks as chunked_necks
from .centres import som_centres
from .features import (PERCENTILE_SAMPLE, FeatureMap, StoredFeatures, filter_depths,
                       filter_stores, gather, stage_features, stage_input)
from ._blocks import Grid, Store, from_zarr, run_tasks

#: the staged store's (min, max) attribute (``tagcast.io.chunked.stage_array`` writes it)
RANGE_ATTR = "tagcast_value_range"

#: What the chunked engine does differently from memory, for the report.
DIFFERENCES = ("k-means: per-block float sums added in block order (last bits of the centres); "
               "Fisher: the sweep restarts its running means at task boundaries (last bits), and "
               "goes block by block instead of in raster order when a raster slab exceeds the "
               "task budget (fisher_order); neck split: a component whose box exceeds the task "
               "budget is left whole (neck_split.left_whole); every other phase is exact")

# Fields the chunked engine supports only at these values (why in the error).
_ONLY = {
    "equalize": (("none",), "histogram equalisation needs the whole volume's histogram"),
    "edges": ((False,), "the edge phase follows edges across the whole volume"),
    "busyness_weight": ((0, 0.0), "the busyness feature is not chunked yet"),
    "vote_gate": ((0, 0.0), "the gated vote is not chunked yet"),
}
#: Every SegmentParams field this engine knows; a newer field must be off (or absent).
KNOWN = {"seed", "clip_percentiles", "equalize", "clahe_clip", "lowpass", "lowpass_sigma",
         "median_size", "highpass_amount", "highpass_sigma", "som_rows", "som_cols",
         "som_steps", "som_refine_steps", "centres", "hit_power", "bias_degree", "bias_method",
         "bias_iterations", "background_first", "bright_tail", "tail_protect", "tail_swap",
         "kmeans_rounds", "busyness_weight", "fisher", "fisher_sweeps", "fisher_tol",
         "fisher_min_fraction", "fisher_scope", "fisher_targets", "fisher_ambiguity", "edges",
         "edge_threshold", "edge_gap", "edge_min_length", "vote_iterations", "vote_min",
         "vote_gate", "epsilon_mm", "split_min_fraction", "split_min_voxels", "background",
         "auto_k_max", "modality", "spatial_prior", "mrf_beta", "mrf_iterations",
         "centre_init", "inner_background", "necks", "neck_depth_mm", "split_radius_fraction"}


@dataclass
class ChunkedResult:
    """Output of :func:`segment_chunked`: like ``SegmentResult``, but the labels stay in a
    store (``labels.read(...)``, or ``labels_array()`` for a dask array of them)."""

    labels: Store
    objects: list
    report: SegmentReport
    som_codebook: np.ndarray
    som_hits: np.ndarray
    centres: np.ndarray
    params: SegmentParams
    engine: dict

    def labels_array(self):
        """The labels as a dask array (read from the store)."""
        return from_zarr(self.labels.path)

    def to_dict(self) -> dict:
        return {"report": self.report.to_dict(), "params": self.params.to_dict(),
                "objects": [o.to_dict() for o in self.objects], "engine": dict(self.engine)}


def check_params(params: SegmentParams) -> None:
    """Raise SegmentationError naming the first field the chunked engine cannot run."""
    for f in fields(params):
        v = getattr(params, f.name)
        if f.name in _ONLY and v is None:
            continue  # the modality's default, checked once resolved
        if f.name in _ONLY:
            allowed, why = _ONLY[f.name]
            if not any(v is a or (type(v) is type(a) and v == a) for a in allowed):
                raise SegmentationError(
                    f"the dask engine runs SegmentParams.{f.name} = {allowed[0]!r} only, not "
                    f"{v!r} ({why}); set \"{f.name}\": {_json(allowed[0])} in --params or use "
                    "--engine memory")
        elif f.name not in KNOWN and v not in (None, False, 0, 0.0, "off", "none"):
            raise SegmentationError(
                f"the dask engine does not know SegmentParams.{f.name} (newer than the engine); "
                f"switch it off in --params or use --engine memory")


def _json(v) -> str:
    return {True: "true", False: "false", None: "null"}.get(v, repr(v).replace("'", '"')) \
        if not isinstance(v, (int, float)) or isinstance(v, bool) else repr(v)


def _resolve(params, image, spacing, report):
    """The modality's defaults for the fields left at None (as ``pipeline.segment``), detected
    from the volume's minimum (one reduction) — all that ``detect_modality`` reads of a 3D
    grey volume."""
    if not hasattr(params, "modality"):
        return params
    from ..modality import detect_modality, resolve_params

    if params.modality == "auto":
        lo = _minimum(image)
        proxy = np.full((1, 1, 1, 1), lo, dtype=image.dtype)
        report.modality, report.modality_reason = detect_modality(proxy, spacing=spacing)
    else:
        report.modality, report.modality_reason = params.modality, "set in params"
    resolved = resolve_params(params, report.modality)
    # a field left to the modality whose default this engine cannot run takes the value it can
    # run, and the report says so (a value the caller set is refused by check_params instead)
    own = {}
    for name in (f.name for f in fields(params)):
        if name in _ONLY and getattr(params, name) is None:
            allowed, why = _ONLY[name]
            value = getattr(resolved, name)
            if not any(value is a or (type(value) is type(a) and value == a) for a in allowed):
                own[name] = allowed[0]
                report.warnings.append(
                    f"the {report.modality} default {name}={_json(value)} is not run by the dask "
                    f"engine ({why}): it ran {name}={_json(allowed[0])}; --engine memory "
                    "applies the default")
    return resolved.replace(**own) if own else resolved


def _validate(image, k, params, spacing):
    if image.ndim != 3:
        raise SegmentationError(f"the dask engine segments 3D grey volumes; got shape "
                                f"{image.shape} (use the in-memory engine for 2D or colour)")
    if np.dtype(image.dtype).kind not in "biuf":
        raise SegmentationError(f"image must be numeric, got dtype {image.dtype}")
    if int(np.prod(image.shape)) < 2:
        raise SegmentationError(f"image of shape {image.shape} has fewer than two voxels")
    if params is None:
        params = SegmentParams()
    elif not isinstance(params, SegmentParams):
        raise SegmentationError(f"params must be a SegmentParams, got {type(params).__name__}")
    params.validate()
    if k is not None and (isinstance(k, bool) or not isinstance(k, (int, np.integer))
                          or not 2 <= k <= 254):
        raise SegmentationError(f"k={k!r} must be an integer in 2..254 (or None)")
    spacing = (1.0,) * 3 if spacing is None else tuple(float(s) for s in np.ravel(spacing))
    if len(spacing) != 3 or not all(math.isfinite(s) and s > 0 for s in spacing):
        raise SegmentationError(f"spacing {spacing} must hold 3 positive numbers")
    return params, spacing


def segment_chunked(image, *, k: int | None = 5, params: SegmentParams | None = None,
                    spacing=None, scratch, progress=None, cancel=None,
                    task_budget: int | None = None, staged=None) -> ChunkedResult:
    """Segment a 3D grey dask array as :func:`segmentation.segment` does, chunk by chunk.

    Parameters
    ----------
    image : dask.array.Array (X, Y, Z), numeric; its chunks are the engine's blocks (regular
        chunks, each at least as deep as the largest halo: 4·sigma of a Gaussian, the vote's
        passes).
    k, params, spacing, progress, cancel : as :func:`segmentation.segment`; the parameters
        must be ones this engine runs (:func:`check_params`).
    scratch : folder for the scratch stores (must be reachable by every worker; removed by
        the caller).  The labels end up in ``scratch/labels.zarr``.
    task_budget : bytes one task may hold beyond its block (the Fisher chain's raster slabs);
        default a third of the smallest worker's memory limit (a quarter for workers of two
        threads: :func:`_task_budget`), or 1 GiB.
    staged : path of a zarr store that holds exactly ``image`` (its shape and dtype), e.g. the
        copy :func:`tagcast.io.chunked.stage_array` made of a NIfTI, which ``image`` reads:
        the filters read it as the raw store instead of copying the input again (the store
        is left in place; its (min, max) attribute, when there, spares a pass over it).

    Tasks run on the active dask.distributed client, else in this process.

    Returns
    -------
    ChunkedResult
    """
    t_start = time.perf_counter()
    params, spacing = _validate(image, k, params, spacing)
    report = SegmentReport(k_requested=None if k is None else int(k))
    check_params(params)  # the fields the caller set, before any work (the rest once resolved)
    chunks = tuple(int(c[0]) for c in image.chunks)
    if any(len(set(c[:-1])) > 1 or c[-1] > c[0] for c in image.chunks):
        raise SegmentationError(f"the dask engine needs regular chunks, got {image.chunks}")
    grid = Grid(tuple(int(s) for s in image.shape), chunks)
    scratch = Path(scratch)
    scratch.mkdir(parents=True, exist_ok=True)
    ph = _Phases(report, progress, cancel)
    tasks_run = 0
    task_budget = int(task_budget) if task_budget is not None else _task_budget()

    with ph.phase("preprocess"):
        # the input read once, into a raw store (its min decides the modality's defaults) —
        # unless the caller's own copy of it is that store already (``staged``)
        raw, raw_range = _raw_store(image, grid, staged, scratch, ph)
        _minimum.__dict__["cache"] = {image.name: raw_range[0]}
        params = _resolve(params, image, spacing, report)
        check_params(params)
        shading = _shading_runs(params, image, report)
        filt = filter_stores(raw, params, scratch, lambda f: ph.tick(0.2 + 0.5 * f), ph.cancel)
        n = grid.n_blocks
        rng = np.random.default_rng(params.seed)
        total = int(np.prod(grid.shape))
        pct_idx = rng.integers(0, total, PERCENTILE_SAMPLE) if total > PERCENTILE_SAMPLE \
            else np.arange(total)
        som_idx = pf._sample(None, total, pf._SOM_SAMPLE, params.seed)
        pct_vals, som_vals, som_raw = gather(filt, [pct_idx, som_idx], raw=raw,
                                             tick=lambda f: ph.tick(0.7 + 0.3 * f),
                                             cancel=ph.cancel)
        lo, hi = _percentiles(pct_vals, params, filt, raw_range)
        report.intensity_range = (lo, hi)
        fmap = FeatureMap(lo=lo, hi=hi, shape=grid.shape, shading=shading)
        if filt is not raw and staged is None:
            shutil.rmtree(raw.path, ignore_errors=True)
        tasks_run += (int(staged is None) + len(filter_depths(params)) + 1) * n
    with ph.phase("som"):
        data = fmap.scaled(som_vals).reshape(-1, 1)
        centres, k_eff, codebook, hits = som_centres(
            data, som_raw, som_idx, fmap, k, params, report,
            count_distinct=lambda: _count_distinct(image))
        feats = Store(scratch / "features.zarr", grid, np.float32)
        report.bias_field_range = stage_features(filt, feats, fmap, ph.tick, ph.cancel)
        tasks_run += n
        if filt is not raw or staged is None:  # (the caller's store: the input, read later)
            shutil.rmtree(filt.path, ignore_errors=True)
        filt, fmap = feats, StoredFeatures()
    with ph.phase("kmeans"):
        centres, cen, remap, stats = lab.kmeans(filt, fmap, centres, params, report, ph)
        tasks_run += n * (params.kmeans_rounds + 1)
    stores = [Store(scratch / "labels_a.zarr", grid, np.uint8),
              Store(scratch / "labels_b.zarr", grid, np.uint8)]
    with ph.phase("fisher"):
        src, fisher_order = lab.fisher(filt, fmap, centres, cen, remap, stats, stores, params,
                                       report, ph, budget_bytes=task_budget)
        tasks_run += (grid.counts[0] if fisher_order == "raster" else n) * max(
            1, params.fisher_sweeps)
        if fisher_order == "blocks":
            report.warnings.append("Fisher swept block by block (a raster slab of "
                                   f"{grid.chunks[0]}×{grid.shape[1]}×{grid.shape[2]} voxels "
                                   "exceeds the task budget): its result depends on the "
                                   "order and differs from the in-memory engine's")
    with ph.phase("edges"):
        pass  # check_params refuses params.edges: nothing to find
    with ph.phase("recombine"):
        voted_out = stores[1] if src is stores[0] else stores[0]
        if getattr(params, "spatial_prior", "vote") == "mrf" and report.k_used >= 2:
            voted, counts = lab.potts(filt, src, voted_out, params, report, ph)
            tasks_run += n * (params.mrf_iterations + 1)
        else:
            voted, counts = lab.vote(src, voted_out, params, report, ph)
        n_clusters = report.k_used
        if getattr(params, "inner_background", False) and params.background == "darkest" \
                and report.k_used >= 2:
            bg_local = Store(scratch / "background.zarr", grid, np.int32)
            inner = components.inner_background(voted, bg_local, report.k_used, params,
                                                report, ph)
            shutil.rmtree(bg_local.path, ignore_errors=True)
            tasks_run += n + sum(c - 1 for c in grid.counts)
            if inner:  # the store holds it as cluster k_used; memory numbers it 1 and moves
                # the others up one (brightness order): the same permutation, applied on read
                perm = np.arange(256)
                perm[1:report.k_used] += 1
                perm[report.k_used] = 1
                counts = counts.copy()
                counts[0] -= inner
                counts[report.k_used] += inner
                permuted = np.zeros_like(counts)
                np.add.at(permuted, perm, counts)
                counts = permuted
                n_clusters += 1
                centres = pf_labels.with_inner_background(centres, report)
        id_of, cluster_of = lab.background_to_zero(counts, n_clusters, params)
        id_counts = np.bincount(id_of[:n_clusters], weights=counts[:n_clusters],
                                minlength=int(id_of.max()) + 1).astype(np.int64)
        if n_clusters > report.k_used:
            id_of = id_of[perm]  # stored cluster → ID
        id_counts[0] = 0
        tasks_run += n
    with ph.phase("split"):
        moves, n_ids = {}, len(cluster_of)
        local_store = cuts = None
        necks = bool(getattr(params, "necks", False))
        if params.epsilon_mm is not None or necks:
            local_store = Store(scratch / "components.zarr", grid, np.int32)
            moves, parent, n_split, comps = components.split(
                voted, local_store, id_of, id_counts, spacing, params, report,
                _Share(ph, 0.0, 0.5 if necks else 1.0), epsilon=params.epsilon_mm is not None)
            tasks_run += n + sum(c - 1 for c in grid.counts)
            if params.epsilon_mm is not None:
                cluster_of = [cluster_of[int(p)] for p in parent]
                n_ids = n_split
            if necks:
                cuts, source, n_ids = chunked_necks.split(
                    local_store, comps, comps.ids(), n_split, scratch, spacing, params, report,
                    _Share(ph, 0.5, 1.0), budget_bytes=task_budget)
                cluster_of = [cluster_of[int(p)] for p in source]
                tasks_run += cuts.tasks
    with ph.phase("objects"):
        out = Store(scratch / "labels.zarr", grid, np.uint8 if n_ids <= 256 else np.uint16)
        objects = components.final_labels(voted, local_store, out, image, id_of, moves, n_ids,
                                          cluster_of, spacing, ph, necks=cuts)
        report.n_objects = len(objects)
        tasks_run += n
    report.total_seconds = time.perf_counter() - t_start
    engine = {"name": "dask", "chunks": list(chunks), "blocks": grid.n_blocks,
              "tasks": int(tasks_run), "fisher_order": fisher_order,
              "task_budget_bytes": int(task_budget), "differences": DIFFERENCES}
    if cuts is not None:
        engine["neck_split"] = dict(cuts.stats)
    return ChunkedResult(labels=out, objects=objects, report=report, som_codebook=codebook,
                         som_hits=hits, centres=np.asarray(centres, np.float32), params=params,
                         engine=engine)


def _raw_store(image, grid, staged, scratch, ph):
    """``(raw store, (min, max))`` for the filters: the caller's ``staged`` store read as it
    is, or the input's blocks copied into ``scratch/input_raw.zarr`` (read once)."""
    if staged is None:
        raw = Store(scratch / "input_raw.zarr", grid, image.dtype)
        return raw, stage_input(image, raw, lambda f: ph.tick(0.2 * f), ph.cancel)
    import zarr

    arr = zarr.open_array(str(staged), mode="r")
    if tuple(arr.shape) != tuple(grid.shape) or np.dtype(arr.dtype) != np.dtype(image.dtype):
        raise SegmentationError(f"staged store {staged} holds {arr.shape} {arr.dtype}, not the "
                                f"image's {grid.shape} {image.dtype}")
    raw = Store(staged, grid, image.dtype, create=False)
    attr = arr.attrs.get(RANGE_ATTR)
    if attr is None:  # a store without the copy's count: one read-only pass
        lo, hi = (v for v in run_tasks([image.min(), image.max()]))
    else:
        lo, hi = (np.dtype(image.dtype).type(v) for v in attr)
    ph.tick(0.2)
    return raw, (lo, hi)


class _Share:
    """A phase's progress and cancel for a part of it: ticks 0..1 map to ``lo``..``hi``."""

    def __init__(self, ph, lo, hi):
        self.ph, self.lo, self.hi = ph, lo, hi
        self.cancel = ph.cancel

    def tick(self, fraction):
        self.ph.tick(self.lo + (self.hi - self.lo) * fraction)


def _minimum(image):
    """The volume's minimum, computed once per array (the modality and the shading rule both
    ask for it)."""
    cache = _minimum.__dict__.setdefault("cache", {})
    if image.name not in cache:
        cache.clear()
        cache[image.name] = run_tasks([image.min()])[0]  # watched: see run_tasks
    return cache[image.name]


def _task_budget() -> int:
    """Bytes one task may hold: the smallest of the workers' ``memory_limit // (2 + threads)``
    — a third of the limit for a one-thread worker, a quarter each for two threads, which may
    run two such tasks at once; the rest is the worker's own (its imports take ~250 MB).  1 GiB
    without a cluster or a limit."""
    from ._blocks import _client

    client = _client()
    budgets = []
    if client is not None:
        budgets = [(w.get("memory_limit") or 0) // (2 + max(1, int(w.get("nthreads") or 1)))
                   for w in client.scheduler_info()["workers"].values()]
    budgets = [v for v in budgets if v]
    return min(budgets) if budgets else 1 << 30


def _shading_runs(params, image, report) -> bool:
    """``phases_features._skip_shading``: no bias field for CT in HU (minimum below -500)."""
    shading = params.bias_degree > 0
    if shading and float(_minimum(image)) < pf._HU_AIR:
        shading = False
        report.bias_note = ("skipped: the image holds values below -500 (CT in Hounsfield "
                            "units has no multiplicative shading)")
    return shading


def _percentiles(flat, params, filt, raw_range):
    """``preprocess.unit_range``'s (lo, hi) from its sample of the filtered volume."""
    plo, phi = params.clip_percentiles
    lo = float(np.percentile(flat, plo)) if plo > 0 else float(flat.min())
    hi = float(np.percentile(flat, phi)) if phi < 100 else float(flat.max())
    if not hi > lo:
        whole = from_zarr(filt.path)
        lo, hi = (float(v) for v in run_tasks([whole.min(), whole.max()]))
    if not hi > lo:
        raw_lo, raw_hi = (float(v) for v in raw_range)
        if raw_hi > raw_lo and (params.lowpass != "none" or params.highpass_amount > 0):
            raise SegmentationError(
                f"image of shape {filt.grid.shape} is constant after the low-pass "
                f"(lowpass={params.lowpass!r}: structures one voxel wide vanish); use "
                "SegmentParams(lowpass='none')")
        raise SegmentationError(f"image is constant (every value is {lo:g}); segmentation needs "
                                "at least two distinct values")
    return lo, hi


def _count_distinct(image) -> int:
    import dask

    def uniq(block):
        return np.unique(np.asarray(block))

    parts = run_tasks([dask.delayed(uniq, pure=False)(b) for b in image.to_delayed().ravel()])
    return len(np.unique(np.concatenate(parts)))
