"""``cogait skywalker cam``: being written (issue 19)."""

from __future__ import annotations


def register(verbs) -> None:
    """Adds the ``cam`` verb to ``cogait skywalker``."""
