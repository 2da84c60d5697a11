"""Transfer functions by name or file: the presets the viewer's Render tab offers and ``--tf``.

A transfer function is a list of points ``(value, r, g, b, a)``: ``value`` in data units (HU for
CT), colour and opacity 0–1, values increasing (:class:`~tagcast.model.render_settings.
RenderSettings` validates them).  Presets:

``grey``
    the grey ramp stretched over the volume's value range (what no transfer function means);
``ct``
    the CT overview in Hounsfield units (``tagcast render``'s default for CT);
``bone``, ``soft-tissue``, ``lung``
    the viewer's CT presets (the Render tab's buttons; they also set the slices' window/level).

Files are JSON ``{"points": [[value, r, g, b, a], …]}`` — what the Render tab saves.

>>> points = tf_preset("bone")
>>> points[0][0], len(points)
(-1024.0, 5)
"""

from __future__ import annotations

import json
from pathlib import Path

from tagcast.errors import TagcastError
from tagcast.model.render_settings import (RenderSettings, ct_transfer_function,
                                           transfer_function_for_range)

# The viewer's CT presets: slice window/level and the context transfer function.
CT_PRESETS: dict[str, dict] = {
    "bone": {"window": 1800.0, "level": 400.0,
             "tf": [(-1024.0, 0, 0, 0, 0), (150.0, 0.0, 0.0, 0.0, 0.0), (300.0, 0.85, 0.75, 0.6, 0.25),
                    (700.0, 0.95, 0.9, 0.8, 0.6), (2000.0, 1.0, 1.0, 1.0, 0.9)]},
    "soft tissue": {"window": 400.0, "level": 40.0,
                    "tf": [(-1024.0, 0, 0, 0, 0), (-150.0, 0.0, 0.0, 0.0, 0.0), (-50.0, 0.75, 0.55, 0.45, 0.03),
                           (60.0, 0.85, 0.45, 0.4, 0.12), (200.0, 1.0, 0.85, 0.75, 0.2),
                           (2000.0, 1.0, 1.0, 1.0, 0.3)]},
    "lung": {"window": 1500.0, "level": -600.0,
             "tf": [(-1024.0, 0, 0, 0, 0), (-950.0, 0.0, 0.0, 0.0, 0.0), (-800.0, 0.55, 0.65, 0.85, 0.08),
                    (-500.0, 0.75, 0.75, 0.9, 0.04), (-300.0, 0.0, 0.0, 0.0, 0.0), (2000.0, 0, 0, 0, 0)]},
}

TF_PRESETS = ("grey", "ct", "bone", "soft-tissue", "lung")


def _canonical(name: str) -> str:
    return name.strip().lower().replace("_", "-").replace(" ", "-")


def tf_preset(name: str, volume=None) -> list[tuple[float, float, float, float, float]]:
    """The points of preset ``name`` (see the module docstring); ``grey`` needs the volume."""
    key = _canonical(name)
    if key == "grey":
        if volume is None:
            raise TagcastError("the grey transfer function is stretched over a volume's values: "
                               "give the volume")
        return transfer_function_for_range(*volume.value_range())
    if key == "ct":
        return ct_transfer_function()
    for preset, spec in CT_PRESETS.items():
        if _canonical(preset) == key:
            return [tuple(float(c) for c in p) for p in spec["tf"]]
    raise TagcastError(f"unknown transfer function {name!r}; use one of {', '.join(TF_PRESETS)} "
                       "or a JSON file {\"points\": [[value, r, g, b, a], …]}")


def load_tf_file(path) -> list[tuple[float, float, float, float, float]]:
    """Read a transfer-function JSON file; any problem is one TagcastError naming the file."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TagcastError(f"{path}: no such transfer-function file") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:
        raise TagcastError(f"{path}: not a readable JSON transfer function "
                           f"({type(err).__name__}: {str(err)[:120]})") from None
    points = doc.get("points") if isinstance(doc, dict) else None
    if not isinstance(points, list):
        raise TagcastError(f"{path}: expected {{\"points\": [[value, r, g, b, a], …]}}")
    try:
        return RenderSettings(transfer_function=points).transfer_function
    except TagcastError as err:
        raise TagcastError(f"{path}: {err}") from None


def save_tf_file(points, path, *, force: bool = False) -> Path:
    """Write ``points`` as a transfer-function JSON file (atomically; ``force`` to overwrite)."""
    from tagcast.atomic import atomic_write_text

    points = RenderSettings(transfer_function=points).transfer_function
    if points is None:
        raise TagcastError("there is no transfer function to save")
    text = json.dumps({"points": [list(p) for p in points]}, indent=1)
    return atomic_write_text(path, text + "\n", force=force)


def tf_arg(text: str, volume=None) -> list[tuple[float, float, float, float, float]]:
    """``--tf``: a preset name, else a JSON file."""
    if Path(text).exists() or text.lower().endswith(".json"):
        return load_tf_file(text)
    return tf_preset(text, volume)
