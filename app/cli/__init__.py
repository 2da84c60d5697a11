"""The command line: ``tagcast`` and its sub-commands (one module each in :mod:`.commands`)."""
