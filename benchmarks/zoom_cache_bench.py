"""The zoom-following brick cache on a big multiscale OME-Zarr (issue 19 item 2).

Opens the file's quick coarse level in a headless renderer, attaches
:class:`tagcast.renderer.zoom_cache.ZoomCache` within ``--budget`` MB, draws the framed view
until nothing is pending, then zooms ``--zoom``× into the labels' centre and draws until nothing
is pending (and says at which level the brick under the view centre ended).  Reports per phase the
frames, CPU and wall seconds, bricks loaded, file chunks decompressed; the peak RSS; the GPU bytes
(the renderer's textures + atlases + page table, from the textures) against the budget.  The
reference measured in the same run: a plain read of the level-0 box the zoomed view ends up
holding (LevelReader, the file's chunks), so the zoom's cost is a ratio to that read.

    python3 -m benchmarks.zoom_cache_bench --zarr /tmp/bv4/real_1620x1161x1063_LPS_F_labels4.ome.zarr

The machine is shared and loaded: read the CPU seconds and the ratios, not the wall times.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _Clock:
    def __init__(self):
        self.cpu, self.wall = time.process_time(), time.perf_counter()

    def lap(self) -> tuple[float, float]:
        return time.process_time() - self.cpu, time.perf_counter() - self.wall


def _quick_level(path, quick_voxels: int) -> int:
    from tagcast.io.zarr_io import level_shapes_and_affines

    levels = level_shapes_and_affines(path)
    for L, (shape, _) in enumerate(levels):
        if int(np.prod(shape)) <= quick_voxels:
            return L
    return len(levels) - 1


def _phase(zc, off, cam, lut, settings, size, max_frames, until=None) -> dict:
    clock = _Clock()
    loaded0, reads0 = zc.loaded, zc.chunks.reads
    peak_gpu = 0
    frames = 0
    for frames in range(1, max_frames + 1):
        zc.frame(cam, size, settings)
        off.frame(cam, lut, settings)
        peak_gpu = max(peak_gpu, zc.gpu_bytes())
        if zc.pending == 0 and (until is None or until()):
            break
    cpu, wall = clock.lap()
    return {"frames": frames, "cpu_s": round(cpu, 2), "wall_s": round(wall, 2),
            "bricks_loaded": zc.loaded - loaded0, "chunks_read": zc.chunks.reads - reads0,
            "pending": zc.pending, "resident_levels": dict(sorted(zc.resident_levels().items())),
            "peak_gpu_mb": round(peak_gpu / 2**20, 1), "status": zc.status_text()}


def _read_before(zc, key):
    """The brick preparation of the first version (243c0dd..c04cc20), for the ratio in the same
    run (on today's chunk reads): a per-voxel searchsorted over the coarse values, the normals
    of the whole block with its margin and the intensity conversion, numba on all threads."""
    from tagcast.renderer.brick_cache import APRON, brick_block
    from tagcast.renderer.normals import membership_normals
    from tagcast.renderer.virtual_bricks import _texels
    from tagcast.renderer.zoom_cache import NORMAL_MARGIN, _Blocks

    data = brick_block(_Blocks(zc.readers[key[0]], zc.chunks), zc.grid, key)
    m = APRON + NORMAL_MARGIN
    raw = brick_block(_Blocks(zc.label_readers[key[0]], zc.chunks), zc.grid, key, apron=m)
    idx = np.minimum(np.searchsorted(zc.values, raw), len(zc.values) - 1)
    bad = zc.values[idx] != raw
    idx[bad] = 0
    ids = idx.astype(zc.virtual.ids_dtype)
    n = NORMAL_MARGIN
    enc = membership_normals(ids)[n:-n, n:-n, n:-n]
    return (key, zc.virtual._to_intensity(_texels(data)), _texels(ids[n:-n, n:-n, n:-n]), _texels(enc))


def _plain_bricks(zc, key):
    """Only the file reads of a brick (intensity with its apron, labels with apron + margin)."""
    from tagcast.renderer.brick_cache import APRON, brick_block
    from tagcast.renderer.zoom_cache import NORMAL_MARGIN, _Blocks

    data = brick_block(_Blocks(zc.readers[key[0]], zc.chunks), zc.grid, key)
    raw = brick_block(_Blocks(zc.label_readers[key[0]], zc.chunks), zc.grid, key, apron=APRON + NORMAL_MARGIN)
    return key, data, raw, None


def per_brick_costs(zc, keys) -> dict:
    """CPU seconds to prepare ``keys`` (level-0 bricks) three ways, each from a cold chunk cache,
    in the same run: the plain reads of their voxels (the reference), the cache's preparation now
    (reads + compaction + normals, :meth:`ZoomCache._read`) and the first version's."""
    from tagcast.renderer.zoom_cache import ChunkCache

    if not keys or zc.label_readers is None:
        return {}
    zc._read(keys[0])            # numba kernels compiled before the clocks start
    _read_before(zc, keys[0])
    out = {"bricks": len(keys)}
    for name, fn in (("plain_read", _plain_bricks), ("now", ZoomCache_read), ("before", _read_before),
                     ("plain_read_again", _plain_bricks)):
        zc.chunks = ChunkCache()
        clock = _Clock()
        for key in keys:
            fn(zc, key)
        out[name + "_cpu_s"] = round(clock.lap()[0], 3)
    ref = (out["plain_read_cpu_s"] + out["plain_read_again_cpu_s"]) / 2
    out["now_vs_plain_read"] = round(out["now_cpu_s"] / max(ref, 1e-3), 2)
    out["before_vs_plain_read"] = round(out["before_cpu_s"] / max(ref, 1e-3), 2)
    return out


def fill_cache(zc, off, cam, lut, settings, size, centre0, level: int = 1) -> dict:
    """Load ``level`` bricks nearest ``centre0`` until every atlas slot holds a brick (no frames
    meanwhile), then draw one frame: the memory of a whole cache, which a long session reaches."""
    g = np.array(zc.grid.grid(level))
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in g], indexing="ij"), -1).reshape(-1, 3)
    order = np.argsort((((idx + 0.5) * (zc.grid.brick << level) - centre0) ** 2).sum(1), kind="stable")
    clock, n = _Clock(), 0
    cache = zc.virtual.cache
    for b in idx[order]:
        if len(cache) >= cache.n_slots:
            break
        key = (level, int(b[0]), int(b[1]), int(b[2]))
        if key not in cache:
            zc._load(key)
            n += 1
    zc.virtual.sync()
    zc.frame(cam, size, settings)
    off.frame(cam, lut, settings)
    cpu, wall = clock.lap()
    return {"bricks_loaded": n, "resident": len(cache), "slots": cache.n_slots, "cpu_s": round(cpu, 2),
            "atlas_mb": round(zc.virtual.gpu_bytes() / 2**20, 1), "gpu_mb": round(zc.gpu_bytes() / 2**20, 1),
            "within_budget": bool(zc.gpu_bytes() + zc.ram_reserve <= zc.budget_bytes),
            "rss_mb_now": round(_rss_now_mb(), 1), "peak_rss_mb_so_far": round(_rss_mb(), 1)}


def _rss_now_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def ZoomCache_read(zc, key):   # noqa: N802 - the method under its class's name in the table
    return zc._read(key)


def run(path: Path, *, budget_mb: float, size, zoom: float, max_frames: int, loads: int,
        brick: int, mode: str, shading: bool, quick_voxels: int, per_brick_keys: int = 300,
        fill: bool = False) -> dict:
    import moderngl

    from tagcast.io import load_labels, load_volume
    from tagcast.io.zarr_io import LevelReader, labels_path
    from tagcast.model.camera import OrbitCamera
    from tagcast.model.lut import LookupTable
    from tagcast.model.render_settings import RenderSettings
    from tagcast.renderer.renderer import OffscreenRenderer
    from tagcast.renderer.zoom_cache import ZoomCache

    start = _Clock()
    ctx = moderngl.create_standalone_context(backend="egl")
    lpath = labels_path(path)
    level = _quick_level(path, quick_voxels)
    vol = load_volume(path, level=level)
    labels = load_labels(lpath, like=vol, level=level) if lpath is not None else None
    lut = LookupTable.for_labels(labels) if labels is not None else LookupTable()
    settings = RenderSettings(mode=mode if labels is not None else "baseline", shading=shading,
                              background=(0, 0, 0, 1))
    budget = int(budget_mb * 2**20)
    out: dict = {"file": str(path), "budget_mb": budget_mb, "size": list(size), "coarse_level": level,
                 "brick": brick, "loads_per_frame": loads, "mode": settings.mode, "shading": shading}
    with OffscreenRenderer(vol, labels, size, ctx=ctx) as off:
        zc = ZoomCache(off.renderer, path, lpath, budget, coarse_labels=labels, brick=brick,
                       loads_per_frame=loads)
        out["levels"] = [list(zc.grid.level_shape(L)) for L in range(zc.grid.n_levels)]
        out["atlas_slots"] = zc.virtual.n_slots
        cam = OrbitCamera.framing(zc.affine, zc.grid.shape, azimuth=30, elevation=20)
        zc.frame(cam, size, settings)
        off.frame(cam, lut, settings)
        cpu, wall = start.lap()
        out["first_picture"] = {"cpu_s": round(cpu, 2), "wall_s": round(wall, 2)}
        out["framed"] = _phase(zc, off, cam, lut, settings, size, max_frames)
        # zoom into the labels' centre (the coarse level's objects), as a user zooms onto organs
        ids = np.asarray(labels.ids) if labels is not None else np.asarray(vol.data)
        where = np.argwhere(ids[::2, ::2, ::2] > 0) * 2 if labels is not None else None
        centre_c = where.mean(0) if where is not None and len(where) else np.array(ids.shape) / 2
        centre0 = (centre_c + 0.5) * (1 << level) - 0.5
        cam.target = (zc.affine @ np.append(centre0, 1.0))[:3]
        cam.zoom = zoom
        target_brick = tuple(int(v) for v in np.clip(centre0 // brick, 0, np.array(zc.grid.grid(0)) - 1))
        out["zoomed"] = _phase(zc, off, cam, lut, settings, size, max_frames)
        out["zoomed"]["centre_brick_level"] = int(zc.virtual.page.level_map()[target_brick])
        out["gpu_mb"] = round(zc.gpu_bytes() / 2**20, 1)
        out["within_budget"] = bool(zc.gpu_bytes() <= budget)
        out["unknown_voxels"] = zc.unknown_voxels
        out["atlas_layers"] = [zc.virtual.layers, int(zc.virtual.layout[2])]
        out["atlas_growths"] = zc.virtual.growths
        out["atlas_mb_allocated_of_max"] = [round(zc.virtual.gpu_bytes() / 2**20, 1),
                                            round(zc.virtual.max_gpu_bytes() / 2**20, 1)]
        # the reference: a plain read of the level-0 box of the bricks resident now
        keys = [k for k in zc.virtual.cache.resident() if k[0] == 0]
        out["per_brick"] = per_brick_costs(zc, keys[:per_brick_keys])
        if fill:
            out["filled"] = fill_cache(zc, off, cam, lut, settings, size, centre0)
        zc.detach()
    if keys:
        idx = np.array([k[1:] for k in keys])
        lo, hi = idx.min(0) * brick, np.minimum((idx.max(0) + 1) * brick, zc.grid.shape)
        clock = _Clock()
        reader = LevelReader(path, level=0)
        block = reader.read(tuple(slice(int(a), int(b)) for a, b in zip(lo, hi)))
        if lpath is not None:
            LevelReader(lpath, level=0).read(tuple(slice(int(a), int(b)) for a, b in zip(lo, hi)))
        cpu, wall = clock.lap()
        out["reference_plain_read"] = {"box": [list(map(int, lo)), list(map(int, hi))],
                                       "mb": round(block.nbytes * 1.5 / 2**20, 1),
                                       "cpu_s": round(cpu, 2), "wall_s": round(wall, 2)}
        out["zoom_cpu_vs_plain_read"] = round(out["zoomed"]["cpu_s"] / max(cpu, 1e-3), 2)
    out["peak_rss_mb"] = round(_rss_mb(), 1)
    return out


def view_rows(path: Path, frames: list[int], size: str = "640x400", view_args: str = "") -> list[dict]:
    """``tagcast view FILE --frames N`` with the brick cache (the default) and with
    ``--no-brick-cache``, each in a child on headless EGL (peak RSS from ``wait4``, CPU seconds),
    one after the other; the indicator at the end from ``--stats``."""
    import tempfile

    from benchmarks.bigvolume_bench import _headless_env, measure

    rows = []
    for n in frames:
        for extra in ([], ["--no-brick-cache"]):
            with tempfile.TemporaryDirectory() as tmp:
                stats = Path(tmp) / "s.json"
                r = measure([sys.executable, "-m", "tagcast.cli.main", "view", str(path), *extra, *view_args.split(),
                             "--frames", str(n), "--size", size, "--stats", str(stats)], env=_headless_env())
                st = json.loads(stats.read_text()) if stats.exists() else {}
            rows.append({"command": " ".join(["view", *extra, *view_args.split()]), "frames": n, "cpu_s": r["cpu_s"],
                         "wall_s": r["wall_s"], "peak_rss_mb": r["peak_rss_mb"], "rc": r["rc"],
                         "indicator": st.get("refinement", "")})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--zarr", type=Path, required=True, help="a multiscale OME-Zarr (with labels)")
    ap.add_argument("--budget", type=float, default=1024.0, help="GPU budget, MB (default 1024)")
    ap.add_argument("--size", default="256x256", help="viewport WxH (default 256x256)")
    ap.add_argument("--zoom", type=float, default=6.0, help="zoom factor of the zoomed view")
    ap.add_argument("--max-frames", type=int, default=200)
    ap.add_argument("--loads", type=int, default=16, help="bricks loaded per frame")
    ap.add_argument("--brick", type=int, default=32)
    ap.add_argument("--mode", default="membership")
    ap.add_argument("--shading", action="store_true")
    ap.add_argument("--quick-voxels", type=int, default=1 << 23)
    ap.add_argument("--fill", action="store_true",
                    help="after the zoom, fill every atlas slot (level-1 bricks) and report the RSS")
    ap.add_argument("--view-frames", default="", metavar="N,N",
                    help="instead: tagcast view with and without --no-brick-cache for N frames each")
    ap.add_argument("--view-args", default="", metavar="ARGS",
                    help="with --view-frames: more view options, e.g. '--focus 3 --frame-focus'")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    a = ap.parse_args(argv)
    if a.view_frames:
        rows = view_rows(a.zarr, [int(v) for v in a.view_frames.split(",")], a.size, a.view_args)
        print("| command | frames | CPU s | wall s | peak RSS MB | indicator at the end |\n|---|---:|---:|---:|---:|---|")
        for r in rows:
            print(f"| {r['command']} | {r['frames']} | {r['cpu_s']:.2f} | {r['wall_s']:.1f} | "
                  f"{r['peak_rss_mb']:.0f} | {r['indicator']} |")
        if a.json:
            a.json.write_text(json.dumps(rows, indent=1))
        return 0
    w, h = (int(v) for v in a.size.lower().split("x"))
    res = run(a.zarr, budget_mb=a.budget, size=(w, h), zoom=a.zoom, max_frames=a.max_frames,
              loads=a.loads, brick=a.brick, mode=a.mode, shading=a.shading, quick_voxels=a.quick_voxels,
              fill=a.fill)
    text = json.dumps(res, indent=1)
    print(text)
    if a.json:
        a.json.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
