"""Projections onto a problem's feasible set, applied by the optimisers after each clip to the boxes."""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def no_projection(p, args):
    """The boxes are the whole feasible set: p stays as it is."""
    return None


@numba.njit(cache=True, nogil=True, inline="always")
def clip_to_box(p, lower, upper):
    """p clipped into [lower, upper] element by element, in place."""
    for i in range(p.shape[0]):
        p[i] = min(max(p[i], lower[i]), upper[i])
