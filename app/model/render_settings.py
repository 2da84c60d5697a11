"""Render settings: everything about HOW a frame is drawn that is not the LUT or the camera.

Pure Python, no GL.  The viewer's panel edits a :class:`RenderSettings`; the renderer reads it
every frame.  Values are validated when the object is built and whenever a field is assigned, so a
bad value raises :class:`~tagcast.errors.TagcastError` at the point it is set (pygfx materials do the
same in their setters), never as a GL error three frames later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from tagcast.errors import TagcastError

SAMPLING_MODES = ("baseline", "rgba", "nearest", "snap", "membership")
NORMAL_SOURCES = ("membership", "membership_computed", "intensity")


def default_transfer_function() -> list[tuple[float, float, float, float, float]]:
    """A grey ramp over normalised intensity: points ``(value, r, g, b, a)``.

    ``value`` is in data units; the default assumes [0, 1] data and is rescaled by
    :func:`transfer_function_for_range` when a volume's range is known.
    """
    return [(0.0, 0.0, 0.0, 0.0, 0.0), (0.3, 0.5, 0.5, 0.5, 0.0), (0.6, 0.9, 0.85, 0.8, 0.15),
            (1.0, 1.0, 1.0, 1.0, 0.6)]


def ct_transfer_function() -> list[tuple[float, float, float, float, float]]:
    """A CT preset in Hounsfield units: air and lung clear, soft tissue faint, bone opaque-ish."""
    return [(-1000.0, 0.0, 0.0, 0.0, 0.0), (-300.0, 0.0, 0.0, 0.0, 0.0),
            (-100.0, 0.75, 0.55, 0.45, 0.002), (40.0, 0.8, 0.35, 0.3, 0.02),
            (150.0, 0.85, 0.5, 0.4, 0.05), (300.0, 0.95, 0.9, 0.8, 0.35), (1000.0, 1.0, 1.0, 1.0, 0.8),
            (3000.0, 1.0, 1.0, 1.0, 0.9)]


def default_transfer_function_for(volume) -> list[tuple[float, float, float, float, float]]:
    """What ``transfer_function=None`` means for ``volume``: the grey ramp over its value range.

    (For CT, :func:`ct_transfer_function` usually shows more; callers pick it explicitly.)
    """
    return transfer_function_for_range(*volume.value_range())


def transfer_function_for_range(lo: float, hi: float) -> list[tuple[float, float, float, float, float]]:
    """The default grey ramp stretched over the data range ``[lo, hi]``."""
    span = (hi - lo) if hi > lo else 1.0
    return [(lo + v * span, r, g, b, a) for v, r, g, b, a in default_transfer_function()]


def _tuple_of(name, value, n, lo=-math.inf, hi=math.inf):
    try:
        vals = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise TagcastError(f"render setting {name}: expected {n} numbers, got {value!r}") from None
    if len(vals) != n or not all(math.isfinite(v) and lo <= v <= hi for v in vals):
        raise TagcastError(f"render setting {name}: expected {n} numbers in [{lo}, {hi}], got {value!r}")
    return vals


def _number(name, value, lo, hi, *, open_lo=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TagcastError(f"render setting {name}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or v > hi or v < lo or (open_lo and v == lo):
        bracket = "(" if open_lo else "["
        raise TagcastError(f"render setting {name}: {value!r} is outside {bracket}{lo}, {hi}]")
    return v


def _check_tf(value):
    if value is None:
        return None
    try:
        pts = [tuple(float(c) for c in p) for p in value]
    except (TypeError, ValueError):
        raise TagcastError("render setting transfer_function: expected points (value, r, g, b, a)") from None
    if not pts or any(len(p) != 5 for p in pts):
        raise TagcastError("render setting transfer_function: expected at least one point (value, r, g, b, a)")
    for p in pts:
        if not all(math.isfinite(c) for c in p) or not all(0.0 <= c <= 1.0 for c in p[1:]):
            raise TagcastError(f"render setting transfer_function: point {p} needs finite value and "
                               "r, g, b, a in [0, 1]")
    xs = [p[0] for p in pts]
    if any(b < a for a, b in zip(xs, xs[1:])):
        raise TagcastError("render setting transfer_function: point values must be increasing")
    return pts


_VALIDATORS = {
    "mode": lambda v: _choice("mode", v, SAMPLING_MODES),
    "step": lambda v: _number("step", v, 0.05, 16.0),
    "shading": bool,
    "light_dir": lambda v: _nonzero(_tuple_of("light_dir", v, 3)),
    "ambient": lambda v: _number("ambient", v, 0.0, 1.0),
    "diffuse": lambda v: _number("diffuse", v, 0.0, 1.0),
    "specular": lambda v: _number("specular", v, 0.0, 1.0),
    "shininess": lambda v: _number("shininess", v, 1.0, 512.0),
    "skip": bool,
    "ert_threshold": lambda v: _number("ert_threshold", v, 0.0, 1.0, open_lo=True),
    "context": bool,
    "context_opacity": lambda v: _number("context_opacity", v, 0.0, 1.0),
    "transfer_function": _check_tf,
    "clip_min": lambda v: _tuple_of("clip_min", v, 3, 0.0, 1.0),
    "clip_max": lambda v: _tuple_of("clip_max", v, 3, 0.0, 1.0),
    "background": lambda v: _background(v),
    "cost_view": bool,
    "resolution_scale": lambda v: _number("resolution_scale", v, 0.05, 1.0),
    "normals_from": lambda v: _choice("normals_from", v, NORMAL_SOURCES),
}


def _choice(name, v, options):
    if v not in options:
        raise TagcastError(f"render setting {name}: unknown value {v!r}; use one of {', '.join(options)}")
    return v


def _nonzero(vals):
    if not any(vals):
        raise TagcastError("render setting light_dir: the light direction must not be (0, 0, 0)")
    return vals


def _background(v):
    vals = tuple(v) if not isinstance(v, str) else v
    if isinstance(vals, tuple) and len(vals) == 3:
        vals = vals + (1.0,)
    return _tuple_of("background", vals, 4, 0.0, 1.0)


@dataclass
class RenderSettings:
    """How a frame is drawn.  Every field is validated on construction and on assignment.

    mode
        Sampling rule of the raymarch loop: ``baseline`` (trilinear intensity through the global
        transfer function), ``rgba`` (interpolated LUT colours — the standard approach, shown for
        comparison), ``nearest`` (nearest voxel's ID), ``snap`` (the paper's universal-threshold
        ID interpolation), ``membership`` (largest summed trilinear weight per ID).
    step
        Raymarch step in voxels (of the finest axis).  Opacity is corrected for it.
    skip
        Exact brick skipping (the picture does not change): tagged modes jump over bricks without
        an in-focus object (with ``context``, only where the context transfer function is also
        transparent); ``baseline`` jumps over bricks where its transfer function is transparent.
        The benchmark's standard-ray-casting comparator runs ``baseline`` with ``skip=False``.
    transfer_function
        Points ``(value, r, g, b, a)`` of the baseline/context transfer function, ``value`` in data
        units, ``a`` the opacity per voxel-length step.  ``None`` (the default) means the grey
        ramp stretched over the volume's value range (:func:`transfer_function_for_range`);
        :func:`ct_transfer_function` is a preset for CT in Hounsfield units.
    context, context_opacity
        Draw anonymous/unfocused voxels faintly through the baseline transfer function.
    clip_min, clip_max
        Crop box as fractions of each array axis (x, y, z).
    resolution_scale
        Below 1 the raymarch runs at reduced resolution and is upscaled (interaction).
    normals_from
        ``membership`` (smoothed membership of the hit object, from a 2-byte-per-voxel texture
        built at start-up), ``membership_computed`` (the same rule computed in the shader where
        a ray enters an object: exact, no texture, but several times the frame's cost on a CPU
        rasteriser) or ``intensity`` gradients.

    >>> s = RenderSettings(mode="nearest", step=0.5)
    >>> s.mode, s.step
    ('nearest', 0.5)
    """

    mode: str = "snap"
    step: float = 1.0
    shading: bool = True
    light_dir: tuple = (0.3, 0.5, 1.0)
    ambient: float = 0.25
    diffuse: float = 0.7
    specular: float = 0.25
    shininess: float = 24.0
    skip: bool = True
    ert_threshold: float = 0.98
    context: bool = False
    context_opacity: float = 0.15
    transfer_function: list | None = None
    clip_min: tuple = (0.0, 0.0, 0.0)
    clip_max: tuple = (1.0, 1.0, 1.0)
    background: tuple = (0.0, 0.0, 0.0, 1.0)
    cost_view: bool = False
    resolution_scale: float = 1.0
    normals_from: str = "membership"

    def __post_init__(self):
        # the dataclass __init__ already assigned (and so validated) every field
        self._check_box()
        object.__setattr__(self, "_ready", True)

    def __setattr__(self, name, value):
        check = _VALIDATORS.get(name)
        if check is not None:
            value = check(value)
        object.__setattr__(self, name, value)
        if name in ("clip_min", "clip_max") and getattr(self, "_ready", False) \
                and hasattr(self, "clip_min") and hasattr(self, "clip_max"):
            self._check_box()

    def _check_box(self):
        if any(lo >= hi for lo, hi in zip(self.clip_min, self.clip_max)):
            raise TagcastError(f"render setting clip box: clip_min {self.clip_min} must be below "
                               f"clip_max {self.clip_max} on every axis")

    def replace(self, **changes) -> "RenderSettings":
        """A validated copy with some fields changed."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = sorted(set(changes) - set(kw))
        if unknown:
            raise TagcastError(f"unknown render setting {', '.join(unknown)}; the settings are "
                               f"{', '.join(kw)}")
        kw.update(changes)
        return RenderSettings(**kw)
