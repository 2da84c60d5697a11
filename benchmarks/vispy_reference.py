"""vispy's ``scene.visuals.Volume`` as the speed (and sanity) comparator, headless on EGL.

vispy ray casts a 3D texture with a colormap (method "translucent": front-to-back compositing
with early termination) — the standard approach the renderer's ``baseline`` mode is measured
against.  Usage from Python (``benchmarks/render_bench.py``)::

    from benchmarks.vispy_reference import vispy_frame_times, vispy_image
    stats = vispy_frame_times(data, size=(512, 512), frames=10, azimuths=range(0, 360, 36))
    stats["cpu_ms_median"], stats["wall_ms_median"]
    img = vispy_image(data, azimuth=30, elevation=20)     # (H, W, 4) uint8, row 0 = top

and from the shell: ``python3 -m benchmarks.vispy_reference --size 256 --frames 5``.

Process isolation
    Both functions run vispy in a child Python process by default (``in_process=False``): vispy
    and moderngl each keep an EGL context, and vispy makes its own current on every
    ``canvas.render()`` while moderngl never re-binds, so sharing a process risks moderngl
    drawing into vispy's context.  (Checked here, Mesa llvmpipe: moderngl, then vispy, then
    moderngl again in one process gave correct pixels, and ``render_image`` gave the identical
    frame before and after an in-process vispy run — but nothing guarantees it elsewhere, so
    ``in_process=True`` is opt-in.)  The child costs
    ~1–2 s of start-up, outside the timed frames.  The volume is passed through a temporary
    ``.npy`` file; the child's CPU time includes llvmpipe's threads.

Camera correspondence (ours: :class:`tagcast.model.camera.OrbitCamera`)
    The volume is placed in the scene through the voxel→mm ``affine`` (default: spacing on the
    diagonal, voxel centres at ``index · spacing``), so scene units are mm like ours.  vispy's
    ``TurntableCamera`` with ``up="+z"`` points along +y at azimuth 0, elevation 0, i.e. it sits
    on the −y (posterior) side; ours at azimuth 0 sits on the +y (anterior) side.  Hence
    ``vispy.azimuth = our azimuth + 180``, ``vispy.elevation = our elevation`` (both positive
    towards +z), ``fov`` is the vertical field of view in both, ``center = our target`` and
    ``distance = our OrbitCamera.distance`` (radius / sin(fov/2) / zoom), computed here by
    :func:`turntable_parameters` from the same framing our ``OrbitCamera.framing`` uses.
    ``tests/test_vispy_reference.py`` checks where an off-centre blob lands on screen (within
    a pixel of our projection, anisotropic spacing) and that our ``baseline`` and vispy draw the
    demo alike.  Orthographic views are not mapped (vispy: ``fov=0``); ``pan`` is ignored.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def vispy_available() -> tuple[bool, str]:
    """(True, version) if vispy imports, else (False, reason)."""
    try:
        import vispy
    except ImportError as err:
        return False, f"vispy is not installed (bench-only extra: pip install vispy): {err}"
    return True, vispy.__version__


def turntable_parameters(shape, affine=None, *, azimuth=0.0, elevation=0.0, fov=30.0,
                         zoom=1.0) -> dict:
    """vispy TurntableCamera settings that match our OrbitCamera framing the same volume.

    Returns ``center``, ``distance``, ``azimuth`` (ours + 180), ``elevation``, ``fov``,
    ``scale_factor`` (only used by vispy for its clip planes when ``distance`` is set).
    """
    from tagcast.model.camera import OrbitCamera

    aff = _affine(shape, affine, None)
    cam = OrbitCamera.framing(aff, shape, azimuth=azimuth, elevation=elevation, fov=fov, zoom=zoom)
    return {"center": [float(v) for v in cam.target], "distance": float(cam.distance),
            "azimuth": float(azimuth) + 180.0, "elevation": float(elevation), "fov": float(fov),
            "scale_factor": float(2 * cam.radius / max(zoom, 1e-6))}


def _affine(shape, affine, spacing):
    if affine is not None:
        a = np.asarray(affine, float)
        if a.shape != (4, 4):
            raise ValueError(f"affine must be 4x4, got {a.shape}")
        return a
    s = (1.0, 1.0, 1.0) if spacing is None else tuple(float(v) for v in spacing)
    return np.diag([*s, 1.0])


# ---- the work itself (runs in whichever process holds vispy) ----------------------------------
def _render_session(data, *, size, azimuths, elevation, clim, cmap, relative_step_size,
                    affine, fov, zoom, frames, want_image):
    os.environ.setdefault("EGL_PLATFORM", "surfaceless")
    import vispy

    vispy.use(app="egl")
    from vispy import scene
    from vispy.visuals.transforms import MatrixTransform

    data = np.ascontiguousarray(np.asarray(data, np.float32))
    if data.ndim != 3:
        raise ValueError(f"volume_data must be 3D (X, Y, Z), got shape {data.shape}")
    if clim is None:
        clim = (float(data.min()), float(data.max()) if data.max() > data.min() else float(data.min()) + 1)
    canvas = scene.SceneCanvas(size=tuple(size), show=False, bgcolor="black")
    view = canvas.central_widget.add_view()
    # our array is (X, Y, Z); vispy wants numpy (z, y, x) so that its local x is our i
    vol = scene.visuals.Volume(data.transpose(2, 1, 0), parent=view.scene, method="translucent",
                               relative_step_size=float(relative_step_size), clim=tuple(clim),
                               cmap=_colormap(cmap), interpolation="linear")
    aff = _affine(data.shape, affine, None)
    vol.transform = MatrixTransform(aff.T)              # vispy uses row vectors
    p = turntable_parameters(data.shape, aff, azimuth=0.0, elevation=elevation, fov=fov, zoom=zoom)
    cam = scene.TurntableCamera(fov=p["fov"], elevation=p["elevation"], azimuth=p["azimuth"],
                                distance=p["distance"], center=tuple(p["center"]),
                                scale_factor=p["scale_factor"], up="+z")
    view.camera = cam
    azimuths = [float(a) for a in azimuths] or [0.0]

    def frame(i):
        cam.azimuth = azimuths[i % len(azimuths)] + 180.0
        return canvas.render()

    t0 = time.perf_counter()
    first = frame(0)                                     # compiles shaders, uploads the texture
    first_ms = (time.perf_counter() - t0) * 1e3
    if want_image:
        img = np.asarray(first)
        canvas.close()
        return img
    wall, cpu = [], []
    for i in range(int(frames)):
        w0, c0 = time.perf_counter(), time.process_time()
        frame(i)
        cpu.append((time.process_time() - c0) * 1e3)
        wall.append((time.perf_counter() - w0) * 1e3)
    try:
        renderer = canvas.context.shared.parser.capabilities.get("gl_renderer", "")  # may be absent
    except Exception:  # noqa: BLE001 - informational only
        renderer = ""
    canvas.close()
    return {"backend": "vispy", "vispy_version": vispy.__version__, "method": "translucent",
            "size": [int(size[0]), int(size[1])], "shape": list(data.shape), "frames": int(frames),
            "azimuths": azimuths, "elevation": float(elevation),
            "relative_step_size": float(relative_step_size), "clim": [float(c) for c in clim],
            "cmap": cmap if isinstance(cmap, str) else ("alpha ramp" if cmap is None else "table"),
            "first_frame_ms": round(first_ms, 2),
            "wall_ms": [round(v, 3) for v in wall], "cpu_ms": [round(v, 3) for v in cpu],
            "wall_ms_median": float(np.median(wall)) if wall else None,
            "cpu_ms_median": float(np.median(cpu)) if cpu else None,
            "gl_renderer": renderer}


def transfer_function_table(points, clim, n: int = 256) -> np.ndarray:
    """Our 1D transfer function as (n, 4) RGBA rows evenly spaced over ``clim`` (vispy's cmap).

    ``points`` are ``(value, r, g, b, a)`` in data units, as in
    ``RenderSettings.transfer_function`` / ``transfer_function_for_range``; between points the
    colour is linear, outside them constant.  Our ``a`` is opacity per voxel-length step and
    vispy applies the colormap alpha once per sample, so the two agree at
    ``relative_step_size=1`` (one voxel per step).

    >>> transfer_function_table([(0, 0, 0, 0, 0), (1, 1, 1, 1, 1)], (0, 1), n=3)[:, 3].tolist()
    [0.0, 0.5, 1.0]
    """
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 5 or len(pts) < 1:
        raise ValueError(f"transfer function points must be (value, r, g, b, a) rows, got {pts.shape}")
    lo, hi = float(clim[0]), float(clim[1])
    xs = np.linspace(lo, hi, int(n))
    return np.stack([np.interp(xs, pts[:, 0], pts[:, 1 + c]) for c in range(4)], axis=1)


def _colormap(cmap):
    """A vispy colormap from a name or from (n, 4) RGBA rows in [0, 1] (a 1D transfer function).

    ``None`` gives a grey ramp whose alpha rises with the value (0 → transparent).  vispy's named
    maps such as "grays" are opaque everywhere, which under "translucent" shows only the first
    sample of each ray — pass a table with an alpha ramp to get a real DVR workload.
    """
    from vispy.color import Colormap

    if cmap is None:
        return Colormap([[0, 0, 0, 0], [1, 1, 1, 1]])
    if isinstance(cmap, str):
        return cmap
    rows = np.asarray(cmap, float)
    if rows.ndim != 2 or rows.shape[1] != 4 or len(rows) < 2:
        raise ValueError(f"cmap table must be (n >= 2, 4) RGBA rows, got shape {rows.shape}")
    return Colormap(np.clip(rows, 0, 1))


def _run(data, in_process, timeout, **kw):
    ok, why = vispy_available()
    if not ok:
        raise RuntimeError(why)
    if in_process:
        return _render_session(data, **kw)
    with tempfile.TemporaryDirectory(prefix="tagcast-vispy-") as tmp:
        tmp = Path(tmp)
        np.save(tmp / "volume.npy", np.asarray(data, np.float32))
        req = dict(kw)
        req["affine"] = None if kw["affine"] is None else np.asarray(kw["affine"], float).tolist()
        req["azimuths"] = [float(a) for a in kw["azimuths"]]
        req["clim"] = None if kw["clim"] is None else [float(c) for c in kw["clim"]]
        if kw["cmap"] is not None and not isinstance(kw["cmap"], str):
            req["cmap"] = np.asarray(kw["cmap"], float).tolist()
        (tmp / "request.json").write_text(json.dumps(req))
        env = dict(os.environ, EGL_PLATFORM="surfaceless")
        proc = subprocess.run([sys.executable, "-m", "benchmarks.vispy_reference", "--worker", str(tmp)],
                              cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"vispy worker failed (exit {proc.returncode}): {tail[0]}")
        if kw["want_image"]:
            return np.load(tmp / "image.npy")
        return json.loads((tmp / "result.json").read_text())


def vispy_frame_times(volume_data, size=(512, 512), frames=10, azimuths=(0.0,), elevation=0.0,
                      clim=None, cmap=None, relative_step_size=1.0, *, affine=None, fov=30.0,
                      zoom=1.0, in_process=False, timeout=600) -> dict:
    """Median wall and CPU ms per frame of vispy's Volume (translucent) rendering headless.

    ``volume_data`` is (X, Y, Z) like our Volume.  Frame i uses ``azimuths[i % len]`` (our
    convention, degrees) at ``elevation``; one untimed warm-up frame comes first
    (``first_frame_ms``).  Each frame is ``canvas.render()`` at ``size`` = (width, height),
    read-back included.  ``cmap``: a vispy colormap name or (n, 4) RGBA rows (our 1D transfer
    function, sampled evenly over ``clim``); default a grey ramp with alpha = value.  vispy applies
    the colormap alpha per sample without step-size correction.  Returns a JSON-ready dict with ``wall_ms_median``, ``cpu_ms_median``,
    the per-frame lists and the settings.  Raises RuntimeError if vispy is missing or fails.
    """
    return _run(volume_data, in_process, timeout, size=tuple(size), azimuths=list(azimuths),
                elevation=elevation, clim=clim, cmap=cmap, relative_step_size=relative_step_size,
                affine=affine, fov=fov, zoom=zoom, frames=frames, want_image=False)


def vispy_image(volume_data, size=(512, 512), azimuth=0.0, elevation=0.0, clim=None, cmap=None,
                relative_step_size=1.0, *, affine=None, fov=30.0, zoom=1.0, in_process=False,
                timeout=600) -> np.ndarray:
    """vispy's picture of the volume from our (azimuth, elevation): (H, W, 4) uint8, row 0 = top."""
    return _run(volume_data, in_process, timeout, size=tuple(size), azimuths=[azimuth],
                elevation=elevation, clim=clim, cmap=cmap, relative_step_size=relative_step_size,
                affine=affine, fov=fov, zoom=zoom, frames=0, want_image=True)


def _worker(folder: str) -> int:
    tmp = Path(folder)
    req = json.loads((tmp / "request.json").read_text())
    data = np.load(tmp / "volume.npy")
    out = _render_session(data, **req)
    if req["want_image"]:
        np.save(tmp / "image.npy", out)
    else:
        (tmp / "result.json").write_text(json.dumps(out))
    return 0


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python3 -m benchmarks.vispy_reference",
                                 description="Time vispy's Volume on a random-blob test volume.")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--shape", type=int, default=128, help="volume size per axis (default 128)")
    ap.add_argument("--size", type=int, default=256, help="square image size (default 256)")
    ap.add_argument("--frames", type=int, default=5)
    args = ap.parse_args(argv)
    if args.worker:
        return _worker(args.worker)
    ok, why = vispy_available()
    if not ok:
        print(f"vispy_reference: error: {why}", file=sys.stderr)
        return 2
    n = args.shape
    g = np.linspace(-1, 1, n, dtype=np.float32)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    data = np.exp(-((x - 0.3) ** 2 + y ** 2 + z ** 2) * 8).astype(np.float32)
    res = vispy_frame_times(data, size=(args.size, args.size), frames=args.frames,
                            azimuths=[i * 360.0 / max(args.frames, 1) for i in range(args.frames)])
    print(json.dumps({k: res[k] for k in ("size", "shape", "frames", "wall_ms_median",
                                          "cpu_ms_median", "first_frame_ms")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
