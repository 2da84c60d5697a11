"""The GL 3D-texture size limit, checked by the renderer and reported by ``tagcast info``."""

from __future__ import annotations

from tagcast.errors import TagcastError

#: GL_MAX_3D_TEXTURE_SIZE of Mesa llvmpipe and most desktop GPUs.
DEFAULT_GL_LIMIT = 2048


def check_gl_texture_size(shape, limit: int = DEFAULT_GL_LIMIT, *, path=None) -> None:
    """Raise TagcastError when any spatial axis of ``shape`` exceeds ``limit`` texels.

    The loaders do not know the GL limit; the renderer passes its context's
    ``GL_MAX_3D_TEXTURE_SIZE``.  ``path`` (optional, keyword-only) prefixes the message.
    """
    names = ("x", "y", "z") if len(shape) >= 3 else ("rows", "cols")
    for name, size in zip(names, shape):
        if int(size) > int(limit):
            raise TagcastError(f"axis {name} has {int(size)} voxels, more than the GL texture "
                               f"limit of {int(limit)}; crop or downsample the volume (e.g. keep "
                               "every 2nd voxel) so that every axis is at most the limit",
                               path=path)
