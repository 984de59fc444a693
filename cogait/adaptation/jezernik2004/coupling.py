"""What the seed's laws do after each fit, and what they derive once from the nominal gait: the shared period
(c1 and c2 replaced by their weighted sum, section II-C) and the range of motion of each joint's reference."""

from __future__ import annotations

from functools import cached_property

import numba
import numpy as np

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.parameterisation import A_INDEX, C_INDEX, D_INDEX
from cogait.adaptation.jezernik2004.settings import (
    C_HIGH,
    C_LOW,
    HIP_HIGH,
    HIP_LOW,
    KNEE_HIGH,
    KNEE_LOW,
    WEIGHT1,
    WEIGHT2,
    AdaptationSettings,
)
from cogait.errors import ConfigError
from cogait.gait.phase_table import F_COLUMN, phase_table_of
from cogait.units import RAD_PER_DEG

_LOW = (HIP_LOW, KNEE_LOW)  # per joint: the range of motion's ends in the packed settings
_HIGH = (HIP_HIGH, KNEE_HIGH)


def couple(p: np.ndarray, settings: AdaptationSettings, extremes: np.ndarray) -> np.ndarray:
    """Replace c1, c2 by their weighted sum (section II-C), kept inside both joints' c bounds, and hold the
    reference inside the range of motion; ``extremes`` is the nominal gait's :func:`angle_extremes`."""
    return couple_packed(np.asarray(p, dtype=np.float64), settings.pack(), *settings.bounds.arrays(), extremes)


def angle_extremes(table: np.ndarray) -> np.ndarray:
    """(min, max) of phi_gen for hip, then knee [rad], from a phase table (read-only (4,))."""
    f_hip, f_knee = table[:, F_COLUMN[0]], table[:, F_COLUMN[1]]
    out = np.array([f_hip.min(), f_hip.max(), f_knee.min(), f_knee.max()])
    if not (out[1] > out[0] and out[3] > out[2]):
        raise ConfigError("gait", "a joint that does not move", "a nominal gait in which hip and knee both move")
    out.setflags(write=False)
    return out


def check_range_of_motion(bounds: ParameterBounds, extremes: np.ndarray) -> None:
    """Raise ConfigError unless each joint's range of motion holds the nominal reference and, for every
    amplitude it lets the a box keep, meets the d box: then :func:`couple_packed` never has to leave the
    therapist's boxes to stay inside the range.

    The offsets the range allows, [low - a min(phi_gen), high - a max(phi_gen)], have ends linear in a,
    so the two ends of the amplitudes it allows decide."""
    for j, joint in enumerate(("hip", "knee")):
        name = f"{joint}_range_deg"
        low, high = (x * RAD_PER_DEG for x in getattr(bounds, name))
        a_low, a_high = getattr(bounds, f"{joint}_a")
        d_low, d_high = (x * RAD_PER_DEG for x in getattr(bounds, f"{joint}_d_deg"))
        f_min, f_max = extremes[2 * j], extremes[2 * j + 1]
        a_max = min(a_high, (high - low) / (f_max - f_min))
        fits = low <= f_min and f_max <= high and a_max >= a_low
        fits = fits and all(low - a * f_min <= d_high and high - a * f_max >= d_low for a in (a_low, a_max))
        if not fits:
            boxes = f"{joint}_a {getattr(bounds, joint + '_a')} and {joint}_d_deg {getattr(bounds, joint + '_d_deg')}"
            raise ConfigError(name, getattr(bounds, name),
                              f"a range that holds the nominal {joint} ({f_min / RAD_PER_DEG:.1f} .. "
                              f"{f_max / RAD_PER_DEG:.1f} deg) and leaves room for {boxes}", "deg")


class NominalGaitTables:
    """What a law derives once from its nominal gait: the phase table its fits interpolate and the joint
    angles' extremes its range of motion needs. A mixin for the laws' frozen dataclasses, which have
    ``gait`` and ``settings``; each law's ``__post_init__`` calls :meth:`_check_range_of_motion`."""

    @cached_property
    def _table(self) -> np.ndarray:
        return phase_table_of(self.gait)

    @cached_property
    def _extremes(self) -> np.ndarray:
        return angle_extremes(self._table)

    def _check_range_of_motion(self) -> None:
        check_range_of_motion(self.settings.bounds, self._extremes)


@numba.njit(cache=True, nogil=True)
def couple_packed(p, settings, lower, upper, extremes):
    """:func:`couple` for packed settings and bounds.

    With a > 0 the reference a phi_gen(t / c) + d of eq. (5) reaches a min(phi_gen) + d and
    a max(phi_gen) + d whatever c is, and so does the blend between two strides' sets (a and d move
    together, so each blended angle lies between the two sets' angles). A set whose amplitude would
    not fit the range of motion gets the largest that does; then d is moved the least that brings
    both extremes inside.
    """
    out = np.minimum(np.maximum(p, lower), upper)
    c = settings[WEIGHT1] * p[C_INDEX[0]] + settings[WEIGHT2] * p[C_INDEX[1]]
    out[C_INDEX[0]] = out[C_INDEX[1]] = min(max(c, settings[C_LOW]), settings[C_HIGH])
    for j in range(2):
        low = settings[_LOW[j]]
        high = settings[_HIGH[j]]
        f_min = extremes[2 * j]
        f_max = extremes[2 * j + 1]
        a = min(out[A_INDEX[j]], (high - low) / (f_max - f_min))
        out[A_INDEX[j]] = a
        out[D_INDEX[j]] = min(max(out[D_INDEX[j]], low - a * f_min), high - a * f_max)
    return out
