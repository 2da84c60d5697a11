"""Memory layout of (possibly memory-mapped, reoriented) voxel arrays, without copying them.

A volume reoriented to RAS+ (:func:`tagcast.io.geometry.to_canonical`) is a *view* of its file:
a file stored LPS has negative strides on x and y, one stored with its axes in another order has
them permuted, a NIfTI file is Fortran-ordered.  ``np.ascontiguousarray`` of such a view copies
the whole volume; these helpers give the passes over a volume what they need instead:

* :func:`memory_order` — the same voxels with the axes permuted slowest-in-memory first (a view;
  a kernel run on it walks memory forward and maps its axes back through ``perm``);
* :func:`dense_view` — that, with the negative-stride axes reversed too: C-contiguous for any
  array whose buffer is dense, so an order-free reduction (a histogram, a value range) ravels it
  for free;
* :func:`slow_axis` / :func:`slabs` — boxes of whole planes across the slowest axis, so a pass
  reads the file a contiguous slab at a time (and can release its pages after each).

Reversing an axis reverses an index, never the data: every index here stays in the array's own
(canonical) coordinates.
"""

from __future__ import annotations

import numpy as np

#: voxels per slab of a pass over a memory-mapped volume (its pages are released after each):
#: 16 M, so a slab's scratch stays tens of MB whatever the volume's size.  Read at call time
#: (``layout.SLAB_VOXELS``), so one setting (a test's) changes every pass.
SLAB_VOXELS = 1 << 24


def slow_axis(arr: np.ndarray) -> int:
    """The axis with the largest stride magnitude (its slabs are contiguous in memory)."""
    return int(np.argmax(np.abs(np.asarray(arr).strides))) if np.ndim(arr) else 0


def memory_order(arr: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    """``(view, perm)``: ``arr.transpose(perm)``, axes ordered by decreasing stride magnitude.

    For a C-ordered array ``perm`` is the identity, for a Fortran-ordered one it reverses the
    axes; either way the view's last axis is the fastest in memory.  Strides keep their signs.

    >>> v, perm = memory_order(np.zeros((2, 3, 4), order="F")[::-1])
    >>> perm, v.shape
    ((2, 1, 0), (4, 3, 2))
    """
    a = np.asarray(arr)
    # stable: equal strides (axes of length 1) keep their order
    perm = tuple(int(i) for i in sorted(range(a.ndim), key=lambda i: -abs(a.strides[i])))
    return a.transpose(perm), perm


def dense_view(arr: np.ndarray) -> np.ndarray:
    """The voxels of ``arr`` in their memory order: :func:`memory_order` with every
    negative-stride axis reversed.  C-contiguous (so ``ravel`` is a view) whenever the buffer
    under ``arr`` is dense — a whole file map, flipped or permuted, or any contiguous array.
    Only for computations that do not care where a voxel sits (histograms, value ranges).

    >>> a = np.arange(24).reshape(2, 3, 4)
    >>> dense_view(a[::-1, :, ::-1].T).flags.c_contiguous
    True
    """
    view, _ = memory_order(arr)
    flips = tuple(slice(None, None, -1) if s < 0 else slice(None) for s in view.strides)
    return view[flips]


def flat_in_memory_order(arr: np.ndarray) -> np.ndarray:
    """A 1-D view of ``arr``'s voxels in memory order (a copy only for a truly strided buffer,
    e.g. every other voxel)."""
    return dense_view(arr).reshape(-1)


def empty_in_layout(arr: np.ndarray, dtype) -> np.ndarray:
    """An uninitialised array of ``arr``'s shape and ``dtype`` laid out like ``arr`` (axes in the
    same memory order, the same axes reversed), so ``flat_in_memory_order`` of the two pair up
    element for element: a voxel-wise map (a label remap) fills it chunk by chunk, no copy.

    >>> a = np.asfortranarray(np.arange(24, dtype=np.uint8).reshape(2, 3, 4))[::-1, :, ::-1]
    >>> b = empty_in_layout(a, np.uint16); b[...] = a
    >>> dense_view(b).flags.c_contiguous, flat_in_memory_order(b).tolist() == flat_in_memory_order(a).tolist()
    (True, True)
    """
    a = np.asarray(arr)
    view, perm = memory_order(a)
    flips = tuple(slice(None, None, -1) if s < 0 else slice(None) for s in view.strides)
    dense = np.empty(view.shape, dtype)          # C order: the memory order of dense_view(a)
    return dense[flips].transpose(tuple(int(v) for v in np.argsort(perm)))


def slabs(shape, axis: int, slab_voxels: int):
    """Index boxes (tuples of slices) of whole planes across ``axis``, ``slab_voxels`` or more
    voxels each (at least one plane), covering ``shape``.

    >>> [b[0] for b in slabs((5, 2, 2), 0, 8)]
    [slice(0, 2, None), slice(2, 4, None), slice(4, 5, None)]
    """
    shape = tuple(int(n) for n in shape)
    plane = max(1, int(np.prod(shape, dtype=np.int64)) // max(1, shape[axis]))
    step = max(1, int(slab_voxels) // plane)
    for a0 in range(0, shape[axis], step):
        box = [slice(None)] * len(shape)
        box[axis] = slice(a0, min(a0 + step, shape[axis]))
        yield tuple(box)
