"""Render settings and the transfer-function editor (points, CT presets, files, histogram). (A
section of the panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import os

import numpy as np
from tagcast.errors import TagcastError
from tagcast.model.state import ViewerState
from tagcast.model.transfer_functions import CT_PRESETS
from tagcast.model.volume import Volume, sample_voxels
from tagcast.viewer.actions.checks import finite, floats
from tagcast.viewer.actions.files import refuse_overwrite


def set_setting(state: ViewerState, **changes) -> None:
    """Change render settings (validated by RenderSettings; a bad value raises TagcastError).

    ``transfer_function=None`` (the default ramp) becomes the ramp's points over the volume's
    range, so the editor always has points to show and edit."""
    from dataclasses import fields as _fields

    unknown = sorted(set(changes) - {f.name for f in _fields(state.settings)})
    if unknown:
        raise TagcastError(f"unknown render setting(s) {', '.join(unknown)}")
    if "transfer_function" in changes and changes["transfer_function"] is None and state.volume is not None:
        from tagcast.model.render_settings import default_transfer_function_for

        changes["transfer_function"] = default_transfer_function_for(state.volume)
    state.settings = state.settings.replace(**changes)
    if "context" in changes:        # the user's choice: the viewer stops choosing it for them
        state.context_chosen = True


def load_tf_file(state: ViewerState, path) -> None:
    """Load a transfer-function JSON file (``{"points": [[value, r, g, b, a], …]}``) and show
    the context it colours."""
    from tagcast.model import transfer_functions

    set_setting(state, transfer_function=transfer_functions.load_tf_file(path), context=True)
    state.status = f"transfer function: {os.path.basename(str(path))}"


def save_tf_file(state: ViewerState, path, force: bool = False) -> None:
    """Save the transfer function as drawn (the default ramp's points when none was set)."""
    from tagcast.model import transfer_functions

    refuse_overwrite(path, force)
    transfer_functions.save_tf_file(transfer_function_points(state), path, force=force)
    state.status = f"saved {os.path.basename(str(path))}"


def transfer_function_points(state: ViewerState) -> list[tuple]:
    """The transfer function's points as drawn: the settings' own, or the default ramp (over the
    volume's range, [0, 1] without a volume) when they are None."""
    from tagcast.model.render_settings import (
        default_transfer_function,
        default_transfer_function_for,
    )

    pts = state.settings.transfer_function
    if pts is not None:
        return list(pts)
    return default_transfer_function_for(state.volume) if state.volume is not None else default_transfer_function()


def _tf_index(pts: list, index) -> int:
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not -len(pts) <= index < len(pts):
        raise TagcastError(f"transfer function point {index!r} does not exist "
                           f"(there are {len(pts)}: 0 to {len(pts) - 1})")
    return int(index)


def apply_ct_preset(state: ViewerState, name: str) -> None:
    """Bone / soft tissue / lung: slice window/level and the context transfer function."""
    try:
        p = CT_PRESETS[name]
    except KeyError:
        raise TagcastError(f"unknown preset {name!r}; use one of {', '.join(CT_PRESETS)}") from None
    state.window, state.level = p["window"], p["level"]
    state.settings = state.settings.replace(transfer_function=[tuple(map(float, q)) for q in p["tf"]],
                                            context=True)


def set_tf_point(state: ViewerState, index: int, point) -> None:
    """Move/recolour transfer-function point ``index`` to ``(value, r, g, b, a)``; keeps order."""
    pts = transfer_function_points(state)
    point = floats("transfer function point", point)
    if len(point) != 5:
        raise TagcastError(f"transfer function point: expected (value, r, g, b, a), got {point!r}")
    pts[_tf_index(pts, index)] = point
    pts.sort(key=lambda p: p[0])
    set_setting(state, transfer_function=pts)


def add_tf_point(state: ViewerState, value: float) -> None:
    """Insert a point at ``value`` with the colour the transfer function has there."""
    value = finite("transfer function value", value)
    pts = transfer_function_points(state)
    xs = np.array([p[0] for p in pts])
    rgba = [float(np.interp(value, xs, [p[c] for p in pts])) for c in range(1, 5)]
    pts.append((float(value), *rgba))
    pts.sort(key=lambda p: p[0])
    set_setting(state, transfer_function=pts)


def remove_tf_point(state: ViewerState, index: int) -> None:
    pts = transfer_function_points(state)
    index = _tf_index(pts, index)
    if len(pts) > 1:
        del pts[index]
        set_setting(state, transfer_function=pts)


def intensity_histogram(volume: Volume, bins: int = 128) -> tuple[np.ndarray, np.ndarray]:
    """(counts, edges) of a subsample of the data — the backdrop of the TF editor (log-scaled by
    the panel)."""
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or not 1 <= bins <= 100_000:
        raise TagcastError(f"histogram bins: expected an integer from 1 to 100000, got {bins!r}")
    data = sample_voxels(volume.data, 500_000)
    return np.histogram(data, bins=int(bins))
