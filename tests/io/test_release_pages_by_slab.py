"""Pages of a memory-mapped volume are released slab by slab, each release touching only the
slab's pages: a pass that released the whole map after every slab read the whole map's page
table each time (quadratic in the volume size: 0.54 s of a 1 GB render)."""

from __future__ import annotations

import mmap
import sys

import numpy as np
import pytest

from tagcast.model import volume as V

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux madvise")


def _mapped(tmp_path, shape=(64, 128, 256)):
    path = tmp_path / "v.npy"
    np.save(path, np.arange(np.prod(shape), dtype=np.int16).reshape(shape) % 1000)
    return np.load(path, mmap_mode="c")            # copy-on-write, as nibabel maps NIfTI


def _present_pages(arr) -> int:
    """Pages of ``arr``'s map resident in this process (/proc/self/pagemap bit 63)."""
    m = V.file_mapping(arr)
    addr = V._map_address(m)
    first, n = addr // mmap.PAGESIZE, -(-(addr % mmap.PAGESIZE + len(m)) // mmap.PAGESIZE)
    with open("/proc/self/pagemap", "rb") as fh:
        fh.seek(first * 8)
        entries = np.frombuffer(fh.read(n * 8), np.uint64)
    return int(((entries >> np.uint64(63)) & np.uint64(1)).sum())


def test_each_release_reads_only_its_slabs_page_entries(tmp_path, monkeypatch):
    arr = _mapped(tmp_path)[::-1]                     # a flipped view, as an LPS file is read
    spans = []
    real = V._has_private_pages
    monkeypatch.setattr(V, "_has_private_pages",
                        lambda m, start=0, length=None: spans.append(length) or real(m, start, length))
    for z0 in range(0, 64, 8):
        slab = arr[z0:z0 + 8]
        assert int(slab.sum()) >= 0                   # read it
        V.release_pages(arr, slab)
    slab_bytes = 8 * 128 * 256 * 2
    assert len(spans) == 8
    assert all(s <= slab_bytes + mmap.PAGESIZE for s in spans), spans
    V.release_pages(arr)                              # no part: the whole array's pages
    assert spans[-1] >= arr.nbytes


def test_a_slab_by_slab_pass_keeps_a_few_slabs_resident_and_a_last_release_none(tmp_path):
    arr = _mapped(tmp_path)
    slab_pages = 8 * 128 * 256 * 2 // mmap.PAGESIZE
    most = 0
    for z0 in range(0, 64, 8):
        slab = arr[z0:z0 + 8]
        assert int(slab.sum()) != 0
        V.release_pages(arr, slab)
        most = max(most, _present_pages(arr))
    assert most <= 3 * slab_pages                     # what the kernel maps around a fault
    V.release_pages(arr)                              # the slab passes end with one whole release
    assert _present_pages(arr) <= 1


def test_an_edit_survives_the_release_of_its_slab(tmp_path):
    arr = _mapped(tmp_path)
    arr[0, 0, 0] = -5                                 # a private copy-on-write page
    for z0 in range(0, 64, 8):
        V.release_pages(arr, arr[z0:z0 + 8])
    assert arr[0, 0, 0] == -5 and arr[0, 0, 1] == 1
