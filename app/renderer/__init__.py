"""GPU side of the renderer: headless context helper, textures with partial updates, brick occupancy.

Only :mod:`tagcast.renderer.bricks` is pure numpy; the other modules receive a ``moderngl.Context``.
"""
