"""The chunk grid, the scratch stores between phases, and running block tasks with progress.

Every phase of the chunked engine is a set of tasks, one per block of the chunk grid, that read
their block (with a halo where the phase needs one) from a scratch zarr store, run the
in-memory phase's kernel on it and write their block to the next store or return small
statistics that the client reduces in block order (so sums do not depend on which worker
finished first: the result is deterministic for a given seed).  Stores are uncompressed: they
live only for one run, and decompression would cost more CPU than the disk reads.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass

import numpy as np

from ..errors import Cancelled


@dataclass(frozen=True)
class Grid:
    """A 3D array's chunk grid: ``shape`` and ``chunks`` (one chunk edge per axis)."""

    shape: tuple
    chunks: tuple

    @property
    def counts(self) -> tuple:
        """Blocks per axis."""
        return tuple(math.ceil(s / c) for s, c in zip(self.shape, self.chunks))

    @property
    def n_blocks(self) -> int:
        return int(np.prod(self.counts))

    def index(self, ijk) -> int:
        """Linear (C-order) number of block ``ijk``."""
        return int(np.ravel_multi_index(ijk, self.counts))

    def blocks(self):
        """``(ijk, region)`` of every block in C order; ``region`` is a tuple of slices."""
        for ijk in itertools.product(*(range(n) for n in self.counts)):
            yield ijk, self.region(ijk)

    def region(self, ijk) -> tuple:
        return tuple(slice(i * c, min((i + 1) * c, s))
                     for i, c, s in zip(ijk, self.chunks, self.shape))


class Store:
    """A scratch zarr array on a path every worker can open (picklable: it holds the path)."""

    def __init__(self, path, grid: Grid, dtype, *, create: bool = True):
        self.path, self.grid, self.dtype = str(path), grid, np.dtype(dtype)
        self._arr = None
        self._raw = False  # not looked at yet (see _raw_layout)
        if create:
            import zarr

            zarr.create_array(store=self.path, shape=grid.shape, chunks=grid.chunks,
                              dtype=self.dtype, fill_value=0, compressors=None, overwrite=True)

    def __getstate__(self):
        return {"path": self.path, "grid": self.grid, "dtype": self.dtype}

    def __setstate__(self, state):
        self.__dict__.update(state, _arr=None, _raw=False)

    @property
    def array(self):
        if self._arr is None:
            import zarr

            self._arr = zarr.open_array(store=self.path, mode="r+")
        return self._arr

    def read(self, region) -> np.ndarray:
        region = tuple(region)
        raw = self._raw_layout()
        if raw is not None:
            out = _read_raw(self.path, raw, self.grid, self.dtype, region)
            if out is not None:
                return out
        return np.asarray(self.array[region])

    def _raw_layout(self):
        """The chunk files' layout when they are raw C-order bytes (no codec but ``bytes``,
        little-endian, ``c/i/j/k`` keys: how this class creates its stores), else None."""
        if getattr(self, "_raw", False) is False:
            self._raw = _raw_layout(self.path, self.grid, self.dtype)
        return self._raw

    def write(self, region, data) -> None:
        region = tuple(region)
        raw = self._raw_layout()
        if raw is not None and _write_raw(self.path, raw, self.grid, self.dtype, region, data):
            return
        self.array[region] = data

    def read_padded(self, region, depth, *, edge: bool = False):
        """The block ``region`` grown by ``depth`` voxels per side (one number, or one per
        axis), clipped to the array; ``edge=True`` pads the clipped sides by repeating the
        border (a filter's "nearest" mode).  Returns ``(block, inner)``: ``block[inner]`` is
        ``region``."""
        depths = tuple(depth) if isinstance(depth, (tuple, list)) else (depth,) * len(region)
        lo = [max(s.start - d, 0) for s, d in zip(region, depths)]
        hi = [min(s.stop + d, n) for s, d, n in zip(region, depths, self.grid.shape)]
        block = self.read(tuple(slice(a, b) for a, b in zip(lo, hi)))
        inner = tuple(slice(s.start - a, s.stop - a) for s, a in zip(region, lo))
        if edge:
            pad = [(d - (s.start - a), d - (b - s.stop))
                   for s, a, b, d in zip(region, lo, hi, depths)]
            block = np.pad(block, pad, mode="edge")
            inner = tuple(slice(d, d + s.stop - s.start) for s, d in zip(region, depths))
        return block, inner


def _raw_layout(path, grid, dtype):
    """``"c/"`` when the zarr array at ``path`` keeps each chunk as raw little-endian C-order
    bytes of the full chunk shape at ``c/i/j/k`` (zarr 3, codecs ``[bytes]``), and its shape,
    chunks and dtype are ``grid``'s and ``dtype``; else None (read through zarr)."""
    import json
    import os
    import sys

    try:
        with open(os.path.join(path, "zarr.json")) as f:
            meta = json.load(f)
    except (OSError, ValueError):
        return None
    codecs = meta.get("codecs") or []
    key = meta.get("chunk_key_encoding") or {}
    ok = (meta.get("zarr_format") == 3 and tuple(meta.get("shape", ())) == tuple(grid.shape)
          and tuple(meta.get("chunk_grid", {}).get("configuration", {}).get("chunk_shape", ()))
          == tuple(grid.chunks)
          and len(codecs) == 1 and codecs[0].get("name") == "bytes"
          and codecs[0].get("configuration", {}).get("endian", "little") == "little"
          and key.get("name") == "default"
          and key.get("configuration", {}).get("separator", "/") == "/"
          and not meta.get("storage_transformers")
          and meta.get("fill_value") in (0, 0.0, False)
          and (np.dtype(dtype).byteorder in "<|"
               or (np.dtype(dtype).byteorder == "=" and sys.byteorder == "little")))
    try:
        ok = ok and np.dtype(str(meta.get("data_type"))) == np.dtype(dtype)
    except TypeError:
        ok = False
    return "c/" if ok else None


def _read_raw(path, prefix, grid, dtype, region):
    """``region`` assembled from the chunk files, each memory-mapped and only the part inside
    ``region`` copied: a block read with a halo touches the neighbours' few planes instead of
    decoding 8 whole chunks (zarr reads whole chunks: 6.7× the voxels for a 136³ box of 128³
    chunks).  None if a chunk file is not the size expected (then zarr reads it)."""
    import itertools
    import os

    dtype = np.dtype(dtype)
    out = np.zeros(tuple(s.stop - s.start for s in region), dtype)  # fill value 0: absent
    ranges = [range(s.start // c, (s.stop - 1) // c + 1) for s, c in zip(region, grid.chunks)]
    nbytes = int(np.prod(grid.chunks)) * dtype.itemsize
    for ijk in itertools.product(*ranges):
        f = os.path.join(path, prefix + "/".join(str(i) for i in ijk))
        try:
            size = os.path.getsize(f)
        except OSError:
            continue  # never written: the fill value
        if size != nbytes:
            return None
        src, dst = [], []
        for i, s, c in zip(ijk, region, grid.chunks):
            a, b = max(s.start, i * c), min(s.stop, (i + 1) * c)
            src.append(slice(a - i * c, b - i * c))
            dst.append(slice(a - s.start, b - s.start))
        chunk = np.memmap(f, dtype=dtype, mode="r", shape=tuple(grid.chunks))
        out[tuple(dst)] = chunk[tuple(src)]
        del chunk
    return out


def _write_raw(path, prefix, grid, dtype, region, data) -> bool:
    """Write ``data`` over ``region`` as the raw chunk files zarr would write (full chunk
    shape, the part beyond the array's edge 0), each to a temporary name then renamed; only
    when ``region`` covers whole chunks (clipped at the array's edge): False otherwise (zarr
    then writes it, reading the chunks it covers in part)."""
    import itertools
    import os

    for s, c, n in zip(region, grid.chunks, grid.shape):
        if s.start % c or (s.stop % c and s.stop != n) or s.stop <= s.start:
            return False
    dtype = np.dtype(dtype)
    data = np.broadcast_to(np.asarray(data, dtype), tuple(s.stop - s.start for s in region))
    ranges = [range(s.start // c, (s.stop - 1) // c + 1) for s, c in zip(region, grid.chunks)]
    for ijk in itertools.product(*ranges):
        part = tuple(slice(i * c - s.start, min((i + 1) * c, n) - s.start)
                     for i, c, s, n in zip(ijk, grid.chunks, region, grid.shape))
        block = data[part]
        if block.shape != tuple(grid.chunks):
            full = np.zeros(grid.chunks, dtype)
            full[tuple(slice(0, m) for m in block.shape)] = block
            block = full
        f = os.path.join(path, prefix + "/".join(str(i) for i in ijk))
        os.makedirs(os.path.dirname(f), exist_ok=True)
        tmp = f"{f}.tmp-{os.getpid()}-{threading.get_ident()}"
        with open(tmp, "wb") as fh:
            fh.write(np.ascontiguousarray(block).tobytes())
        os.replace(tmp, f)
    return True


def _client():
    """The dask.distributed client of this run, or None (then tasks run in this process)."""
    try:
        from distributed import get_client
    except ImportError:
        return None
    try:
        return get_client()
    except ValueError:
        return None


def run_tasks(tasks, tick=None, cancel=None):
    """Compute ``dask.delayed`` tasks (on the cluster when a client is active); returns their
    results in the order given.  ``tick(fraction)`` after each finished task; ``cancel()`` is
    polled between them (True cancels the rest and raises :class:`Cancelled`)."""
    import dask

    tasks = list(tasks)
    if not tasks:
        return []
    client = _client()
    if client is None:
        out = []
        for i, t in enumerate(tasks):
            out.append(dask.compute(t, scheduler="sync")[0])
            if tick is not None:
                tick((i + 1) / len(tasks))
            if cancel is not None and cancel():
                raise Cancelled("segmentation cancelled")
        return out
    import time

    from distributed import as_completed

    futures = client.compute(tasks)
    where = {f.key: i for i, f in enumerate(futures)}
    results = [None] * len(tasks)
    done = 0
    # as_completed polled without blocking (distributed.wait(..., FIRST_COMPLETED) in a loop
    # leaves a waiter per pending future behind at every call: 400 MB more client RSS on the
    # 580³ run), and the cluster looked at whenever no task finished for a while
    finished = as_completed(futures)
    watch = _WorkerWatch(client)
    quiet_since = time.monotonic()
    try:
        while done < len(tasks):
            batch = finished.next_batch(block=False)
            if not batch:
                time.sleep(_SLEEP_S)
                if time.monotonic() - quiet_since > _POLL_S:
                    watch.check()  # raises ClusterLost when the cluster stays without workers
                    quiet_since = time.monotonic()
                continue
            quiet_since = time.monotonic()
            for fut in batch:
                results[where[fut.key]] = fut.result()  # a task's error (KilledWorker) raises
                done += 1
                if tick is not None:
                    tick(done / len(tasks))
                if cancel is not None and cancel():
                    raise Cancelled("segmentation cancelled")
    except BaseException:
        client.cancel(futures)
        raise
    return results


_SLEEP_S = 0.005  # the client's poll of finished tasks (each phase waits up to this after its
# last task: ~30 waits a run; a poll costs ~50 µs of client CPU)
_POLL_S = 1.0  # how often the client looks at the cluster while no task finishes


class ClusterLost(RuntimeError):
    """The cluster had no worker for longer than ``tagcast.no-workers-timeout`` (dask config,
    seconds; default 120) while tasks were waiting: every worker died and none came back."""


class _WorkerWatch:
    """Raises :class:`ClusterLost` once the scheduler has reported no worker for longer than
    the ``tagcast.no-workers-timeout`` config (env ``DASK_TAGCAST__NO_WORKERS_TIMEOUT``).
    Without it a run whose workers all died would wait for ever: the scheduler keeps such
    tasks queued for workers that may still join (an adaptive or queued cluster)."""

    def __init__(self, client):
        import dask

        self.client = client
        self.limit = float(dask.config.get("tagcast.no-workers-timeout", 120))
        self.since = None

    def check(self):
        import time

        if self.client.status not in ("running", "connecting", "newly-created"):
            raise ClusterLost(f"the client lost its scheduler (status {self.client.status!r})")
        try:
            info = self.client.scheduler_info(n_workers=1)
        except TypeError:  # distributed before 2025 sends every worker anyway
            info = self.client.scheduler_info()
        n = info.get("n_workers", len(info.get("workers", {})))
        if n:
            self.since = None
            return
        now = time.monotonic()
        if self.since is None:
            self.since = now
        elif now - self.since > self.limit:
            raise ClusterLost(f"no dask worker for {self.limit:g} s while tasks were waiting "
                              "(every worker died or left)")


def ordered_sum(parts):
    """Sum a list of equally shaped arrays (or tuples of them) in list order."""
    first = parts[0]
    if isinstance(first, tuple):
        return tuple(ordered_sum([p[i] for p in parts]) for i in range(len(first)))
    total = np.array(first, copy=True)
    for p in parts[1:]:
        total = total + p
    return total


def from_zarr(path):
    """A dask array over the zarr array stored at ``path``, opened by zarr itself: dask's own
    ``from_zarr(str)`` before 2024 builds the array with arguments zarr 3 no longer takes
    (``zarr.Array(store, read_only=True)``), so the declared lower bounds failed on it."""
    import dask.array as da
    import zarr

    return da.from_zarr(zarr.open_array(str(path), mode="r"))
