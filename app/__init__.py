"""tagcast viewer package: I/O, LUT model, camera, GPU resources, renderer, panel, window, CLI."""

__version__ = "0.1.0"
