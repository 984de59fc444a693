"""A step that changes the gait: from the walk as the last step (D_a, T_a) left it into the pattern of the next
(D_b, T_b), so that the adaptation's new gait starts without a jump.

A steady step's pattern (pattern.plan_step) assumes the step before had its own length: the rear foot starts D_s
behind the front one and the hip x_ed ahead of it. After a change the rear foot stands D_a behind the front one
and the hip where the last step ended. The transition step is the new gait's pattern with

- the rear foot starting where it stands, D_b - D_a from the new pattern's rear ankle (plan_step's
  ``rear_start_m``): the swing covers D_a + D_b, its lift-off and landing the new gait's;
- the hip's x and z the new pattern's plus an offset that starts at the last step's end (its value and rate there
  against the new pattern's at 0) and dies out over the step by a quintic, rate and acceleration with it: the
  whole step, since the ZMP follows the hip's acceleration (a 2 cm offset taken out over the double support's
  0.18 s alone would move the ZMP by some 0.4 m, over 0.9 s by 1.6 cm).

The front foot is the new pattern's (standing at D_b, its landing roll re-timed to T_b). The knees follow by the
legs' inverse kinematics, as in any step.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.pattern import PatternShape, Step, plan_step


def rest_bases(t, span: float, nu: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The nu-th derivatives (nu <= 2) at times ``t`` of the quintic Hermite bases h0, h1 on [0, ``span``]: h0 from
    1, h1 from slope 1 (in units of t / span), both to rest at ``span`` with their first and second derivatives,
    and both at zero acceleration at 0; zero from ``span`` on. An offset a h0 + b span h1 starts at a with rate b."""
    t = np.asarray(t, dtype=float)
    s = np.clip(t / span, 0.0, 1.0)
    inside = t < span
    if nu == 0:
        h0, h1 = 1 - 10 * s ** 3 + 15 * s ** 4 - 6 * s ** 5, s - 6 * s ** 3 + 8 * s ** 4 - 3 * s ** 5
    elif nu == 1:
        h0, h1 = (-30 * s ** 2 + 60 * s ** 3 - 30 * s ** 4) / span, (1 - 18 * s ** 2 + 32 * s ** 3 - 15 * s ** 4) / span
    elif nu == 2:
        h0 = (-60 * s + 180 * s ** 2 - 120 * s ** 3) / span ** 2
        h1 = (-36 * s + 96 * s ** 2 - 60 * s ** 3) / span ** 2
    else:
        raise ValueError("the bases have derivatives up to the second here")
    return inside * h0, inside * h1


class OffsetPath:
    """``base`` (a spline called as f(t, nu)) plus an offset from (``offset``, ``rate``) at t = 0 to rest at
    ``span`` s (:func:`rest_bases`)."""

    def __init__(self, base, offset: float, rate: float, span: float):
        self.base, self.offset, self.rate, self.span = base, offset, rate, span

    def __call__(self, t, nu: int = 0):
        h0, h1 = rest_bases(t, self.span, nu)
        return self.base(t, nu) + h0 * self.offset + h1 * self.rate * self.span


def transition_step(last: Step, ds: float, tc: float, x_ed: float, x_sd: float, biped: Biped,
                    shape: PatternShape) -> Step:
    """The step into the gait (D_s ``ds``, T_c ``tc``, hip x_ed, x_sd) after ``last`` (module docstring); the gait's
    steady step where it does not change (``last`` may itself have been a transition into it)."""
    if (ds, tc, x_ed, x_sd) == (last.step_length_m, last.step_period_s, last.x_ed, last.x_sd):
        return plan_step(ds, tc, x_ed, x_sd, biped, shape)
    da = last.step_length_m
    new = plan_step(ds, tc, x_ed, x_sd, biped, shape, rear_start_m=ds - da)
    # a point x of the last step's frame (its rear ankle at 0, its front at D_a, its landing at 2 D_a) is at
    # x - 2 D_a + D_b in the new step's (the new front ankle, where the last step landed, at D_b)
    end = last.step_period_s
    hip_x = OffsetPath(new.hip_x, float(last.hip_x(end)) - 2.0 * da + ds - float(new.hip_x(0.0)),
                       float(last.hip_x(end, 1)) - float(new.hip_x(0.0, 1)), tc)
    hip_z = OffsetPath(new.hip_z, float(last.hip_z(end)) - float(new.hip_z(0.0)),
                       float(last.hip_z(end, 1)) - float(new.hip_z(0.0, 1)), tc)
    return replace(new, hip_x=hip_x, hip_z=hip_z)
