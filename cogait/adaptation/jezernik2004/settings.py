"""How far and how each stride's fit of Jezernik 2004 goes: extent w, optimiser, models, the therapist's bounds.

Fits are incremental: each starts from the current parameters (the seed starts from (1, 1, 0), which is the
same thing when the current reference is nominal) and seeks the *change* of the reference that the current
estimate asks for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.errors import check_choice, check_integer, check_range
from cogait.layout import Layout

OPTIMISERS = ("steepest_descent", "levenberg_marquardt")
STEEPEST_DESCENT, LEVENBERG_MARQUARDT = range(2)
TORQUE_MODELS = ("full", "quasi_static", "quasi_static_per_joint")
ACCELERATION_MODELS = ("open_loop", "closed_loop", "open_loop_eq11")

#: the packed settings, as the laws' stride kernels take them (AdaptationSettings.pack)
SETTINGS = Layout("adaptation_settings", [
    ("extent_w", ""), ("offset_extent_w", ""), ("optimiser", ""), ("iterations", ""), ("step_scale", ""),
    ("step_decay", ""), ("damping0", ""), ("dynamic", ""), ("coupled", ""), ("weight1", ""), ("weight2", ""),
    ("c_low", ""), ("c_high", ""), ("hip_low", "rad"), ("hip_high", "rad"), ("knee_low", "rad"),
    ("knee_high", "rad")])
(EXTENT_W, OFFSET_EXTENT_W, OPTIMISER, ITERATIONS, STEP_SCALE, STEP_DECAY, DAMPING0, DYNAMIC, COUPLED, WEIGHT1,
 WEIGHT2, C_LOW, C_HIGH, HIP_LOW, HIP_HIGH, KNEE_LOW, KNEE_HIGH) = SETTINGS.ix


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
    ``acceleration_model`` (direct law): the seed's eq. (12) as printed, dq_ddot = -M^-1 tau_hat
    ("open_loop"), the acceleration that tau_hat causes in the position-controlled orthosis
    ("closed_loop"), or eq. (11)'s last term +M^-1 tau_hat, which diverges ("open_loop_eq11", kept to
    show that it does).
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
        dynamic, coupled = self.model_options
        hip_low, hip_high, knee_low, knee_high = self.bounds.range_of_motion_rad()
        packed = SETTINGS.pack(extent_w=self.extent_w, offset_extent_w=offset_w,
                               optimiser=OPTIMISERS.index(self.optimiser), iterations=self.iterations,
                               step_scale=self.step_scale, step_decay=self.step_decay, damping0=self.damping0,
                               dynamic=dynamic, coupled=coupled, weight1=w1, weight2=w2, c_low=c_low, c_high=c_high,
                               hip_low=hip_low, hip_high=hip_high, knee_low=knee_low, knee_high=knee_high)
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
