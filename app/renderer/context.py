"""Headless OpenGL: one shared standalone EGL context per process (Mesa llvmpipe on CI).

Creating an EGL context costs 30–100 ms, so :func:`headless_context` makes it once and hands the
same one to every caller (``render_image``, ``tagcast render``, benchmarks).  The renderer never
creates a window; the viewer passes its own glfw-attached context instead.
"""

from __future__ import annotations

from tagcast.errors import TagcastError

_SHARED = None


def create_headless_context():
    """A new standalone moderngl context on EGL; TagcastError (one line) if none can be made."""
    try:
        import moderngl

        return moderngl.create_standalone_context(backend="egl")
    except Exception as err:  # noqa: BLE001 - any driver failure is the same user problem
        msg = " ".join(str(err).split())[:200]
        raise TagcastError(f"no headless OpenGL (EGL) context could be created ({msg}); install Mesa's "
                           "EGL drivers (libegl1, libgl1-mesa-dri) or run on a machine with a GPU") from None


def headless_context():
    """The process-wide shared headless context (created on first use)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = create_headless_context()
    return _SHARED


def gl_limits(ctx) -> dict:
    """The few limits the renderer checks: max 3D and 2D texture sizes."""
    return {"max_3d": int(ctx.info["GL_MAX_3D_TEXTURE_SIZE"]), "max_2d": int(ctx.info["GL_MAX_TEXTURE_SIZE"])}


def release_framebuffer(fbo) -> None:
    """Release a moderngl framebuffer and leave a live one bound when it was the bound one.

    moderngl remembers the framebuffer it bound last and re-binds it after creating another
    (``ctx.framebuffer()``) or after some reads; once that one is released its GL name is dead,
    and the re-bind fails with GL_INVALID_OPERATION — harmless to moderngl, but PyOpenGL (the
    ImGui renderer) raises it from its next call.  Deleting a bound framebuffer makes GL bind 0,
    so binding what GL now has bound (``detect_framebuffer``) makes moderngl's memory live again.
    """
    ctx = fbo.ctx
    bound = ctx.fbo
    was_bound = bound is fbo or (bound is not None and not _is_released(bound)
                                 and not _is_released(fbo) and bound.glo == fbo.glo)
    fbo.release()
    if was_bound or bound is None or _is_released(bound):
        ctx.detect_framebuffer().use()


def _is_released(obj) -> bool:
    import moderngl

    return isinstance(getattr(obj, "mglo", None), moderngl.InvalidObject)
