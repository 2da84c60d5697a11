"""The segmentation pipeline chunked on dask, for volumes larger than memory (optional: needs
``tagcast[dask]``; nothing outside this package imports dask or distributed).

:func:`segment_chunked` runs the phases of :func:`segmentation.segment` as passes of block tasks
on the active ``dask.distributed`` client (or in this process), calling the in-memory kernels
on each block.  docs/scale.md says how each phase is chunked and what differs from memory.
"""

from ._blocks import from_zarr
from .engine import DIFFERENCES, ChunkedResult, check_params, segment_chunked

__all__ = ["segment_chunked", "ChunkedResult", "check_params", "DIFFERENCES", "from_zarr"]
