"""``cogait skywalker track``: being written (issue 19)."""

from __future__ import annotations


def register(verbs) -> None:
    """Adds the ``track`` verb to ``cogait skywalker``."""
