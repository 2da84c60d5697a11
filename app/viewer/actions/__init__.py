"""Every user action of the viewer, as a function on a :class:`~tagcast.model.state.ViewerState`.

The panel turns widget changes into calls of these functions, the window turns mouse and keys
into them, and the tests call them directly — so what a test does is what a click does.
No GL, no ImGui.  Functions that can fail on user input (files) raise
:class:`~tagcast.errors.TagcastError`; the UI wrapper :func:`.popup.report` turns them into
``state.error`` (the error popup) instead of crashing.

One module per section of the panel; callers import the submodule (this package re-exports
nothing): :mod:`.scene` (open a scene, replace the labels), :mod:`.lut` (table edits),
:mod:`.selection`, :mod:`.undo`, :mod:`.files` (LUT files, saving, a dropped path),
:mod:`.camera`, :mod:`.render_settings` (and the transfer-function editor), :mod:`.slices`
(the slice views, picking), :mod:`.keys`; :mod:`.popup` and :mod:`.checks` are shared by them.
Opening a file from the panel goes through :mod:`tagcast.viewer.loading` (a background job).
"""
