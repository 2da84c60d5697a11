"""The Segment editor: one module per effect on a shared base (:mod:`.effect`).

Bottom to top: :mod:`.state` (the editor's state, the seed layer, the label table it edits),
:mod:`.history` (undo steps of a box, region uploads), :mod:`.effect` (the base) and
:mod:`.brush` (strokes), the effects :mod:`.paint` (paint, erase), :mod:`.seeds` (with the grow
preview, :mod:`.grow_preview`) and :mod:`.islands`, :mod:`.objects` (create, delete, merge),
:mod:`.tools` (the Tool → effect table), then :mod:`.mouse` and :mod:`.seeds3d` for the views.
Callers import the submodule they use; this package re-exports nothing.
"""
