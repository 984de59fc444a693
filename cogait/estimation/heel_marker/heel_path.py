"""A synthetic heel path on a treadmill, in world metres, for rendering ground-truth frames.

Not a gait model: a periodic, C1-smooth path that spans the speeds SEED-NOTES 002 names for the camera (the heel
moves back with the belt at 1.25 m/s in stance and forward at up to 2-2.7 m/s in swing), so a tracker sees
6-14 px of motion blur at a 10 ms exposure.

- Stance (duration L / v_s): the heel slides back along z = ``floor_z_m`` at the belt speed v_s, from
  ``front_x_m`` to ``front_x_m - stride_length_m``.
- Swing: forward velocity v(s) = -v_s + 2 (L / T_w + v_s) sin^2(pi s), s = tau / T_w in [0, 1], so it starts and
  ends at the belt's -v_s (C1 at toe-off and heel strike), returns by L over the swing and peaks at
  v_peak = v_s + 2 L / T_w, which fixes T_w = 2 L / (v_peak - v_s). The heel rises by z = h sin^2(pi s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cogait.errors import ConfigError, check_finite, check_positive


@dataclass(frozen=True)
class TreadmillHeelPath:
    """Heel position (x, z) [m] versus time [s] (see the module docstring); phase 0 is the start of stance.

    stance_speed_m_s: belt speed v_s [m/s]; swing_peak_speed_m_s: peak forward speed in swing [m/s], above v_s;
    stride_length_m: stance travel L [m]; swing_height_m: heel rise in swing [m]; front_x_m: x at heel strike [m];
    floor_z_m: the heel's height in stance [m]; phase_s: time shift [s] (the path at t is the base path at t + phase).
    """

    stance_speed_m_s: float = 1.25
    swing_peak_speed_m_s: float = 2.7
    stride_length_m: float = 0.60
    swing_height_m: float = 0.12
    front_x_m: float = 0.30
    floor_z_m: float = -0.06
    phase_s: float = 0.0

    def __post_init__(self):
        check_positive("stance_speed_m_s", self.stance_speed_m_s, "m/s")
        check_finite("swing_peak_speed_m_s", self.swing_peak_speed_m_s, "m/s")
        if self.swing_peak_speed_m_s <= self.stance_speed_m_s:
            raise ConfigError("swing_peak_speed_m_s", self.swing_peak_speed_m_s,
                              f"> stance_speed_m_s ({self.stance_speed_m_s:g})", "m/s")
        check_positive("stride_length_m", self.stride_length_m, "m")
        for name in ("swing_height_m", "front_x_m", "floor_z_m", "phase_s"):
            check_finite(name, getattr(self, name), "m" if name != "phase_s" else "s")

    @property
    def stance_s(self) -> float:
        """Stance duration [s]."""
        return self.stride_length_m / self.stance_speed_m_s

    @property
    def swing_s(self) -> float:
        """Swing duration [s]."""
        return 2.0 * self.stride_length_m / (self.swing_peak_speed_m_s - self.stance_speed_m_s)

    @property
    def cycle_s(self) -> float:
        """Gait cycle [s]."""
        return self.stance_s + self.swing_s

    def __call__(self, t_s):
        """(x, z) [m] at times ``t_s`` [s] (scalar or array)."""
        t = np.asarray(t_s, dtype=np.float64) + self.phase_s
        tau = np.mod(t, self.cycle_s)
        vs, length, ts, tw = self.stance_speed_m_s, self.stride_length_m, self.stance_s, self.swing_s
        back = self.front_x_m - length
        in_swing = tau >= ts
        ti = np.where(in_swing, tau - ts, 0.0)
        s = ti / tw
        boost = length / tw + vs
        x_swing = back - vs * ti + boost * (ti - tw * np.sin(2.0 * math.pi * s) / (2.0 * math.pi))
        x_stance = self.front_x_m - vs * tau
        x = np.where(in_swing, x_swing, x_stance)
        z = self.floor_z_m + np.where(in_swing, self.swing_height_m * np.sin(math.pi * s) ** 2, 0.0)
        return x, z

    def speed_m_s(self, t_s):
        """Speed |(dx/dt, dz/dt)| [m/s] at ``t_s`` [s]."""
        t = np.asarray(t_s, dtype=np.float64) + self.phase_s
        tau = np.mod(t, self.cycle_s)
        vs, tw = self.stance_speed_m_s, self.swing_s
        in_swing = tau >= self.stance_s
        s = np.where(in_swing, (tau - self.stance_s) / tw, 0.0)
        vx = np.where(in_swing, -vs + 2.0 * (self.stride_length_m / tw + vs) * np.sin(math.pi * s) ** 2, -vs)
        vz = np.where(in_swing, self.swing_height_m * math.pi / tw * np.sin(2.0 * math.pi * s), 0.0)
        return np.hypot(vx, vz)
