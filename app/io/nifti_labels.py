"""The label table a NIfTI label file may carry in its header (no voxels are read).

TotalSegmentator (``add_label_map_to_nifti``) and Connectome Workbench store the names of a label
map's values as a CIFTI/Caret XML extension::

    <CaretExtension> … <LabelTable><Label Key="5" Red=… ><![CDATA[liver]]></Label> …

:func:`label_names` returns those names (value → name), so a label file can say which name table
(TotalSegmentator's CT or MR task) its numbering follows.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

_LABEL_TABLE = re.compile(rb"<LabelTable>.*?</LabelTable>", re.S)


def label_names(path) -> dict[int, str]:
    """Value → name from a NIfTI file's Caret label-table extension; ``{}`` when the file is not
    NIfTI, has no such extension, or the extension cannot be parsed (names are a hint only)."""
    import nibabel as nib

    from tagcast.io.nifti import is_nifti_name

    if path is None or not is_nifti_name(path) or not Path(path).is_file():
        return {}
    try:
        header = nib.load(str(path)).header      # the header and extensions only
        blobs = [bytes(ext.get_content()) for ext in header.extensions]
    except Exception:                              # noqa: BLE001 - a hint, never an error
        return {}
    names: dict[int, str] = {}
    for blob in blobs:
        for table in _LABEL_TABLE.findall(blob):
            try:
                root = ET.fromstring(table)
            except ET.ParseError:
                continue
            for label in root.iter("Label"):
                key, text = label.get("Key"), (label.text or "").strip()
                if key is not None and len(key) < 20 and key.lstrip("-").isdigit() and text:
                    names[int(key)] = text
    return names
