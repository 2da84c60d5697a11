"""RSS and compiled programs after many render-settings combinations, LRU cache vs unbounded.

``python3 -m benchmarks.program_cache [--combos 160]`` renders one small frame per combination of
sampling mode × shading × skip × context × cost view × normals source × per-object modes (each a
distinct raymarch shader variant) and prints one JSON line per run: programs alive at the end,
programs compiled, and RSS growth, with the renderer's LRU bound and with no bound, side by side.
Each run is its own subprocess (a fresh EGL context and heap).  Issue 14's stress test measured
144 programs and +310 MB for 160 combinations before the bound.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

RUN = r"""
import itertools, json, os, sys, time
import numpy as np
import moderngl
from tagcast.model.camera import OrbitCamera
from tagcast.model.labels import labels_from_array
from tagcast.model.lut import LookupTable
from tagcast.model.render_settings import RenderSettings
from tagcast.model.volume import Volume
from tagcast.renderer.renderer import VolumeRenderer

def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

combos, bounded = int(sys.argv[1]), sys.argv[2] == "1"
ctx = moderngl.create_standalone_context(backend="egl")
n = 32
i, j, k = np.meshgrid(*[np.arange(n)] * 3, indexing="ij")
lab = np.zeros((n, n, n), np.uint8); lab[4:14, 4:20, 6:26] = 1; lab[((i-20)**2+(j-18)**2+(k-16)**2) < 36] = 2
lab[20:28, 4:10, 4:12] = 3
vol = Volume((lab * 40.0 + 10.0).astype(np.float32), (1, 1, 1), np.eye(4))
labels = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
r = VolumeRenderer(ctx)
if not bounded:
    r.MAX_PROGRAMS = 10**9
r.set_volume(vol, labels)
tex = ctx.texture((64, 64), 4); fbo = ctx.framebuffer(color_attachments=[tex])
cam = OrbitCamera.framing(vol.affine, vol.data.shape)
modes = ("dvr", "mip", "iso", "contour")
space = itertools.product(("rgba", "nearest", "snap", "membership"), (True, False), (True, False),
                          (True, False), (False, True), ("membership", "intensity"), modes)
compiled = 0
real = r._program
def counting(defines):
    global compiled
    compiled += defines not in r._programs
    return real(defines)
r._program = counting
r.render(fbo, (0, 0, 64, 64), cam, LookupTable.for_values(labels.values), RenderSettings())
r0, t0 = rss_mb(), time.process_time()
for c, (mode, shading, skip, context, cost, normals, om) in zip(range(combos), space):
    lut = LookupTable.for_values(labels.values)
    lut.update(1, mode=om)
    r.render(fbo, (0, 0, 64, 64), cam, lut, RenderSettings(mode=mode, shading=shading, skip=skip,
             context=context, cost_view=cost, normals_from=normals))
ctx.finish()
print(json.dumps({"cache": f"LRU {r.MAX_PROGRAMS}" if bounded else "unbounded", "combos": combos,
                  "programs_compiled": compiled, "programs_alive": len(r._programs),
                  "rss_mb_growth": round(rss_mb() - r0), "cpu_s": round(time.process_time() - t0, 1)}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--combos", type=int, default=160)
    args = ap.parse_args(argv)
    for bounded in ("1", "0"):
        out = subprocess.run([sys.executable, "-c", RUN, str(args.combos), bounded],
                             capture_output=True, text=True)
        if out.returncode:
            sys.stderr.write(out.stderr)
            return out.returncode
        sys.stdout.write(out.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
