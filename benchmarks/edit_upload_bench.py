"""Delete, merge and a re-grown preview at N³: what reaches the GPU now vs before, same run.

Each row is one edit on 20 box-shaped objects, followed by its upload to a ``VolumeRenderer``
(headless EGL), timed as CPU seconds of this process (the machine is shared: CPU time is the
steadier figure) with ``ctx.finish()`` inside the timing; "ID bytes" is what went to the ID
texture.

* **delete** object 5 / **merge** 5 and 6: now the gone value keeps its compact ID as an unused
  slot and only the object's box is uploaded; before, the value left the table, every higher
  compact ID moved (a rewrite of the ID array) and the whole ID texture was uploaded — rebuilt
  here with the same calls (``set_values`` + a full ``set_labels``).
* **re-grow**: a new preview that differs from the one shown in one 20³ box; now
  ``grow_preview._show`` writes the box where they differ into the shown labels (region
  upload); before, the result became new labels (``labels_from_array``, a full upload).

    python3 -m benchmarks.edit_upload_bench            # 256³
    python3 -m benchmarks.edit_upload_bench --n 64
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np


def objects(n: int) -> np.ndarray:
    lab = np.zeros((n, n, n), np.uint8)
    step = max(n // 21, 1)
    for k in range(20):
        a = step // 2 + step * k
        lab[a:a + max(step - 2, 1), n // 12:n * 3 // 4, n // 8:n * 7 // 8] = k + 1
    return lab


def timed(ctx, fn, *args) -> float:
    c0 = time.process_time()
    fn(*args)
    ctx.finish()
    return time.process_time() - c0


def setup(ctx, lab):
    from tagcast.model.labels import labels_from_array
    from tagcast.model.volume import Volume
    from tagcast.renderer.renderer import VolumeRenderer

    lv = labels_from_array(lab, affine=np.eye(4), spacing=(1, 1, 1))
    r = VolumeRenderer(ctx)
    r.set_volume(Volume(np.zeros(lab.shape, np.int16), (1, 1, 1), np.eye(4)), lv)
    ctx.finish()
    return lv, r


def delete_edit(way: str, lv, r, gone: int, target: int) -> None:
    """Value ``gone`` becomes compact ID ``target`` (0: deleted), then the upload."""
    from tagcast.model import label_edits as le
    from tagcast.model.labels import set_values

    change = le.relabel(lv.ids, {lv.compact_of(gone): target})
    if way == "now":
        r.set_labels(lv, change.box)
    else:
        set_values(lv, lv.values[lv.values != gone])
        r.set_labels(lv, None)


def row_delete(ctx, lab, merge: bool):
    out = {}
    for way in ("now", "before"):
        lv, r = setup(ctx, lab)
        sent0 = r.upload_counts["ids"]["bytes"]
        target = lv.compact_of(5) if merge else 0
        gone = 6 if merge else 5
        out[way] = (timed(ctx, delete_edit, way, lv, r, gone, target),
                    r.upload_counts["ids"]["bytes"] - sent0)
        r.release()
    return out


def regrow_edit(way: str, st, r, new: np.ndarray, rev: int) -> None:
    """Show ``new`` as the preview (now: in place, its changed box; before: new labels)."""
    from tagcast.model.labels import labels_from_array
    from tagcast.viewer.editor import grow_preview, history

    if way == "now":
        grow_preview._show(st, new)
        for box in history.regions_since(st, rev) or [None]:
            r.set_labels(st.labels, box)
    else:
        r.set_labels(labels_from_array(new, affine=np.eye(4), spacing=(1, 1, 1)), None)


def row_regrow(ctx, lab):
    from tagcast.model.state import ViewerState
    from tagcast.viewer.editor import state as es

    n = lab.shape[0]
    shown = lab.copy()
    new = lab.copy()
    new[n // 2:n // 2 + 20, n // 2:n // 2 + 20, n // 2:n // 2 + 20] = 3
    out = {}
    for way in ("now", "before"):
        lv, r = setup(ctx, shown)
        st = ViewerState()
        st.volume, st.labels = r.volume, lv
        es.editor(st)
        sent0 = r.upload_counts["ids"]["bytes"]
        out[way] = (timed(ctx, regrow_edit, way, st, r, new, st.labels_revision),
                    r.upload_counts["ids"]["bytes"] - sent0)
        r.release()
    return out


def main(argv=None) -> int:
    import moderngl

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=256)
    args = ap.parse_args(argv)
    ctx = moderngl.create_standalone_context(backend="egl")
    lab = objects(args.n)
    rows = {"delete": row_delete(ctx, lab, False), "merge": row_delete(ctx, lab, True),
            "re-grow": row_regrow(ctx, lab)}
    print(f"{args.n}³, 20 objects, uint8 IDs ({lab.nbytes:,} bytes)")
    print(f"{'edit':8} {'now CPU s':>10} {'ID bytes':>12}   {'before CPU s':>12} {'ID bytes':>12}   ratio")
    for name, r in rows.items():
        (c1, b1), (c0, b0) = r["now"], r["before"]
        print(f"{name:8} {c1:10.3f} {b1:12,d}   {c0:12.3f} {b0:12,d}   {c1 / c0:5.2f}")
    ctx.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
