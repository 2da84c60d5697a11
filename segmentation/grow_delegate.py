"""A grow body that wraps one base grower: the ``"adaptive-walk"``, ``"adaptive-agree"``,
``"adaptive-selftrain"`` and ``"adaptive-lone"`` bodies (:mod:`.grow_walk`, :mod:`.grow_agree`,
:mod:`.grow_selftrain`, :mod:`.grow_lone`) each grow through ``self.base`` and answer
:meth:`.grow.SeedGrower.reset_front` and ``last_was_incremental`` with it."""

from __future__ import annotations


class DelegatingGrow:
    """``self.base``: a ``grower_class`` (:class:`.grow.SeedGrower`, passed in: the bodies do
    not import :mod:`.grow`) of method :attr:`base_method` on ``image``, built with the
    ``options`` that are not None, less those named in :attr:`own_options` (set by the body
    itself)."""

    base_method = "adaptive"
    own_options: tuple = ()

    def __init__(self, grower_class, image, *, spacing=None, mask=None, options=None):
        opts = {k: v for k, v in (options or {}).items()
                if v is not None and k not in self.own_options}
        self.base = grower_class(image, spacing=spacing, mask=mask, method=self.base_method,
                                 **opts)

    @property
    def last_was_incremental(self):
        """Whether the last grow continued the previous front."""
        return self.base.last_was_incremental

    def reset_front(self):
        """Make the base grower's next grow a full flood (what a fresh grower gives)."""
        self.base.reset_front()
