"""What every adaptation law shares: settings, the stride data it sees, the fit, the Z factors.

A law's role signature is ``adapt(stride_data) -> (new_params, diagnostics)``: it is stateless; the
only state that carries from stride to stride is the trajectory parameters themselves, passed in
``StrideData.params`` and returned. Fits are incremental: each starts from the current parameters
(the seed starts from (1, 1, 0), which is the same thing when the current reference is nominal) and
seeks the *change* of the reference that the current estimate asks for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, runtime_checkable

import numba
import numpy as np

from cogait.adaptation.bounds import ParameterBounds
from cogait.adaptation.levenberg_marquardt import levenberg_marquardt
from cogait.adaptation.steepest_descent import steepest_descent
from cogait.errors import ConfigError, check_choice, check_integer, check_range
from cogait.gait.phase_table import phase_table_of
from cogait.units import RAD_PER_DEG

OPTIMISERS = ("steepest_descent", "levenberg_marquardt")
STEEPEST_DESCENT, LEVENBERG_MARQUARDT = range(2)
TORQUE_MODELS = ("full", "quasi_static", "quasi_static_per_joint")
ACCELERATION_MODELS = ("open_loop", "closed_loop")

# packed settings, as the laws' stride kernels take them (AdaptationSettings.pack)
(EXTENT_W, OFFSET_EXTENT_W, OPTIMISER, ITERATIONS, STEP_SCALE, STEP_DECAY, DAMPING0, DYNAMIC, COUPLED, WEIGHT1,
 WEIGHT2, C_LOW, C_HIGH, HIP_LOW, HIP_HIGH, KNEE_LOW, KNEE_HIGH) = range(17)


@dataclass(frozen=True)
class AdaptationSettings:
    """How far and how each stride's fit goes.

    ``extent_w`` is the seed's w (eqs. 12, 19; it scales the target of eq. 6 for the inverse law);
    ``optimiser`` the seed's steepest descent (eqs. 8-9: ``iterations`` K, ``step_scale`` and
    ``step_decay`` q) or Levenberg-Marquardt; ``period_weights`` the w1, w2 of the coupled period.

    ``torque_model`` is the model behind the torque functional of eq. (6): the whole of eq. (7)
    ("full", the seed) or its quasi-static part, the gravity torque change only ("quasi_static"). The
    quasi-static Jacobian dG/dq is symmetric positive definite over the gait's range, so a patient's
    spring-like push always moves the reference toward what the patient wants; the inertial part of
    the full model reverses that for the knee's faster harmonics (Mw^2 > dG/dq).
    "quasi_static_per_joint" also drops the gravity coupling between the joints: each joint's torque
    change comes from its own parameters only, so a joint held at the therapist's bound does not push
    the other joint to make up for it.
    ``acceleration_model`` (direct law): the seed's open-loop reading of eq. (11), dq_ddot = M^-1 tau_hat,
    or the acceleration that tau_hat causes in the position-controlled orthosis ("closed_loop").
    ``offset_extent_w`` is the w of the direct law's offset (eq. 6) part; None means ``extent_w``.
    """

    extent_w: float = 1.0
    optimiser: str = "levenberg_marquardt"
    iterations: int = 10
    step_scale: float = 0.5
    step_decay: float = 0.8
    damping0: float = 1e-3
    bounds: ParameterBounds = field(default_factory=ParameterBounds)
    period_weights: tuple[float, float] = (0.5, 0.5)
    torque_model: str = "full"
    acceleration_model: str = "open_loop"
    offset_extent_w: float | None = None

    @property
    def dynamic(self) -> float:
        """1.0 for the full inverse dynamics, 0.0 for its quasi-static part."""
        return 1.0 if self.torque_model == "full" else 0.0

    @property
    def model_options(self) -> np.ndarray:
        """[dynamic, coupled] as the residual kernels take them."""
        return np.array([self.dynamic, 0.0 if self.torque_model == "quasi_static_per_joint" else 1.0])

    def pack(self) -> np.ndarray:
        """The settings as the laws' stride kernels take them (read-only, built once)."""
        return self._packed

    @cached_property
    def _packed(self) -> np.ndarray:
        w1, w2 = self.period_weights
        c_low, c_high = self.bounds.shared_period_range()
        offset_w = self.extent_w if self.offset_extent_w is None else self.offset_extent_w
        packed = np.array([self.extent_w, offset_w, float(OPTIMISERS.index(self.optimiser)), float(self.iterations),
                           self.step_scale, self.step_decay, self.damping0, *self.model_options, w1, w2, c_low,
                           c_high, *self.bounds.range_of_motion_rad()])
        packed.setflags(write=False)
        return packed

    def __post_init__(self):
        check_choice("torque_model", self.torque_model, TORQUE_MODELS)
        check_choice("acceleration_model", self.acceleration_model, ACCELERATION_MODELS)
        if self.offset_extent_w is not None:
            check_range("offset_extent_w", self.offset_extent_w, 0.0, 10.0)
        check_range("extent_w", self.extent_w, 0.0, 10.0)
        check_choice("optimiser", self.optimiser, OPTIMISERS)
        check_integer("iterations", self.iterations, 1, 1000)
        check_range("step_scale", self.step_scale, 0.0, 10.0, low_open=True)
        check_range("step_decay", self.step_decay, 0.0, 1.0, low_open=True)
        check_range("damping0", self.damping0, 0.0, 1e6, low_open=True)
        w1, w2 = self.period_weights
        check_range("period_weights[0]", w1, 0.0, 1.0)
        check_range("period_weights[1]", w2, 0.0, 1.0)
        if abs(w1 + w2 - 1.0) > 1e-9:
            check_range("sum(period_weights)", w1 + w2, 1.0, 1.0)


@dataclass(frozen=True)
class StrideData:
    """One stride as the adaptation sees it.

    ``times_s`` (m,) sample times from heel strike [s], ``tau_hat`` (m, 2) the estimated active torque
    [N m] (hip, knee; positive toward flexion), ``params`` (6,) the reference parameters that were in
    force, ``stride_duration_s`` the stride's duration [s].
    """

    times_s: np.ndarray
    tau_hat: np.ndarray
    params: np.ndarray
    stride_duration_s: float


@runtime_checkable
class AdaptationLaw(Protocol):
    """Adapts a reference's parameters after a stride.

    ``adapt(stride_data) -> (new_params, diagnostics)``: stateless; the parameters are the only state that
    carries from stride to stride (in ``StrideData.params`` and back); ``diagnostics`` maps names to floats
    (e.g. the Z factors of a fit).
    """

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]: ...


@numba.njit(cache=True, nogil=True)
def fit(algorithm, params, times, target, base, scale, settings, lower, upper, table, period, model):
    """Run the packed ``settings``' optimiser from the current parameters clipped to the bounds; returns the
    fitted (uncoupled) parameters (6,) and the residual there (rows, see :mod:`residuals`)."""
    p0 = np.minimum(np.maximum(params, lower), upper)
    options = settings[DYNAMIC:COUPLED + 1]
    if settings[OPTIMISER] == STEEPEST_DESCENT:
        return steepest_descent(algorithm, p0, lower, upper, int(settings[ITERATIONS]), settings[STEP_SCALE],
                                settings[STEP_DECAY], times, target, base, scale, table, period, model, options)
    return levenberg_marquardt(algorithm, p0, lower, upper, int(settings[ITERATIONS]), settings[DAMPING0], times,
                               target, base, scale, table, period, model, options)


def couple(p: np.ndarray, settings: AdaptationSettings, extremes: np.ndarray) -> np.ndarray:
    """Replace c1, c2 by their weighted sum (section II-C), kept inside both joints' c bounds, and hold the
    reference inside the range of motion; ``extremes`` is the nominal gait's :func:`angle_extremes`."""
    return couple_packed(np.asarray(p, dtype=np.float64), settings.pack(), *settings.bounds.arrays(), extremes)


def angle_extremes(table: np.ndarray) -> np.ndarray:
    """(min, max) of phi_gen for hip, then knee [rad], from a phase table (read-only (4,))."""
    f_hip, f_knee = table[:, 0], table[:, 3]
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
    c = settings[WEIGHT1] * p[1] + settings[WEIGHT2] * p[4]
    out[1] = out[4] = min(max(c, settings[C_LOW]), settings[C_HIGH])
    for j in range(2):
        low = settings[HIP_LOW + 2 * j]
        high = settings[HIP_HIGH + 2 * j]
        f_min = extremes[2 * j]
        f_max = extremes[2 * j + 1]
        a = min(out[3 * j], (high - low) / (f_max - f_min))
        out[3 * j] = a
        out[3 * j + 2] = min(max(out[3 * j + 2], low - a * f_min), high - a * f_max)
    return out


@numba.njit(cache=True, nogil=True)
def z_factor(target_change: np.ndarray, achieved_change: np.ndarray) -> np.ndarray:
    """Normalised residual per joint, eqs. (10) and (14): |t - a| / sqrt(|t|^2 + |a|^2), in [0, sqrt 2].

    0 is a perfect fit of the asked-for change. Columns are joints. For eq. (14) the seed's printed
    |q_NEW| in the denominator is read as |q_ddot_NEW| (SEED-NOTES), and both eq. (14) and its analogue
    for the impedance law are taken on the changes, as eq. (10) is.
    """
    z = np.zeros(target_change.shape[1])
    for j in range(z.shape[0]):
        num = 0.0
        den = 0.0
        for k in range(target_change.shape[0]):
            t = target_change[k, j]
            a = achieved_change[k, j]
            num += (t - a) * (t - a)
            den += t * t + a * a
        if den > 0.0:
            z[j] = np.sqrt(num / den)
    return z


