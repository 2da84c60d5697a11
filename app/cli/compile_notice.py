"""The line ``tagcast segment`` (and ``grow``, ``render``, ``view``) prints before numba compiles
its kernels.

A first run after installing (or upgrading) tagcast compiles the numba kernels before they run
— ``segment`` of a 48³ volume on a loaded 2-core machine: 33-37 s instead of 2.3 s in memory,
108 s instead of 10 s with ``--engine dask`` (each worker process compiles its own) — and
nothing on the terminal said why.  Later runs load them from numba's cache
(:mod:`tagcast._numba_cache`).  The check reads the cache's index files only; it looks at the
kernels every run of the command calls, so a run after a first one says nothing.
"""

from __future__ import annotations

import os
import sys

#: kernels every segmentation calls (SOM, k-means, Fisher sweep, object table)
SEGMENT_KERNELS = (("tagcast.segmentation._kernels", "som_train"),
                   ("tagcast.segmentation._kernels", "_assign_chunk"),
                   ("tagcast.segmentation._kernels", "fisher_sweep"),
                   ("tagcast.segmentation._kernels", "object_stats"))
#: ... and the chunked engine's connected components
DASK_KERNELS = SEGMENT_KERNELS + (("tagcast.segmentation.chunked._ccl", "_label"),)
#: grow from seeds' heap flood (``tagcast grow``: 21 s instead of 3.2 s for a 24×24×16 volume,
#: cold), which every flooding method calls, and the two fronts: ``"adaptive"``'s mixed front
#: and the plain one of geodesic, blobs and growcut
_HEAP = (("tagcast.segmentation.grow_kernels", "push_seeds"),
         ("tagcast.segmentation.grow_kernels", "heap_pop"))
_MIXED = _HEAP + (("tagcast.segmentation.grow_kernels", "grow_front_mixed"),)
_PLAIN = _HEAP + (("tagcast.segmentation.grow_kernels", "grow_front"),)
#: the default's band walk, which an ``adaptive-walk`` grower (and the bodies built on it)
#: compiles on its first grow whatever the seeds (``grow_walk_kernels.warm``: else they would
#: compile later, unannounced, on the first grow with three objects seeded; a fresh cache,
#: 24×24×16: docs/grow.md "The walk, cancel and local re-grow")
WALK_KERNELS = (("tagcast.segmentation.grow_walk_kernels", "walk_system"),
                ("tagcast.segmentation.grow_walk_kernels", "pcg_steps"),
                ("tagcast.segmentation.grow_walk_kernels", "vote"))
#: per grow method, the kernels (of the lists above) its first grow compiles whatever the
#: seeds — measured on a fresh cache, one process per method (docs/grow.md, "The default's
#: first grow against FastGrowCut", session 12): a user of one method is not told of another
#: method's kernels.  The Sobel watershed is scikit-image's (compiled ahead): none.
_METHOD_KERNELS = {
    "adaptive": _MIXED, "geodesic": _PLAIN, "blobs": _PLAIN, "growcut": _PLAIN,
    "sobel-watershed": (), "auto": _MIXED, "vote": _MIXED + _PLAIN[2:],
    "adaptive-lone": _MIXED, "adaptive-selftrain": _MIXED,
    "adaptive-walk": _MIXED + WALK_KERNELS, "adaptive-bgedge": _MIXED + WALK_KERNELS,
    "adaptive-agree": _MIXED + WALK_KERNELS, "adaptive-basin": _MIXED + WALK_KERNELS,
    "adaptive-fill": _MIXED + WALK_KERNELS + _PLAIN[2:]}


def grow_kernels(method: str | None = None) -> tuple:
    """The numba kernels a first grow of ``method`` (None: the default) compiles, for the
    "compiling kernels" note of ``tagcast grow`` and the Edit tab's Grow.  A method this table
    does not know gets the heap flood's two, which every flooding method compiles: a kernel
    listed that a method never compiles would stay uncached and bring the note back on every
    run, so an unknown method's note may under-count, never come back falsely."""
    from tagcast.segmentation.grow_methods import DEFAULT_METHOD

    return _METHOD_KERNELS.get(method or DEFAULT_METHOD, _HEAP)


def every_grow_kernel() -> tuple:
    """All the kernels of :func:`grow_kernels`' table, once each (what the tests look at)."""
    return tuple(dict.fromkeys(k for ks in _METHOD_KERNELS.values() for k in ks))


#: the default method's (``adaptive-walk``): its flood and its walk
GROW_KERNELS = _METHOD_KERNELS["adaptive-walk"]


def render_kernels(labels: bool) -> tuple:
    """The renderer's kernels a picture always needs (the intensity texels; with labels the
    brick distances and skip cells): ``tagcast render`` of a small CT + labels took 26 s instead
    of 4.3 s with a cold cache."""
    base = (("tagcast.renderer.textures", "_normalise_u16_rows"),)
    return base + ((("tagcast.renderer.bricks", "_chessboard_distance"),
                    ("tagcast.renderer.skip_cells", "_singles")) if labels else ())


def say_if_compiling(kernels, *, workers: bool = False, err=None, command: str = "segment",
                     what: str = "the segmentation's", terminal_only: bool = False) -> bool:
    """Write one line to stderr when some of ``kernels`` are not in numba's cache (``workers``:
    the LocalCluster's worker processes compile them; ``command``/``what``: the line's prefix
    and whose kernels); returns whether it did.  ``terminal_only``: only when stderr is a
    terminal — for commands whose stderr is otherwise empty on success (grow's percentage is
    terminal-only too; scripts and tests read an empty stderr as "all went well"), whereas
    ``segment`` writes its phases to stderr always."""
    stream = err or sys.stderr
    if terminal_only and not getattr(stream, "isatty", lambda: False)():
        return False
    from tagcast import _numba_cache

    missing = _numba_cache.uncached(kernels)
    if not missing:
        return False
    where = os.environ.get("NUMBA_CACHE_DIR") or "numba's cache"
    home = os.path.expanduser("~")
    if where.startswith(home + os.sep):
        where = "~" + where[len(home):]
    who = "the workers compile" if workers else "compiling"
    later = ("they are compiled again on each run (no writable cache folder)"
             if _numba_cache.decision == "uncached" else f"later runs load them from {where}")
    stream.write(f"{command}: {who} {what} numba kernels first "
                 f"({len(missing)} of {len(kernels)} not cached for this tagcast): "
                 f"this run takes up to a few minutes longer; {later}\n")
    return True


def say_if_workers_compile(missing: dict, kernels, *, n_workers: int, err=None,
                           command: str = "segment", what: str = "the segmentation's") -> bool:
    """The line for a remote cluster's workers (``missing``: ``{worker: [kernel names]}`` from
    ``dask_engine.workers_missing_kernels``, each worker looking in its own cache); returns
    whether it wrote one."""
    if not missing:
        return False
    stream = err or sys.stderr
    most = max(len(v) for v in missing.values())
    stream.write(f"{command}: the workers compile {what} numba kernels first ({most} of "
                 f"{len(kernels)} not cached on {len(missing)} of {n_workers} worker"
                 f"{'s' * (n_workers != 1)}): this run takes up to a few minutes longer; later "
                 "runs load them from the workers' caches\n")
    return True
