"""``"adaptive-lone"``: the ``"adaptive"`` grow, 6-connected where one object is seeded alone.

Where the correction rounds of issue 18's benchmark lower the mean Dice (docs/grow.md, "Drops
from a lone object's flood"): on the 23 cases seen before the fifth held-out group, 13 of the
default's 19 drops are on the five cases with one object against the background, and every one
of them is the flood itself — a disc's seeds with the costs frozen take voxels of the other
side (``benchmarks.grow_drops``: the refit term is 0 there).  With a single object the models
weigh nothing (:mod:`.grow_models`: the background has no model, and an object's margin is
against the *other* objects, so it is 0 everywhere); the front is the relief's minimax flood
with the |ΔI| path to break ties, and nothing but the relief stops a disc's front.  On those
cases a 6-connected front dropped in 9 rounds instead of 13 (18 neighbours: 10), with the
mean after 5 rounds 0.795 → 0.805 and round 0 unchanged; on the cases with several objects 26
neighbours stay better (docs/grow.md), so only the lone object changes.

The rule is a function of the seeds alone: the number of object values among them (the
background value excluded, ``model_only`` objects counted — their seeds fit models, so the
margin is no longer 0).  One value: the front is 6-connected; more: the default
:data:`.grow.CONNECTIVITY`.  Each grow is the ``"adaptive"`` grow with that neighbourhood,
voxel for voxel; a grow whose rule differs from the last one restarts the front (a continued
front keeps its neighbourhood), so after ``reset_front()`` it is what a fresh grower gives.
"""

from __future__ import annotations

from .grow_delegate import DelegatingGrow

BASE = "adaptive"
LONE_CONNECTIVITY = 6     # the neighbours of a lone object's front (measured: docs/grow.md)


def lone_object(values, background) -> bool:
    """Whether the seed ``values`` (the non-zero seed values, background included) hold one
    object value alone — the case where no object model weighs anything."""
    return len([v for v in values if background is None or int(v) != int(background)]) == 1


class LoneGrow(DelegatingGrow):
    """The ``"adaptive-lone"`` grow body: one ``"adaptive"`` grower on the image whose front's
    neighbourhood follows :func:`lone_object` for each grow.

    ``grower_class`` is :class:`.grow.SeedGrower` (passed in: this module does not import
    :mod:`.grow`); ``options`` are the adaptive options it reads (``relief_sigma``,
    ``relief_floor``, ``seed_relief``; None ones left out)."""

    base_method = BASE
    own_options = ("connectivity",)   # this method sets it (refused as an option)

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        super().__init__(grower_class, image, spacing=spacing, mask=mask, options=options)
        self.many_connectivity = self.base.connectivity

    @property
    def connectivity(self):
        """The neighbourhood the last (or next) grow's front uses."""
        return self.base.connectivity

    def grow(self, seeds, values, existing, *, background=None, labels=None, overwrite=False,
             progress=None, cancel=None, model_only=(), barrier=None):
        """The adaptive grow of ``seeds`` with the neighbourhood of :func:`lone_object`
        (``values`` and ``existing`` as :meth:`.grow.SeedGrower.grow` checked them; the other
        arguments are its own)."""
        want = LONE_CONNECTIVITY if lone_object(values, background) else self.many_connectivity
        if want != self.base.connectivity:
            self.base.connectivity = want
            self.base.reset_front()   # a continued front keeps the neighbourhood it began with
        return self.base.grow(seeds, background=background, labels=labels, overwrite=overwrite,
                              progress=progress, cancel=cancel, model_only=model_only,
                              barrier=barrier)


def body_for(grower, image, *, spacing, mask, options):
    """The ``"adaptive-lone"`` body of ``grower`` (a :class:`.grow.SeedGrower`)."""
    return LoneGrow(type(grower), image, spacing=spacing, mask=mask, options=options)
