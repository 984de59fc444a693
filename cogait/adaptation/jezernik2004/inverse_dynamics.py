"""Inverse-dynamics-based adaptation, Jezernik 2004 section II-D, eqs. (6)-(10).

The change of reference delta q_r is sought whose model torque change (eq. 7, PAT+ORT model)

    delta tau(delta q_r) = tau(q_r + delta q_r) - tau(q_r)

matches w times the estimated active torque (eq. 6; the seed's "-tau_PAT,ACT" is cogait's +tau_hat, see
:mod:`cogait.adaptation.jezernik2004.signs`): a patient who pushes toward flexion
gets a reference that needs more flexing torque, i.e. more flexion. Z1, Z2 of eq. (10) rate the fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from cogait.adaptation.base import StrideData
from cogait.adaptation.jezernik2004.coupling import NominalGaitTables, couple_packed
from cogait.adaptation.jezernik2004.fit import fit, z_factor
from cogait.adaptation.jezernik2004.reference_torque import model_torque
from cogait.adaptation.jezernik2004.residuals import INVERSE
from cogait.adaptation.jezernik2004.settings import DYNAMIC, EXTENT_W, AdaptationSettings
from cogait.adaptation.jezernik2004.signs import TORQUE_TARGET_SIGN
from cogait.gait.nominal import NominalGait

# the law's residual kind as a typed integer, not a literal: one compiled optimiser serves all three laws
_ALGORITHM = np.int64(INVERSE)


@numba.njit(cache=True, nogil=True)
def inverse_dynamics_step(times, tau_hat, params, settings, lower, upper, extremes, table, period, model):
    """Eqs. (6)-(10) for one stride, packed ``settings``: (new coupled parameters (6,), (Z1, Z2))."""
    dynamic = settings[DYNAMIC]
    base = model_torque(times, params, table, period, model, dynamic)
    target = TORQUE_TARGET_SIGN * settings[EXTENT_W] * tau_hat
    p, r = fit(_ALGORITHM, params, times, target, base, np.ones(2), settings, lower, upper, table, period, model)
    # the torque change the fit's own model attributes to the new parameters: the target less the residual
    # there (rows 2k + j), which saves evaluating the model once more
    achieved = target - r.reshape((times.shape[0], 2))
    return couple_packed(p, settings, lower, upper, extremes), z_factor(target, achieved)


@dataclass(frozen=True)
class InverseDynamicsLaw(NominalGaitTables):
    """Eqs. (6)-(10) with the PAT+ORT ``model`` (packed two-link parameters)."""

    model: np.ndarray
    gait: NominalGait = field(default_factory=NominalGait)
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)

    def __post_init__(self):
        self._check_range_of_motion()

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1, Z2)."""
        lower, upper = self.settings.bounds.arrays()
        p, z = inverse_dynamics_step(data.times_s, data.tau_hat, data.params, self.settings.pack(), lower, upper,
                                     self._extremes, self._table, self.gait.stride_period_s, self.model)
        return p, {"z1": float(z[0]), "z2": float(z[1])}
