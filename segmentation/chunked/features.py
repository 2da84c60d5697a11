"""Phase 1.1 chunked: the filters with halos, the samples drawn across chunks, the features.

The in-memory pipeline filters the whole image, scales it to [-1, 1] between two percentiles of
a random sample, and (1.2b) divides it by a fitted shading field.  Here the input is first
copied into a raw scratch store (read once), then each filter runs per block on the stores with
a halo as deep as the filter's reach and the border repeated (the filters' own ``nearest``
edge mode), so every block is exactly what the whole-image filter gives there.  The samples
use the in-memory pipeline's own random indices over the flattened volume (same seed, same
draws) and gather
those voxels from the blocks that hold them, so the percentiles and the SOM's training sample
are the in-memory ones.  The scaling and the field are applied per block when a phase reads
its features (:class:`FeatureMap`), never stored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bias import eval_bias_field
from ..errors import SegmentationError
from ..preprocess import highpass, lowpass
from ._blocks import Store, run_tasks

PERCENTILE_SAMPLE = 200_000  # ``preprocess.unit_range``'s default sample


def _gauss_reach(sigma: float) -> int:
    """Voxels a ``scipy.ndimage.gaussian_filter`` (truncate 4) reaches from the centre."""
    return int(4.0 * float(sigma) + 0.5)


def filter_depths(params) -> list:
    """``[(name, depth)]`` of the filters ``params`` asks for, in the pipeline's order."""
    out = []
    if params.lowpass == "gaussian":
        out.append(("lowpass", _gauss_reach(params.lowpass_sigma)))
    elif params.lowpass == "median":
        out.append(("lowpass", params.median_size // 2))
    if params.highpass_amount > 0:
        out.append(("highpass", _gauss_reach(params.highpass_sigma)))
    return out


def _lowpass_block(block, params):
    return lowpass(block, method=params.lowpass, sigma=params.lowpass_sigma,
                   size=params.median_size)


def _highpass_block(block, params):
    return highpass(block, amount=params.highpass_amount, sigma=params.highpass_sigma)


def _raw_block(store, region, block):
    block = np.asarray(block, store.dtype)
    store.write(region, block)
    return block.min(), block.max()


def stage_input(image, raw: Store, tick=None, cancel=None) -> tuple:
    """Copy the input's blocks into the scratch store ``raw`` (its dtype) and return the
    volume's ``(min, max)``: the input is read once — an OME-Zarr block is decoded and
    transposed to (x, y, z) on every read, and the filters' halos, the modality's minimum and
    the SOM's raw sample would each read it again (a halo read through dask decodes the whole
    neighbour chunk for a one-voxel sliver)."""
    import dask

    blocks = image.to_delayed()
    parts = run_tasks([dask.delayed(_raw_block, pure=False)(raw, region, blocks[ijk])
                       for ijk, region in raw.grid.blocks()], tick, cancel)
    return min(p[0] for p in parts), max(p[1] for p in parts)


def _filter_block(src: Store, out: Store, region, name, depth, params):
    """One block of one filter: read with its halo (the border repeated), filtered, the
    block's part written."""
    block, inner = src.read_padded(region, depth, edge=True)
    fn = _lowpass_block if name == "lowpass" else _highpass_block
    out.write(region, np.asarray(fn(block, params), np.float32)[inner])


def filter_stores(raw: Store, params, folder, tick=None, cancel=None) -> Store:
    """The in-memory 1.1 filters on the staged input, one pass of block tasks per filter, each
    block read with a halo as deep as the filter's reach and the image's border repeated (the
    filters' ``nearest`` mode): every block is what the whole-image filter gives there.
    Returns the store of the last filter's output (float32), or ``raw`` without filters."""
    import dask

    from pathlib import Path

    steps = filter_depths(params)
    src = raw
    for i, (name, depth) in enumerate(steps):
        check_depth(raw.grid, depth, f"{name} filter")
        out = Store(Path(folder) / f"filtered{i}.zarr", raw.grid, np.float32)
        share = (lambda f, i=i: tick((i + f) / len(steps))) if tick is not None else None
        run_tasks([dask.delayed(_filter_block, pure=False)(src, out, region, name, depth, params)
                   for _, region in raw.grid.blocks()], share, cancel)
        if src is not raw:
            import shutil

            shutil.rmtree(src.path, ignore_errors=True)
        src = out
    return src


def _take(store, region, local_flat, raw_block=None):
    """Values of ``store`` (and of ``raw_block``: a block, or a Store read at ``region``) at
    flat indices inside one block."""
    block = store.read(region)
    vals = block.reshape(-1)[local_flat]
    if isinstance(raw_block, Store):
        raw_block = raw_block.read(region)
    raw = None if raw_block is None else np.asarray(raw_block).reshape(-1)[local_flat]
    return vals, raw


def gather(store: Store, flat_sets, raw=None, tick=None, cancel=None):
    """The voxels at global flat (C-order) indices from ``store``, one array per index set in
    ``flat_sets``, in the order given; with ``raw`` (a dask array or a Store on the same
    grid) also ``raw``'s values at the last set.  One task per block that holds any index."""
    import dask

    grid = store.grid
    chunks = np.array(grid.chunks)
    sizes = [len(s) for s in flat_sets]
    allidx = np.concatenate([np.asarray(s, np.int64) for s in flat_sets])
    which = np.repeat(np.arange(len(flat_sets)), sizes)
    coords = np.stack(np.unravel_index(allidx, grid.shape), axis=1)
    block_of = coords // chunks
    block_lin = np.ravel_multi_index(block_of.T, grid.counts)
    order = np.argsort(block_lin, kind="stable")
    raw_blocks = None if raw is None or isinstance(raw, Store) else raw.to_delayed()
    tasks, spans = [], []
    for b in np.unique(block_lin):
        sel = order[np.searchsorted(block_lin[order], b):np.searchsorted(block_lin[order], b,
                                                                          side="right")]
        ijk = tuple(int(v) for v in np.unravel_index(int(b), grid.counts))
        region = grid.region(ijk)
        local = coords[sel] - chunks * np.array(ijk)
        local_shape = [s.stop - s.start for s in region]
        local_flat = np.ravel_multi_index(local.T, local_shape)
        rb = raw if isinstance(raw, Store) else None if raw_blocks is None else raw_blocks[ijk]
        tasks.append(dask.delayed(_take, pure=False)(store, region, local_flat, rb))
        spans.append(sel)
    results = run_tasks(tasks, tick, cancel)
    vals = np.empty(len(allidx), store.dtype)
    raw_vals = None
    for sel, (v, r) in zip(spans, results):
        vals[sel] = v
        if r is not None:
            if raw_vals is None:
                raw_vals = np.empty(len(allidx), r.dtype)
            raw_vals[sel] = r
    out = [vals[which == i] for i in range(len(flat_sets))]
    if raw is not None:
        out.append(raw_vals[which == len(flat_sets) - 1])
    return out


@dataclass
class FeatureMap:
    """Filtered values → the pipeline's features, per block: scale to [-1, 1] between ``lo``
    and ``hi`` (float32 steps of ``preprocess.unit_range``), divide by the shading field when
    one was accepted (``correct_bias``'s steps on the block's part of the grid), clip."""

    lo: float
    hi: float
    shape: tuple  # the whole grid (the field's coordinates)
    shading: bool = False  # the bias-field correction was asked for (values unclipped)
    coef: np.ndarray | None = None  # the accepted field's coefficients, or None
    degree: int = 0
    bounds: tuple = (0.2, 5.0)
    log_field: bool = False

    def scaled(self, values) -> np.ndarray:
        """``unit_range``'s scaling of filtered values (clipped unless the shading runs)."""
        out = np.asarray(values).astype(np.float32)
        out -= np.float32(self.lo)
        out *= np.float32(2.0 / (self.hi - self.lo))
        out -= np.float32(1.0)
        if not self.shading:
            np.clip(out, -1.0, 1.0, out=out)
        return out

    def field(self, region) -> np.ndarray:
        """The clamped shading field on ``region`` of the grid (float32)."""
        f = eval_bias_field(self.coef, self.shape, degree=self.degree, box=region)
        if self.log_field:
            f = np.exp(f)
        return np.clip(f, np.float32(self.bounds[0]), np.float32(self.bounds[1]))

    def __call__(self, values, region) -> np.ndarray:
        """Features (n, 1) float32 of a block of filtered values at ``region``."""
        out = self.scaled(values)
        if self.shading:
            if self.coef is not None:
                ref = np.float32(-1.0)
                out -= ref
                out /= self.field(region)
                out += ref
            np.clip(out, -1.0, 1.0, out=out)
        return out.reshape(-1, 1)


class StoredFeatures:
    """The features once they are in a store: a phase's block is read as is."""

    shading = False

    def __call__(self, values, region) -> np.ndarray:
        return np.ascontiguousarray(values, np.float32).reshape(-1, 1)


def _features_block(filt, out, region, fmap):
    out.write(region, fmap(filt.read(region), region).reshape(
        tuple(s.stop - s.start for s in region)))
    if fmap.coef is None:
        return None
    f = fmap.field(region)
    return float(f.min()), float(f.max())


def stage_features(filt: Store, out: Store, fmap: FeatureMap, tick=None, cancel=None):
    """Write every block's features into ``out`` (so the k-means rounds and the Fisher sweeps
    read them instead of remaking them); returns the field's (min, max) over the grid (the
    report's ``bias_field_range``) or None without a field."""
    import dask

    parts = run_tasks([dask.delayed(_features_block, pure=False)(filt, out, r, fmap)
                       for _, r in filt.grid.blocks()], tick, cancel)
    if fmap.coef is None:
        return None
    return min(p[0] for p in parts), max(p[1] for p in parts)


def check_depth(grid, depth: int, what: str) -> None:
    """A halo deeper than a chunk would make dask pull whole neighbour chains (dask#3671)."""
    if depth > min(grid.chunks):
        raise SegmentationError(f"the {what} needs a halo of {depth} voxels, more than the chunk size "
                         f"{min(grid.chunks)}; use larger chunks")


__all__ = ["FeatureMap", "StoredFeatures", "gather", "filter_depths",
           "stage_features", "stage_input", "filter_stores",
           "check_depth", "PERCENTILE_SAMPLE"]
