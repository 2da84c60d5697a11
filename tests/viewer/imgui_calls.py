"""What the panel drew in one frame, read at the ImGui calls themselves: a test wraps one
``imgui`` function, draws a frame, and gets the positional arguments of every call (the calls
still draw, so the frame is the user's)."""


def calls_in_one_frame(ui, monkeypatch, name):
    """The positional arguments of every ``ui.imgui.<name>`` call in one ``ui.frame()``."""
    seen = []
    real = getattr(ui.imgui, name)

    def recording(*args, **kwargs):
        seen.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(ui.imgui, name, recording)
    ui.frame()
    monkeypatch.setattr(ui.imgui, name, real)
    return seen
