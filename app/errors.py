"""The one exception type that the CLI turns into a clean one-line error.

Every user-facing failure (bad file, bad option, bad LUT, GL limits) raises ``TagcastError``
with a message that names the file (if any), says what is wrong and what to do.  The CLI prints
``tagcast: error: <message>`` on stderr and exits with status 2; no traceback unless ``--debug``.

``TagcastError`` is a ``ValueError``: bad input is what numpy and scikit-image raise
``ValueError`` for, and the segmentation backend's ``SegmentationError`` is one too, so an API
caller's ``except ValueError`` catches a refused argument whichever layer refused it.  The CLI
catches ``TagcastError`` before anything else, so its exit status 2 is the same.
"""

from __future__ import annotations


class TagcastError(ValueError):
    """A user-facing error; ``str(err)`` is a single line fit for ``tagcast: error: ...``."""

    def __init__(self, message: str, *, path: object | None = None):
        message = " ".join(str(message).split())  # always one line
        if path is not None:
            message = f"{path}: {message}"
        super().__init__(message)
