"""Opening a big OME-Zarr from the viewer's File tab: the coarse-first path beside the old one,
measured in the same run.

Each row runs in a child process on the headless UI (EGL) that first shows the small synthetic
scene, then opens the file; peak RSS is that child's ``ru_maxrss`` (``os.wait4``), CPU its
user + system seconds.

* reference — what the File tab did before: ``load_volume(FILE)`` whole (level 0) and the first
  frame at full resolution (no labels: the old Open volume read none);
* File tab — ``FileTab.open`` with the default GPU budget: the read in the background (the frame
  loop keeps drawing), the coarse level shown, then frames until the refinement has reached the
  finest level that fits (its own labels too, as ``tagcast view FILE``).

    python3 -m benchmarks.open_big_bench --zarr /tmp/tagcast_bigvol/ct_1620x1161x1063.ome.zarr
    python3 -m benchmarks.open_big_bench --quick        # a generated 96×80×64 OME-Zarr (smoke run)

The big OME-Zarr files are the ones ``python3 -m benchmarks.bigvolume_bench --sizes 1 4`` leaves
in its ``--folder``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from benchmarks.bigvolume_bench import _headless_env, measure

_CHILD = r"""
import json, sys, time
from tagcast.model.state import ViewerState
from tagcast.viewer.actions import scene as scene_actions
from tagcast.viewer.headless_ui import HeadlessUI
from tests.viewer.test_actions import synthetic_scene

mode, path = sys.argv[1], sys.argv[2]
st = ViewerState()
scene_actions.load_scene(st, *synthetic_scene())
ui = HeadlessUI(st, (960, 640))
ui.frame()
out = {}
t0 = time.monotonic()
if mode == "reference":
    from tagcast.io import load_volume

    scene_actions.load_scene(st, load_volume(path))
    ui.frame()
    out["first_frame_s"] = round(time.monotonic() - t0, 2)
else:
    tab = ui.frame_ui.panel.tabs["File"]
    tab.open(st, "volume", path)
    frames_while_reading = 0
    while tab.job is not None:
        ui.frame()
        frames_while_reading += 1
    ui.frame()
    out.update(first_frame_s=round(time.monotonic() - t0, 2), frames_while_reading=frames_while_reading,
               first_shape=list(st.volume.data.shape), first_indicator=ui.frame_ui.refinement_text)
    ref, n, longest = ui.frame_ui.refinement, 0, 0.0
    while ref is not None and ref.active and time.monotonic() - t0 < 600:
        f0 = time.monotonic()
        ui.frame()
        longest, n = max(longest, time.monotonic() - f0), n + 1
    ui.frame()
    out.update(refined_s=round(time.monotonic() - t0, 2), refine_frames=n,
               longest_frame_s=round(longest, 2), indicator=ui.frame_ui.refinement_text,
               error=st.error)
out.update(shape=list(st.volume.data.shape), labels=st.labels is not None and st.labels.ids.shape == st.volume.data.shape,
           gpu_mb=round(ui.frame_ui.renderer.textures.gpu_bytes() / 2 ** 20, 1))
ui.release()
print(json.dumps(out))
"""


def _quick_zarr(folder: Path) -> Path:
    """A small three-level OME-Zarr with labels (the viewer tests' scene)."""
    from tests.viewer.test_refine_viewer import _write

    return _write(folder / "quick.ome.zarr")


def run_row(mode: str, path: Path) -> dict:
    """One child: wall, CPU, peak RSS and its own figures (JSON on its last stdout line)."""
    repo = Path(__file__).resolve().parent.parent
    env = dict(_headless_env(), PYTHONPATH=str(repo))
    r = measure([sys.executable, "-c", _CHILD, mode, str(path)], env=env)
    if r["rc"] != 0:
        raise SystemExit(f"open_big_bench: error: the {mode} row failed:\n{r['stderr']}")
    r["own"] = json.loads(r["stdout"].strip().splitlines()[-1])
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--zarr", type=Path, help="the OME-Zarr image to open")
    ap.add_argument("--quick", action="store_true", help="a small generated OME-Zarr instead")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    if (args.zarr is None) == (not args.quick):
        ap.error("give --zarr PATH or --quick")
    with tempfile.TemporaryDirectory() as tmp:
        path = _quick_zarr(Path(tmp)) if args.quick else args.zarr
        if not path.is_dir():
            ap.error(f"{path}: no such OME-Zarr folder (python3 -m benchmarks.bigvolume_bench makes them)")
        rows = {"reference: load_volume whole, full-resolution frame": run_row("reference", path),
                "File tab: coarse first, refined within the default budget": run_row("file-tab", path)}
    print(f"{path.name}")
    print(f"{'row':58} {'wall s':>7} {'CPU s':>6} {'peak MB':>8} {'1st frame s':>11} {'GPU MB':>7}")
    for name, r in rows.items():
        own = r["own"]
        print(f"{name:58} {r['wall_s']:7.2f} {r['cpu_s']:6.2f} {r['peak_rss_mb']:8.0f} "
              f"{own['first_frame_s']:11.2f} {own['gpu_mb']:7.1f}")
    ref, new = rows.values()
    own = new["own"]
    print(f"File tab / reference: first frame {own['first_frame_s'] / ref['own']['first_frame_s']:.2f}×, "
          f"CPU {new['cpu_s'] / ref['cpu_s']:.2f}×, peak RSS {new['peak_rss_mb'] / ref['peak_rss_mb']:.2f}×")
    print(f"File tab: first shown {'×'.join(map(str, own['first_shape']))} ({own['first_indicator']}), "
          f"{own['frames_while_reading']} frames drawn while reading; refined to "
          f"{'×'.join(map(str, own['shape']))} at {own['refined_s']} s ({own['indicator']}), "
          f"{own['refine_frames']} frames, longest {own['longest_frame_s']} s; labels {own['labels']}; "
          f"error {own['error']}")
    if args.json:
        args.json.write_text(json.dumps({k: {**v, "stdout": None} for k, v in rows.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
