"""The lookup-table model: per object (file label value) a name, RGBA, visibility and render mode.

Pure numpy, no GL.  The renderer turns it into textures with :meth:`LookupTable.rgba_array`,
:meth:`LookupTable.focus_array` and :meth:`LookupTable.mode_array`, which are indexed by
*compact* ID (see :mod:`tagcast.model.labels`): row ``c`` describes file value ``values[c]``.  The view
compares these arrays with what it uploaded last and re-uploads only what changed, so the model
needs no event system; ``revision`` increases on every edit for cheap "did anything change" checks.

An object is *in focus* when it is visible and its alpha is above zero.  Unfocused objects are
treated as anonymous (ID 0) by the shader before interpolation.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np

from tagcast.errors import TagcastError
from tagcast.model.distinct_colour import golden_angle_colour, new_row_colours

OBJECT_MODES = ("dvr", "mip", "iso", "contour")
MODE_CODES = {m: i for i, m in enumerate(OBJECT_MODES)}


@dataclass
class LutEntry:
    """One object's appearance.  ``rgba`` components are floats in [0, 1].

    ``ramp`` optionally modulates the object's colour by intensity (Hadwiger-style per-object
    transfer function): ``(low, high)`` in data units; below ``low`` the colour is dark/transparent,
    above ``high`` full.  ``None`` keeps the paper's flat per-ID colour.
    """

    value: int
    name: str = ""
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    visible: bool = True
    mode: str = "dvr"
    ramp: tuple[float, float] | None = None

    def __post_init__(self):
        self.value = int(self.value)
        self.rgba = _check_rgba(self.rgba, self.value)
        if self.mode not in OBJECT_MODES:
            raise TagcastError(f"object {self.value}: unknown mode {self.mode!r}; "
                               f"use one of {', '.join(OBJECT_MODES)}")
        if self.ramp is not None:
            lo, hi = (float(v) for v in self.ramp)
            if not hi > lo:
                raise TagcastError(f"object {self.value}: ramp high ({hi}) must exceed low ({lo})")
            self.ramp = (lo, hi)

    @property
    def in_focus(self) -> bool:
        return self.visible and self.rgba[3] > 0.0


def _check_rgba(rgba, value) -> tuple[float, float, float, float]:
    vals = tuple(float(v) for v in rgba)
    if len(vals) == 3:
        vals = vals + (1.0,)
    if len(vals) != 4 or not all(np.isfinite(vals)) or not all(0.0 <= v <= 1.0 for v in vals):
        raise TagcastError(f"object {value}: colour must be 3 or 4 numbers in [0, 1], got {rgba!r}")
    return vals  # type: ignore[return-value]


def default_colour(value: int) -> tuple[float, float, float, float]:
    """A deterministic, well-spread colour for a label value (golden-angle hue walk)."""
    return golden_angle_colour(value)


@dataclass
class LookupTable:
    """Per-object appearance keyed by file label value.  Value 0 is the anonymous context."""

    entries: dict[int, LutEntry] = field(default_factory=dict)
    name: str = ""
    revision: int = 0
    #: what the table's maker noticed (a preset whose names do not fit the labels); not saved
    warnings: list[str] = field(default_factory=list)

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def for_values(cls, values, names: dict[int, str] | None = None) -> "LookupTable":
        """A table with a default colour for each label value (0 excluded)."""
        names = names or {}
        lut = cls()
        for v in values:
            v = int(v)
            if v == 0:
                continue
            lut.entries[v] = LutEntry(v, names.get(v, f"label {v}"), default_colour(v))
        return lut

    @classmethod
    def for_labels(cls, labels) -> "LookupTable":
        """The table for a :class:`~tagcast.model.labels.LabelVolume`: the names and colours its
        file carried (``labels.metadata["lut"]``: a ``.seg.nrrd``, a mask folder), and a default
        entry for every other label value.  An explicit ``--lut`` replaces this table."""
        own = labels.metadata.get("lut")
        lut = own.copy() if isinstance(own, LookupTable) else cls()
        lut.add_missing(labels.values)
        return lut

    def add_missing(self, values, background=(0.0, 0.0, 0.0)) -> list[int]:
        """Store a row ('label V') for every value of ``values`` (0 skipped) the table lacks;
        the values added, in order (the caller bumps :attr:`revision` if the table is shown).
        Colours: when the table has a row for none of ``values`` (labels from a file without
        colours), :meth:`for_values`' golden-angle ones; else the new-row rule of
        :func:`tagcast.model.distinct_colour.new_row_colours` — the same rule as the viewer's
        New object, so a value a LUT file does not name is told apart from the ones it does."""
        wanted = sorted({int(v) for v in np.asarray(values).ravel().tolist()} - {0})
        missing = [v for v in wanted if v not in self.entries]
        if not missing:
            return []
        if len(missing) == len(wanted):
            self.entries.update(LookupTable.for_values(missing).entries)
        else:
            for v, rgba in new_row_colours(self, wanted, background).items():
                self.entries[v] = LutEntry(v, f"label {v}", rgba)
        return missing

    def copy(self) -> "LookupTable":
        return copy.deepcopy(self)

    # ---- edits (each bumps revision) ------------------------------------------------------
    def entry(self, value: int) -> LutEntry:
        try:
            return self.entries[int(value)]
        except KeyError:
            raise TagcastError(f"no object with label {value} in the lookup table") from None

    def update(self, value: int, **changes) -> None:
        """Change fields of one entry (name, rgba, visible, mode, ramp); validates."""
        e = self.entry(value)
        self.entries[int(value)] = replace(e, **changes)
        self.revision += 1

    def set_entry(self, entry: LutEntry) -> None:
        self.entries[entry.value] = entry
        self.revision += 1

    def apply_entries(self, entries: dict) -> None:
        """Put ``{value: LutEntry or None}`` into the table (a copy of each entry; None removes
        the value's row) and bump the revision once — how undo, redo and LUT edits change it."""
        if not entries:
            return
        for v, e in entries.items():
            if e is None:
                self.entries.pop(v, None)
            else:
                self.entries[v] = replace(e)
        self.revision += 1

    def set_focus(self, values) -> None:
        """Make exactly ``values`` visible; all other entries hidden."""
        keep = {int(v) for v in values}
        for v, e in self.entries.items():
            e.visible = v in keep
        self.revision += 1

    # ---- views for the GPU (indexed by compact ID) ---------------------------------------
    def _rows(self, values: np.ndarray):
        for v in np.asarray(values).tolist():
            yield self.entries.get(int(v))

    def rgba_array(self, values: np.ndarray, background=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(N, 4) float32 RGBA per compact ID; row 0 is transparent, a value without a row has
        the colour its row will get (:func:`tagcast.model.distinct_colour.new_row_colours`
        beside the table's other ``values``, as ``ViewerState.entry`` shows it)."""
        out = np.zeros((len(values), 4), np.float32)
        new = None
        for i, e in enumerate(self._rows(values)):
            if i == 0:
                continue
            if e is None and new is None:
                new = new_row_colours(self, values, background)
            out[i] = e.rgba if e is not None else new[int(values[i])]
        return out

    def focus_array(self, values: np.ndarray) -> np.ndarray:
        """(N,) bool: compact ID in focus (visible and alpha > 0).  ID 0 never is."""
        out = np.zeros(len(values), bool)
        for i, e in enumerate(self._rows(values)):
            if i:
                out[i] = True if e is None else e.in_focus
        return out

    def mode_array(self, values: np.ndarray) -> np.ndarray:
        """(N,) uint8 mode code (index into OBJECT_MODES) per compact ID."""
        out = np.zeros(len(values), np.uint8)
        for i, e in enumerate(self._rows(values)):
            if e is not None:
                out[i] = MODE_CODES[e.mode]
        return out

    def ramp_array(self, values: np.ndarray) -> np.ndarray:
        """(N, 2) float32 (low, high) per compact ID; (0, 0) means no ramp (flat colour)."""
        out = np.zeros((len(values), 2), np.float32)
        for i, e in enumerate(self._rows(values)):
            if e is not None and e.ramp is not None:
                out[i] = e.ramp
        return out

    # ---- plain data (our JSON format lives in app.lut_files) -----------------------------
    def to_dict(self) -> dict:
        return {
            "format": "tagcast-lut",
            "version": 1,
            "name": self.name,
            "objects": [
                {"label": e.value, "name": e.name, "rgba": list(e.rgba), "visible": e.visible,
                 "mode": e.mode, **({"ramp": list(e.ramp)} if e.ramp else {})}
                for e in sorted(self.entries.values(), key=lambda e: e.value)
            ],
        }

    @classmethod
    def from_dict(cls, data: dict) -> "LookupTable":
        """Build a table from :meth:`to_dict` output; every malformed field is a TagcastError.

        Errors name the offending object by its position (``object #3``) and label; duplicate
        labels are refused rather than silently merged.
        """
        if not isinstance(data, dict) or data.get("format") != "tagcast-lut":
            raise TagcastError("not a tagcast LUT (expected an object with \"format\": \"tagcast-lut\")")
        lut = cls(name=str(data.get("name", "")))
        objs = data.get("objects")
        if not isinstance(objs, list):
            raise TagcastError("tagcast LUT: \"objects\" must be a list")
        for k, o in enumerate(objs, start=1):
            entry = _entry_from_dict(o, k)
            if entry.value in lut.entries:
                raise TagcastError(f"tagcast LUT: object #{k}: label {entry.value} appears twice")
            lut.entries[entry.value] = entry
        return lut


def _entry_from_dict(o, k: int) -> LutEntry:
    """One ``objects`` item of our JSON format → LutEntry (``k`` is its 1-based position)."""
    where = f"tagcast LUT: object #{k}"
    if not isinstance(o, dict) or "label" not in o or "rgba" not in o:
        raise TagcastError(f"{where}: each object needs \"label\" and \"rgba\", got {_short(o)}")
    label = _as_label(o["label"])
    if label is None:
        raise TagcastError(f"{where}: label must be an integer, got {_short(o['label'])}")
    where = f"{where} (label {label})"
    rgba = o["rgba"]
    if not isinstance(rgba, list) or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                             for c in rgba):
        raise TagcastError(f"{where}: rgba must be a list of 3 or 4 numbers in [0, 1], got {_short(rgba)}")
    name = o.get("name", f"label {label}")
    if not isinstance(name, str):
        raise TagcastError(f"{where}: name must be a string, got {_short(name)}")
    visible = o.get("visible", True)
    if not isinstance(visible, bool):
        raise TagcastError(f"{where}: visible must be true or false, got {_short(visible)}")
    mode = o.get("mode", "dvr")
    if not isinstance(mode, str):
        raise TagcastError(f"{where}: mode must be a string, got {_short(mode)}")
    ramp = o.get("ramp")
    if ramp is not None and (not isinstance(ramp, list) or len(ramp) != 2 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in ramp)):
        raise TagcastError(f"{where}: ramp must be [low, high] numbers, got {_short(ramp)}")
    try:
        return LutEntry(label, name, tuple(rgba), visible, mode, tuple(ramp) if ramp else None)
    except TagcastError as err:
        raise TagcastError(f"{where}: {err}") from None


def _as_label(v) -> int | None:
    """An integer label from an int, an integral float or a decimal string; None otherwise."""
    if isinstance(v, bool):
        return None
    if isinstance(v, int):
        return v
    if isinstance(v, float):
        return int(v) if np.isfinite(v) and v == int(v) else None
    if isinstance(v, str):
        try:
            return int(v.strip())
        except ValueError:
            return None
    return None


def _short(obj, n: int = 60) -> str:
    text = repr(obj)
    return text if len(text) <= n else text[: n - 1] + "…"
