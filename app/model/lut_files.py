"""Lookup-table files: our JSON, 3D Slicer colour tables and ITK-SNAP label descriptions.

Formats
-------
``json``
    Our own format, :meth:`tagcast.model.lut.LookupTable.to_dict` written as JSON (one object per line).
    Carries everything: name, RGBA as floats, visibility, render mode, intensity ramp.
``slicer``
    3D Slicer colour table (``.ctbl``, ``.txt``): ``#`` comment lines, then one line per colour
    ``index name R G B A`` with R, G, B, A in 0–255.  The name is one token (Slicer writes spaces
    as underscores and strips ``'`` ticks around it); A may be missing (then opaque), as Slicer
    accepts.  Index 0 (background) and Slicer's ``(none)`` placeholders are skipped on import.
``itksnap``
    ITK-SNAP label description file: ``IDX -R- -G- -B- -A-- VIS MSH "LABEL"`` with R, G, B in
    0–255, A a float in [0, 1], VIS and MSH 0/1 and the label name in double quotes.  Index 0
    ("Clear Label") is skipped on import.

The external formats carry only name, colour, opacity (and, for ITK-SNAP, visibility): a round
trip through them keeps those, with colours quantised to 1/255.  Label values are the file's own
values (any non-negative integer, so uint16 IDs above 255 work).

``load_lut`` decides the format from the content (a ``{`` means JSON; a numeric second column
means ITK-SNAP; otherwise Slicer), ``save_lut`` from the extension or an explicit ``format``.
Saving is atomic (temporary file in the same folder, then ``os.replace``) and refuses to
overwrite an existing file unless ``force=True``.  Every malformed file raises
:class:`~tagcast.errors.TagcastError` naming the file and the line.
"""

from __future__ import annotations

import json
import os
import math
import re
from pathlib import Path

from tagcast.atomic import atomic_write_text
from tagcast.errors import TagcastError
from tagcast.model.labels import MAX_COMPACT_IDS
from tagcast.model.lut import LookupTable, LutEntry
from tagcast.wording import count

FORMATS = ("json", "slicer", "itksnap")
_EXT_FORMAT = {".json": "json", ".ctbl": "slicer", ".txt": "slicer", ".label": "itksnap",
               ".lbl": "itksnap"}
_MAX_BYTES = 64 * 1024 * 1024
#: the most entries a LUT file may have: one per object a label volume can hold (R16UI IDs).
#: Measured before this limit: a well-formed 10⁶-entry LUT took 11 s and 1 GB to load.
MAX_LUT_ENTRIES = MAX_COMPACT_IDS
_MAX_LABEL = 2 ** 63 - 1  # label files hold at most 64-bit integers
_CONTROL = re.compile(r"[\x00-\x08\x0e-\x1f]")  # control characters other than \t \n \v \f \r
_ITK_LINE = re.compile(r'^\s*(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+"(.*)"\s*$')


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------
def load_lut(path) -> LookupTable:
    """Read a lookup table from our JSON, a Slicer colour table or an ITK-SNAP label file.

    Raises TagcastError (naming the file, and the line where there is one) for a missing,
    empty, binary or malformed file.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.ctbl"
    >>> _ = p.write_text("# Color table file\\n0 Background 0 0 0 0\\n300 liver 255 0 0 255\\n")
    >>> load_lut(p).entry(300).rgba
    (1.0, 0.0, 0.0, 1.0)
    """
    path = Path(path)
    text = _read_text(path)
    fmt = detect_format(text, path)
    _check_entry_count(text, fmt, path)
    if fmt == "json":
        lut = _parse_json(text, path)
    elif fmt == "itksnap":
        lut = _parse_itksnap(text, path)
    else:
        lut = _parse_slicer(text, path)
    big = next((v for v in lut.entries if abs(v) > _MAX_LABEL), None)
    if big is not None:
        raise TagcastError(f"label {str(big)[:40]}{'…' if len(str(big)) > 40 else ''} is outside the "
                           "64-bit range label files can hold", path=path)
    if not lut.name:
        lut.name = path.stem
    return lut


def _check_entry_count(text: str, fmt: str, path: Path) -> None:
    """Refuse, before parsing, a LUT with more entries than :data:`MAX_LUT_ENTRIES` (a count of
    ``"label"`` keys or of data lines — cheap, so a huge file fails in well under a second)."""
    if fmt == "json":
        n = len(re.findall(r'"label"\s*:', text))
    else:
        n = sum(1 for line in _lines(text) if line.strip() and not line.lstrip().startswith("#"))
    if n > MAX_LUT_ENTRIES + 1:  # +1: the background / clear-label row
        raise TagcastError(f"has {n} entries; a LUT may describe at most {MAX_LUT_ENTRIES} objects "
                           "(the most a label volume can hold)", path=path)


def save_lut(lut: LookupTable, path, *, force: bool = False, format: str | None = None) -> Path:
    """Write ``lut`` to ``path`` atomically; the format comes from ``format`` or the extension.

    ``.json`` → our JSON, ``.ctbl``/``.txt`` → Slicer, ``.label``/``.lbl`` → ITK-SNAP (use
    ``format="itksnap"`` for an ITK-SNAP ``.txt``).  Refuses to overwrite an existing file unless
    ``force``.  Returns the path written.
    """
    path = Path(path)
    fmt = format or _EXT_FORMAT.get(path.suffix.lower())
    if fmt not in FORMATS:
        raise TagcastError(f"cannot tell the LUT format from the extension {path.suffix!r}; use .json, "
                           ".ctbl, .txt (Slicer) or .label (ITK-SNAP), or pass a format", path=path)
    if path.is_dir():
        raise TagcastError("is a folder; give a file name for the LUT", path=path)
    if path.exists() and not force:
        raise TagcastError("already exists; refusing to overwrite it (use --force to replace it)", path=path)
    text = {"json": format_json, "slicer": format_slicer, "itksnap": format_itksnap}[fmt](lut)
    atomic_write_text(path, text, force=force)
    return path


def detect_format(text: str, path=None) -> str:
    """``"json"``, ``"itksnap"`` or ``"slicer"`` from the content (the extension breaks no ties
    except that ``.json`` always means JSON)."""
    stripped = text.lstrip()
    if stripped.startswith("{") or (path is not None and Path(path).suffix.lower() == ".json"):
        return "json"
    if "itk-snap label description" in text[:2000].lower():
        return "itksnap"
    for line in _lines(text):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = s.split()
        if '"' in s or (len(fields) >= 7 and all(_is_number(f) for f in fields[:7])):
            return "itksnap"
        if path is not None and Path(path).suffix.lower() in (".label", ".lbl") \
                and len(fields) not in (5, 6):
            return "itksnap"   # neither format's line: the ITK-SNAP name decides what is said
        return "slicer"
    return "slicer"


# ---------------------------------------------------------------------------------------------
# writers
# ---------------------------------------------------------------------------------------------
def format_json(lut: LookupTable) -> str:
    """Our JSON, one object per line (diff-friendly)."""
    d = lut.to_dict()
    head = {k: v for k, v in d.items() if k != "objects"}
    body = ",\n".join("  " + json.dumps(o, ensure_ascii=False) for o in d["objects"])
    return json.dumps(head, ensure_ascii=False)[:-1] + ', "objects": [\n' + body + ("\n" if body else "") + "]}\n"


def format_slicer(lut: LookupTable) -> str:
    """A 3D Slicer colour table (``index name R G B A``, 0–255; spaces in names become ``_``)."""
    entries = sorted(lut.entries.values(), key=lambda e: e.value)
    _check_exportable(entries, "Slicer")
    lines = ["# Color table file written by tagcast" + (f": {_one_line(lut.name)}" if lut.name else ""),
             f"# {len(entries) + 1} values", "0 Background 0 0 0 0"]
    for e in entries:
        name = "_".join(e.name.replace("'", "").split()) or f"label_{e.value}"
        r, g, b, a = (_to_byte(c) for c in e.rgba)
        lines.append(f"{e.value} {name} {r} {g} {b} {a}")
    return "\n".join(lines) + "\n"


def format_itksnap(lut: LookupTable) -> str:
    """An ITK-SNAP label description file (alpha as a float, visibility from ``visible``)."""
    entries = sorted(lut.entries.values(), key=lambda e: e.value)
    _check_exportable(entries, "ITK-SNAP")
    lines = ["################################################",
             "# ITK-SnAP Label Description File (written by tagcast)",
             "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL",
             "################################################",
             '    0     0    0    0        0  0  0    "Clear Label"']
    for e in entries:
        r, g, b = (_to_byte(c) for c in e.rgba[:3])
        name = _one_line(e.name).replace('"', "'")
        vis = int(e.visible)
        lines.append(f"{e.value:5d} {r:5d} {g:4d} {b:4d} {_fmt_alpha(e.rgba[3]):>8} {vis:2d} {vis:2d}    \"{name}\"")
    return "\n".join(lines) + "\n"


def _check_exportable(entries, what: str) -> None:
    neg = [e.value for e in entries if e.value <= 0]
    if neg:
        raise TagcastError(f"{what} colour tables need label values ≥ 1; this LUT has {neg[0]}")


def _to_byte(c: float) -> int:
    return int(round(float(c) * 255.0))


def _fmt_alpha(a: float) -> str:
    text = f"{a:.6f}".rstrip("0").rstrip(".")
    return text or "0"


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


# ---------------------------------------------------------------------------------------------
# readers
# ---------------------------------------------------------------------------------------------
def _read_text(path: Path) -> str:
    if not path.exists():
        raise TagcastError("no such file", path=path)
    if path.is_dir():
        raise TagcastError("is a folder, not a LUT file", path=path)
    try:
        size = path.stat().st_size
        if size > _MAX_BYTES:
            raise TagcastError(f"is {size // (1024 * 1024)} MiB; that is not a LUT file", path=path)
        raw = path.read_bytes()
    except OSError as err:
        raise TagcastError(f"cannot read: {err.strerror or err}", path=path) from None
    if not raw.strip():
        raise TagcastError("is empty; expected a LUT (our JSON, a Slicer .ctbl or an ITK-SNAP label file)",
                           path=path)
    if b"\x00" in raw:
        raise TagcastError("is binary, not a text LUT file", path=path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise TagcastError(f"line {line}: not UTF-8 text (binary data?), not a LUT file", path=path) from None
    m = _CONTROL.search(text)  # a regex, not a Python loop: 20 MB of LUT took seconds
    bad = m.start() if m else None
    if bad is not None:
        raise TagcastError(f"line {text.count(chr(10), 0, bad) + 1}: control characters; "
                           "this looks like binary data, not a LUT file", path=path)
    return text


def _parse_json(text: str, path: Path) -> LookupTable:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        # json's messages end in " at" before a position it prints apart ("Invalid control
        # character at"): the line and column say where
        what = err.msg[:-3] if err.msg.endswith(" at") else err.msg
        raise TagcastError(f"line {err.lineno}: invalid JSON at column {err.colno} ({what})",
                           path=path) from None
    except RecursionError:
        raise TagcastError("line 1: JSON nested too deeply", path=path) from None
    except ValueError:  # json refuses integers of more than 4300 digits with a plain ValueError
        raise TagcastError("a number in the file has thousands of digits; label values must be "
                           f"integers of at most {len(str(_MAX_LABEL))} digits", path=path) from None
    try:
        return LookupTable.from_dict(data)
    except TagcastError as err:
        msg = str(err)
        m = re.search(r"object #(\d+)", msg)
        line = _json_object_line(text, int(m.group(1))) if m else None
        prefix = f"line {line}: " if line else ""
        raise TagcastError(prefix + msg, path=path) from None


def _json_object_line(text: str, k: int) -> int | None:
    """Line of the k-th ``"label":`` key, i.e. of object #k in files we (or people) write."""
    hits = [m.start() for m in re.finditer(r'"label"\s*:', text)]
    if 1 <= k <= len(hits):
        return text.count("\n", 0, hits[k - 1]) + 1
    return None


def _content_lines(text: str):
    """(line number, stripped line) of the lines that are neither blank nor a '#' comment —
    what both text formats (Slicer, ITK-SNAP) parse."""
    for n, line in enumerate(_lines(text), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            yield n, s


def _parse_slicer(text: str, path: Path) -> LookupTable:
    lut = LookupTable()
    seen: dict[int, int] = {}
    for n, s in _content_lines(text):
        fields = s.split()
        if len(fields) < 5:
            raise TagcastError(f"line {n}: expected 'index name R G B A' (Slicer colour table), "
                               f"got {count(len(fields), 'column')}", path=path)
        if len(fields) > 6:
            raise TagcastError(f"line {n}: expected 'index name R G B A', got {len(fields)} columns "
                               "(names must not contain spaces; Slicer writes them as '_')", path=path)
        value = _parse_index(fields[0], n, path)
        name = fields[1].strip("'") or f"label_{value}"
        channels = [_parse_byte(f, n, path, what) for f, what in zip(fields[2:], "RGBA")]
        if len(channels) == 3:
            channels.append(255.0)  # Slicer accepts a missing alpha column: opaque
        if value == 0 or (name == "(none)" and channels[3] == 0):
            continue  # background / Slicer's placeholder for unused indices
        _no_duplicate(seen, value, n, path)
        lut.entries[value] = LutEntry(value, name, tuple(c / 255.0 for c in channels))
    if not lut.entries:
        raise TagcastError("no colour entries (only comments, background or placeholders)", path=path)
    return lut


def _parse_itksnap(text: str, path: Path) -> LookupTable:
    lut = LookupTable()
    seen: dict[int, int] = {}
    for n, s in _content_lines(text):
        m = _ITK_LINE.match(s)
        if m is None:
            cols = len(s.split())
            what = "no quoted label name" if '"' not in s else count(cols, "column")
            raise TagcastError(f"line {n}: expected 'IDX R G B A VIS MSH \"LABEL\"' (ITK-SNAP label "
                               f"description), {what}", path=path)
        idx, r, g, b, a, vis, msh, name = m.groups()
        value = _parse_index(idx, n, path)
        rgb = [_parse_byte(f, n, path, w) / 255.0 for f, w in zip((r, g, b), "RGB")]
        alpha = _parse_float(a, n, path, "A")
        if not 0.0 <= alpha <= 1.0:
            raise TagcastError(f"line {n}: opacity A must be in [0, 1], got {a}", path=path)
        visible = _parse_flag(vis, n, path, "VIS")
        _parse_flag(msh, n, path, "MSH")
        if value == 0:
            continue  # "Clear Label"
        _no_duplicate(seen, value, n, path)
        lut.entries[value] = LutEntry(value, name, (*rgb, alpha), visible)
    if not lut.entries:
        raise TagcastError("no label entries (only comments or the clear label)", path=path)
    return lut


def _no_duplicate(seen: dict[int, int], value: int, n: int, path: Path) -> None:
    if value in seen:
        raise TagcastError(f"line {n}: label {value} already defined on line {seen[value]}", path=path)
    seen[value] = n


def _parse_index(field: str, n: int, path: Path) -> int:
    if not re.fullmatch(r"\+?\d+", field):
        raise TagcastError(f"line {n}: label index must be a non-negative integer, got {field[:40]!r}",
                           path=path)
    if len(field.lstrip("+").lstrip("0")) > 10:  # before int(): 5,000 digits would raise ValueError
        raise TagcastError(f"line {n}: label index {field[:40]}… is too large", path=path)
    value = int(field)
    if value > 2 ** 31 - 1:
        raise TagcastError(f"line {n}: label index {field[:40]} is too large", path=path)
    return value


def _parse_float(field: str, n: int, path: Path, what: str) -> float:
    try:
        v = float(field)
    except ValueError:
        raise TagcastError(f"line {n}: {what} must be a number, got {field[:40]!r}", path=path) from None
    if not math.isfinite(v):
        raise TagcastError(f"line {n}: {what} must be a finite number, got {field[:40]!r}", path=path)
    return v


def _parse_byte(field: str, n: int, path: Path, what: str) -> float:
    v = _parse_float(field, n, path, what)
    if not 0.0 <= v <= 255.0:
        raise TagcastError(f"line {n}: {what} must be in 0..255, got {field[:40]}", path=path)
    return v


def _parse_flag(field: str, n: int, path: Path, what: str) -> bool:
    if field not in ("0", "1"):
        raise TagcastError(f"line {n}: {what} must be 0 or 1, got {field[:40]!r}", path=path)
    return field == "1"


def _lines(text: str) -> list[str]:
    """Lines split on \\n, \\r\\n or \\r only, so numbers agree with what an editor shows."""
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _is_number(field: str) -> bool:
    try:
        float(field)
        return True
    except ValueError:
        return False


# ---------------------------------------------------------------------------------------------
# built-in presets (`--lut demo|figure17|totalseg` on every command, and the panel's buttons)
LUT_PRESETS = ("demo", "figure17", "totalseg")


def preset_lut(name: str, values=None) -> LookupTable:
    """A built-in LUT: ``demo`` (the phantom's organs), ``figure17`` (the paper's Fig. 17 table),
    ``totalseg`` (TotalSegmentator class names and anatomical colours).

    ``values``: label values to limit the preset to, or the LabelVolume itself: then ``totalseg``
    picks TotalSegmentator's CT or MR name table by what fits the labels, and ``lut.warnings``
    says when neither does."""
    from tagcast.model import lut_presets

    if name == "demo":
        return lut_presets.demo_lut()
    if name == "figure17":
        return lut_presets.figure17_lut()
    if name == "totalseg":
        if hasattr(values, "ids"):
            return lut_presets.totalseg_lut_for(values)
        return lut_presets.totalseg_lut(values)
    raise TagcastError(f"unknown LUT preset {name!r}; use one of {', '.join(LUT_PRESETS)} or a LUT file")


def load_lut_arg(arg: str, values=None) -> LookupTable:
    """``--lut`` on the command line: a preset name (demo, figure17, totalseg) or a LUT file;
    ``values`` as for :func:`preset_lut` (pass the LabelVolume so ``totalseg`` fits it)."""
    if arg in LUT_PRESETS and not os.path.exists(arg):
        return preset_lut(arg, values)
    if not os.path.lexists(arg):
        raise TagcastError("no such LUT file or preset; give a LUT file (.json, .ctbl, .txt, "
                           f".label) or a preset: {', '.join(LUT_PRESETS)}", path=arg)
    return load_lut(arg)
