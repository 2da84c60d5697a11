"""How many bytes of GPU textures the renderer may use (``--gpu-budget MB``; a safe default).

On Mesa's llvmpipe (and other software rasterisers) textures live in the process's own RAM, so
the budget is a share of the memory available now (``MemAvailable``): a quarter, leaving room
for the arrays the volume is read into and for everything else on the machine.  For a source
that *stores* coarser levels (a multiscale OME-Zarr) it is also at most
:data:`SOFTWARE_CAP_BYTES` (1 GiB): there a coarser level costs nothing to get, and on a CPU
rasteriser both the memory and the time a level costs grow with it while the screen does not
get more pixels.  Measured on the 4 GB OME-Zarr of ``benchmarks/bigvolume_bench.py`` (2 shared
cores): with a quarter of RAM, level 1's 1.45 GB of textures gave ``render`` a peak RSS of
2.2 GB and the viewer a 23 s freeze and 200 s to refine; capped, level 2 renders at 0.8 GB and
the viewer refines in 17 s.  A single-resolution file (NIfTI …) is not capped: its coarser
level is a full downsampling pass (the 1 GB NIfTI at level 1: 21.5 CPU s cold, against 18 CPU s
for full resolution), not worth paying to save memory that fits.  ``--gpu-budget`` overrides
both.  On a GPU the NVX/ATI memory-info extensions say how much video memory is free, when the
driver offers them; a quarter of that, else 2 GiB.  Anchors: BigVolumeViewer caps its GPU tile
cache (300 MB by default); neuroglancer sizes its chunk cache from a memory limit the user can
change.
"""

from __future__ import annotations

import os

SHARE = 0.25
#: the most a software rasteriser's default budget gives a multiscale source (module docstring)
SOFTWARE_CAP_BYTES = 1 << 30
FALLBACK_BYTES = 2 << 30
_SOFTWARE = ("llvmpipe", "softpipe", "swrast", "lavapipe", "software")


def is_software_renderer(ctx) -> bool:
    """True when the GL renders on the CPU (its textures count as process memory)."""
    name = str(getattr(ctx, "info", {}).get("GL_RENDERER", "")).lower()
    return any(s in name for s in _SOFTWARE)


def available_ram_bytes() -> int:
    """MemAvailable from /proc/meminfo (Linux), else total physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return FALLBACK_BYTES * 4


def _free_video_memory(ctx) -> int | None:
    """Free video memory in bytes from GL_NVX_gpu_memory_info / GL_ATI_meminfo, or None."""
    exts = getattr(ctx, "extensions", set()) or set()
    try:
        from OpenGL import GL  # PyOpenGL is a dependency (the ImGui backend needs it)

        if "GL_NVX_gpu_memory_info" in exts:
            return int(GL.glGetIntegerv(0x9049)) * 1024  # CURRENT_AVAILABLE_VIDMEM, kB
        if "GL_ATI_meminfo" in exts:
            return int(GL.glGetIntegerv(0x87FC)[0]) * 1024  # TEXTURE_FREE_MEMORY, kB
    except Exception:  # noqa: BLE001 - no current context for PyOpenGL, old drivers …
        return None
    return None


def default_budget_bytes(ctx, *, multiscale: bool = False) -> int:
    """The default GPU texture budget for ``ctx``; ``multiscale``: the source stores coarser
    levels (see the module docstring)."""
    if ctx is None or is_software_renderer(ctx):
        share = int(SHARE * available_ram_bytes())
        return min(share, SOFTWARE_CAP_BYTES) if multiscale else share
    free = _free_video_memory(ctx)
    return int(SHARE * free) if free else FALLBACK_BYTES


def budget_bytes(ctx, megabytes: float | None, *, multiscale: bool = False) -> int:
    """``megabytes`` (the ``--gpu-budget`` option) in bytes, or the default for ``ctx`` (and a
    ``multiscale`` source)."""
    from tagcast.errors import TagcastError

    if megabytes is None:
        return default_budget_bytes(ctx, multiscale=multiscale)
    if not (megabytes > 0) or megabytes > 1 << 24:
        raise TagcastError(f"--gpu-budget {megabytes}: give a positive number of megabytes")
    return int(megabytes * 2 ** 20)
