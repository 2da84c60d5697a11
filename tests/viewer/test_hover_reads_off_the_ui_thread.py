"""In a brick-cache scene the line under the mouse never reads the file on the UI thread: when
the mouse crosses into a chunk the readout's cache does not hold, the line names the voxel and
says ``reading…``, the chunks are read on a thread, and the line gives that voxel's value when
they arrive — never another voxel's value, even when the mouse moved on before the read
landed.  (It read the chunks inside the frame: 9–22 ms median wall per crossing by the load, up
to 57, on a real 1620×1161×1063 CT, benchmarks/hover_bench.py.)  Counted in reads and threads, never timed."""

from __future__ import annotations

import threading

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the optional zarr extra is not installed")
pytest.importorskip("ome_zarr", reason="the optional zarr extra is not installed")

from tagcast.errors import TagcastError  # noqa: E402
from tagcast.viewer.fine_levels import fine_levels  # noqa: E402

from tests.viewer.test_fine_slices import ROD, SHAPE, _settle, ui, zarr_image  # noqa: E402,F401
from tests.viewer.test_hover_reads_level_0 import _over, hover_line  # noqa: E402
from tests.waiting import HANG_S  # noqa: E402

A = (ROD[0] + 1, ROD[1])      # beside the rod: 1000, no object (level-0 chunk (0, 0))
B = (47, 39)                  # in the ball: 0, label 3 (chunk (1, 1): another chunk)


def _truth(x, y, z) -> str:
    """What the line must say of level-0 voxel (x, y, z) (the fixture's pattern)."""
    c = (np.array(SHAPE) - 1) / 2
    label = 7 if (x, y) == ROD else 3 if ((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) < 400 else 0
    obj = f"label {label}" if label else "no object"
    return f"axial: voxel ({x + 1}, {y + 1}, {z + 1}): {((x + y) % 2) * 1000}, {obj}"


class _Recording:
    """The readout's chunk cache, recording the thread of every get that reads the file (not
    in the cache), able to hold them until ``gate`` is set, or to fail them."""

    def __init__(self, fine, hold: bool = False, fail: bool = False):
        self.fine, self.real = fine, fine._chunks.get
        self.threads: list[bool] = []       # per file read: on the UI (main) thread?
        self.gate = threading.Event()
        if not hold:
            self.gate.set()
        self.fail = fail
        fine._chunks.get = self.get

    def get(self, reader, index):
        if self.fine._chunks.has(reader, index):
            return self.real(reader, index)
        self.threads.append(threading.current_thread() is threading.main_thread())
        self.gate.wait(HANG_S)
        if self.fail:
            raise TagcastError("cannot read level 0 (a test's corrupt chunk); a chunk is corrupt")
        return self.real(reader, index)


def _frame_at(ui, fine, xy) -> str:
    ui.mouse(*_over(ui, fine, *xy))
    ui.frame()
    return ui.frame_ui.hover_shown


@pytest.fixture
def settled(ui):
    _settle(ui)
    fine = fine_levels(ui.state)
    return ui, fine, int(fine.cursor(ui.state)[2])


def test_crossing_into_an_uncached_chunk_reads_it_off_the_ui_thread(settled):
    ui, fine, z = settled
    rec = _Recording(fine)
    reads = fine._chunks.reads
    first = _frame_at(ui, fine, A)
    assert first == f"axial: voxel ({A[0] + 1}, {A[1] + 1}, {z + 1}): reading…"
    assert ui.frame_ui.slices_pending               # the window keeps drawing meanwhile
    assert fine.wait_reads(HANG_S)
    ui.frame()
    assert ui.frame_ui.hover_shown == _truth(*A, z)
    assert not ui.frame_ui.slices_pending
    assert fine._chunks.reads - reads == 2          # one image chunk, one label chunk
    assert rec.threads and not any(rec.threads)     # none of them on the UI thread


def test_moving_on_before_the_read_lands_shows_only_the_new_voxels_value(settled):
    ui, fine, z = settled
    rec = _Recording(fine, hold=True)               # A's read holds until released
    seen = [_frame_at(ui, fine, A)]
    seen.append(_frame_at(ui, fine, B))             # the mouse moved on: A's read still out
    seen.append(_frame_at(ui, fine, B))
    rec.gate.set()
    assert fine.wait_reads(HANG_S)
    for _ in range(2):
        ui.frame()
        seen.append(ui.frame_ui.hover_shown)
    assert seen[0].endswith("reading…") and seen[1].endswith("reading…")
    assert f"({B[0] + 1}, {B[1] + 1}, {z + 1}): reading…" in seen[1]
    assert seen[-1] == _truth(*B, z)
    for line in seen:                               # a value only ever for the voxel named
        if not line.endswith("reading…"):
            assert line == _truth(*B, z), line
    assert fine._chunks.reads <= 4                  # A's two chunks and B's, each once
    assert not any(rec.threads)


def test_recent_chunks_are_not_read_again(settled):
    ui, fine, z = settled
    hover_line(ui, *_over(ui, fine, *A))
    hover_line(ui, *_over(ui, fine, *B))
    reads = fine._chunks.reads
    rec = _Recording(fine)
    # back across the border, and along inside the chunk: shown in the first frame, no read
    for xy in (A, (A[0] + 1, A[1]), (A[0] + 3, A[1] + 2), B):
        assert _frame_at(ui, fine, xy) == _truth(*xy, z)
        assert not fine.reading
    assert fine._chunks.reads == reads and not any(rec.threads)


def test_a_chunk_that_cannot_be_read_is_said_for_its_voxel_and_not_read_again(settled):
    ui, fine, z = settled
    rec = _Recording(fine, fail=True)
    _frame_at(ui, fine, A)
    assert fine.wait_reads(HANG_S)
    for _ in range(3):
        ui.frame()
    text = ui.frame_ui.hover_shown
    assert text.startswith(f"axial: voxel ({A[0] + 1}, {A[1] + 1}, {z + 1}): cannot read level 0")
    assert len(rec.threads) == 1 and not fine.reading   # tried once, not in a loop
