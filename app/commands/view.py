"""`tagcast view` — being built (see the issue tracker)."""

from __future__ import annotations

from ..errors import TagcastError


def register(sub) -> None:
    p = sub.add_parser("view", help="(not available yet)")
    p.add_argument("rest", nargs="*")
    p.set_defaults(func=run)


def run(args) -> int:
    raise TagcastError("'tagcast view' is not available in this build yet")
