"""`tagcast view [FILE] [--labels L] [--lut F] [--demo] [--focus V,… [--frame-focus]]` — the
interactive viewer.

With ``--frames N`` it draws N frames and exits (``--screenshot OUT.png`` saves the last one,
``--stats OUT.json`` writes per-frame wall and CPU milliseconds, the level indicator and, when
a brick cache draws, its state as numbers: ``brick_cache``) — for scripts, CI and the
benchmark.  With a display that is the real window; without one the same UI, panel included, is
drawn headless on EGL.  An interactive run without a display says so in one line and exits 2.
"""

from __future__ import annotations

import argparse
import os

from tagcast.errors import TagcastError


def _window(state, size, *, scripted: bool):
    """The real window where a display can be opened; for a scripted run without one, the same
    UI headless on EGL."""
    from tagcast.viewer.window import ViewerWindow, has_display

    if has_display():
        try:
            return ViewerWindow(state, size)
        except TagcastError:
            if not scripted:
                raise
    from tagcast.viewer.headless_ui import HeadlessUI

    return HeadlessUI(state, size)


def register(sub) -> None:
    p = sub.add_parser("view", help="the interactive viewer (the demo when no file is given)",
                       description="Open a volume (and its labels) in the interactive viewer.")
    p.add_argument("file", nargs="?", help="volume: NIfTI, NRRD, DICOM folder, TIFF stack, NumPy; "
                   "or a scene saved by the viewer (NAME.tagcast.json)")
    p.add_argument("--labels", metavar="L", help="label volume on the same grid, or a DICOM SEG "
                   "(its frames placed by position on FILE's grid)")
    p.add_argument("--lut", metavar="F", help="lookup table (tagcast JSON, Slicer .ctbl/.txt, "
                   "ITK-SNAP .label) or a preset: demo, figure17, totalseg")
    p.add_argument("--tf", metavar="PRESET|FILE", help="transfer function of the baseline/context "
                   "rendering: grey, ct, bone, soft-tissue, lung, or a JSON file "
                   '{"points": [[value, r, g, b, a], ...]}')
    p.add_argument("--demo", action="store_true", help="the embedded procedural torso phantom")
    p.add_argument("--demo-size", type=int, default=None, metavar="N",
                   help="voxels per axis of the demo (default: the demo's own)")
    p.add_argument("--size", default="1280x800", metavar="WxH", help="window size (default 1280x800)")
    p.add_argument("--frames", type=int, metavar="N", help="draw N frames and exit")
    p.add_argument("--screenshot", metavar="OUT.png", help="with --frames: save the last frame")
    p.add_argument("--stats", metavar="OUT.json", help="with --frames: per-frame wall/CPU ms, the level indicator and the brick "
                   "cache's state (resident/pending bricks, levels, budget bytes) as JSON")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --screenshot or --stats file")
    p.add_argument("--simulate-drag", action="store_true",
                   help="with --frames: orbit as if the mouse were dragging (benchmarking)")
    p.add_argument("--no-panel", action="store_true", help="start with the panel hidden")
    p.add_argument("--focus", metavar="V,V,…", help="label values or object names to show (e.g. "
                   "kidney_left,kidney_right with --lut totalseg); all others start hidden")
    p.add_argument("--object-mode", action="append", default=[], metavar="V=MODE",
                   help="per-object mode dvr|mip|iso|contour, e.g. 5=iso or liver=iso")
    p.add_argument("--frame-focus", action="store_true",
                   help="start with the camera framing the --focus objects")
    p.add_argument("--gpu-budget", type=float, default=None, metavar="MB",
                   help="GPU texture budget: a multiscale OME-Zarr shows its coarse level at once "
                   "and then the finer bricks the zoom needs (see --brick-cache); other files that "
                   "do not fit are shown at the finest pyramid level that does (default: a share "
                   "of free RAM)")
    p.add_argument("--brick-cache", action=argparse.BooleanOptionalAction, default=True,
                   help="a multiscale OME-Zarr whose full resolution does not fit the budget is "
                   "drawn through a GPU brick cache filled from all its levels, so the level "
                   "follows the zoom (the default); --no-brick-cache refines to the one finest "
                   "level that fits instead (slices and picking then use that level; edits only "
                   "when it is level 0)")
    from tagcast.cli.series_option import add_series_options

    add_series_options(p, image="file", labels="labels", image_name="FILE")
    p.set_defaults(func=run)


def run(args) -> int:
    from tagcast.viewer.window import NO_DISPLAY, has_display

    if args.frames is not None and args.frames < 1:
        raise TagcastError("--frames must be at least 1")
    if (args.screenshot or args.stats or args.simulate_drag) and args.frames is None:
        raise TagcastError("--screenshot, --stats and --simulate-drag need --frames N")
    if args.file and args.demo:
        raise TagcastError("give either FILE or --demo, not both")
    if args.demo_size is not None and not 16 <= args.demo_size <= 512:
        raise TagcastError(f"--demo-size {args.demo_size}: use 16…512 voxels per axis")
    if args.labels and not args.file:
        raise TagcastError("--labels needs a volume FILE")
    if args.frame_focus and args.focus is None:
        raise TagcastError("--frame-focus frames the --focus objects: give --focus too")
    from tagcast.cli.options import (check_json_name, parse_size, refuse_an_image,
                                     refuse_an_input_as_output)

    size = parse_size(args.size, minimum=64)
    from tagcast.atomic import check_writable

    refuse_an_input_as_output((("--screenshot", args.screenshot), ("--stats", args.stats)),
                              (("FILE", args.file), ("--labels", args.labels), ("--lut", args.lut)))
    if args.screenshot and not str(args.screenshot).lower().endswith(".png"):
        # the frame is saved as PNG whatever the name: x.jpg held PNG bytes
        raise TagcastError("--screenshot saves a PNG; give a name ending in .png",
                           path=args.screenshot)
    check_json_name("--stats", args.stats)
    for opt, path in (("--screenshot", args.screenshot), ("--stats", args.stats)):
        if path:  # an existing file only with --force; a folder or read-only place fails now
            check_writable(path, force=args.force, what=f"the {opt} file")
    if args.screenshot and args.stats and \
            os.path.abspath(os.path.expanduser(args.screenshot)) == os.path.abspath(os.path.expanduser(args.stats)):
        raise TagcastError("--screenshot and --stats name the same file; give two names")
    if not has_display() and args.frames is None:
        raise TagcastError(NO_DISPLAY)

    from tagcast.model.lut_files import load_lut_arg
    from tagcast.model.state import RecentFiles, ViewerState
    from tagcast.viewer.actions import render_settings
    from tagcast.viewer.actions import scene as scene_actions

    from tagcast.cli.compile_notice import render_kernels, say_if_compiling

    from tagcast.scene_file import is_scene_name

    with_labels = bool(args.labels) or not args.file or is_scene_name(args.file)   # a scene has some
    say_if_compiling(render_kernels(with_labels), command="view",
                     what="the renderer's", terminal_only=True)   # a first run waits for numba
    state = ViewerState()
    state.gpu_budget_mb = args.gpu_budget   # files opened from the File tab keep to it too
    state.brick_cache = args.brick_cache    # and to --no-brick-cache
    if args.file and is_scene_name(args.file):    # a saved scene: image, labels, seeds, LUT, view
        if args.labels:
            raise TagcastError("a scene brings its own segmentation; give either the scene or "
                               "--labels, not both", path=args.file)
        from tagcast.scene_file import open_scene_file
        from tagcast.viewer.actions.scene_file import show_scene

        opened, scene = open_scene_file(args.file, budget_mb=args.gpu_budget,
                                        brick_cache=args.brick_cache)
        if args.lut:
            scene.lut = load_lut_arg(args.lut, opened.labels)
        show_scene(state, opened, scene)
        vol = opened.volume
        state.recent = RecentFiles().add(args.file)
    elif args.file:
        from tagcast.scene_open import open_scene

        opened = open_scene(args.file, args.labels, budget_mb=args.gpu_budget,
                            brick_cache=args.brick_cache)
        vol = opened.volume
        if args.labels and opened.labels is not None:
            refuse_an_image(opened.labels, args.labels, "--labels", "give the scan as IN and the label file with --labels")
        lut = load_lut_arg(args.lut, opened.labels) if args.lut else None
        scene_actions.show_opened(state, opened, lut)   # as the File tab hands a scene over
        state.status = "; ".join(x for x in (_lut_warning(lut) or opened.note,
                                              _reader_warnings(vol),
                                              _reader_warnings(opened.labels)) if x)
        state.recent = RecentFiles().add(args.file)
    else:
        from tagcast.assets.demo import load_demo

        vol, labels, lut = load_demo(args.demo_size) if args.demo_size else load_demo()
        if args.lut:
            lut = load_lut_arg(args.lut, labels)
        scene_actions.load_scene(state, vol, labels, lut)
        state.status = _lut_warning(lut) or state.status
    _focus(args, state)
    if args.tf:
        from tagcast.model.transfer_functions import tf_arg

        render_settings.set_setting(state, transfer_function=tf_arg(args.tf, vol))
    state.panel_visible = not args.no_panel

    host = _window(state, size, scripted=args.frames is not None)
    host.simulate_drag = args.simulate_drag
    return host.run(args.frames, args.screenshot, args.stats)


def _lut_warning(lut) -> str:
    """What the LUT preset noticed (names that do not fit the labels): written to stderr and
    returned for the status line ('' when nothing)."""
    import sys

    warnings = list(getattr(lut, "warnings", None) or [])
    for warning in warnings:
        sys.stderr.write(f"tagcast: warning: {warning}\n")
    return "; ".join(warnings)


def _reader_warnings(vol) -> str:
    """What the reader noticed about the scan (a slice interpolated over a gap, …): each written
    to stderr as ``tagcast info`` writes it, and returned for the status line ('' when nothing)."""
    import sys

    from tagcast.viewer.actions.scene import reader_warnings

    if vol is None:
        return ""
    for warning in (vol.metadata or {}).get("warnings") or []:
        sys.stderr.write(f"tagcast: warning: {warning}\n")
    return reader_warnings(vol)


def _focus(args, state) -> None:
    """``--focus`` / ``--object-mode`` / ``--frame-focus``, parsed as ``tagcast render`` does."""
    if args.focus is None and not args.object_mode:
        return
    from tagcast.cli.options import (
        frame_on_objects,
        parse_object_modes,
        parse_values,
    )
    from tagcast.model import scene

    focus = parse_values(args.focus, "--focus") if args.focus is not None else None
    scene.apply_focus(state.lut, state.labels, focus, parse_object_modes(args.object_mode), prefix="--")
    if args.frame_focus:
        frame_on_objects(state.camera, state.volume, state.labels,
                         scene.resolve_objects(focus, state.labels, state.lut, "--focus"))
