"""Strict JSON for what leaves the session (the API, the WebSocket, the recording): a NaN or an infinity, which a
diverged signal can carry, becomes null; a bare NaN is not JSON, and browsers and Foxglove refuse it."""

from __future__ import annotations

import json
import math


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def json_text(payload) -> str:
    """``payload`` as strict JSON: a NaN or an infinity (a diverged signal) becomes null, which every reader
    takes (a bare NaN is not JSON)."""
    try:
        return json.dumps(payload, allow_nan=False)
    except ValueError:
        return json.dumps(_finite(payload), allow_nan=False)
