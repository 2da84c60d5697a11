"""GPU side of the renderer: headless context helper, textures with partial updates, brick occupancy.

Only :mod:`tagcast.renderer.bricks` is pure numpy; the other modules receive a ``moderngl.Context``.
"""

import os as _os

# numba's OpenMP threading layer (libgomp) lets an idle worker spin 300,000 times before it sleeps:
# between the ~400 short parallel kernels of a 1 GB first picture (one per slab) that burned about
# 1 CPU s of `tagcast render` (5.2 -> 4.3 CPU s at 10,000, wall unchanged; docs/performance.md).
# A short spin still hands back-to-back kernels over at once.  The user's own setting wins.
if "OMP_WAIT_POLICY" not in _os.environ:
    _os.environ.setdefault("GOMP_SPINCOUNT", "10000")
