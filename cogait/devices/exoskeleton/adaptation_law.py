"""The exoskeleton's step adaptation as the walk runs it (seed 001, section V): eqs. (20)-(21)'s fit as an
:class:`~cogait.adaptation.base.AdaptationLaw` (:class:`StepLaw`), and the whole update after a step
(:class:`StepAdaptation`): the fit, the step rule across steps (by default newton_step.NewtonStep, a Gauss-Newton
step on the patient's torques; or a Broyden secant on the fit's own updates, :class:`BroydenStep`; or the fit's
update alone), the law's box, and a step shortened to its stable part where its pattern would let the ZMP out
(:func:`stable_step`).
``cogait exoskeleton adapt`` (:func:`adapt_walk`, the patient's torques at the reference: no plant) and the
closed-loop walk (walk.py, the torques the cuffs sensed) both step with :class:`StepAdaptation`.

The eqs. (20)-(21) themselves, the patient of eq. (22) and the settings are :mod:`step_adaptation`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogait.adaptation.base import StrideData
from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.newton_step import NewtonStep
from cogait.devices.exoskeleton.pattern import PatternShape
from cogait.devices.exoskeleton.step_adaptation import (
    AdaptationSettings,
    Gait,
    ReferenceAt,
    VirtualPatient,
    adapt_step,
    angle_sensitivity,
    optimal_gait,
    patient_gait,
    patient_stiffness,
    phase_points,
    reference_angles,
)
from cogait.errors import ConfigError, check_range

#: a learnt response more ill-conditioned than this is not trusted: the law's own update instead
BROYDEN_CONDITION_MAX = 1e3
#: how many bisections find the stable part of a step whose pattern would let the ZMP out (to 1/16 of the step)
BISECTIONS = 4


class StepLaw:
    """Eqs. (20)-(21) as a :class:`cogait.adaptation.base.AdaptationLaw`: after a step, ``StrideData.params``
    (D_s [m], T_c [s], x_ed [m], x_sd [m]) the gait walked, ``times_s`` the law's points since the step began (the
    middles of its equal parts, :func:`phase_points`, of the step as walked: the stride loop's bin times),
    ``tau_hat`` (points, 6) [N m] the active torques there as generalised forces on the chain's driven joints;
    returns the fitted gait's parameters (the hip's shares kept) and the fit's numbers. ``after``: the pattern the
    walked step was a transition from (transition.transition_step), if any."""

    def __init__(self, settings: AdaptationSettings, biped: Biped, shape: PatternShape, after=None):
        self.settings, self.biped, self.shape, self.after = settings, biped, shape, after

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        gait = Gait.of(data.params)
        times = np.asarray(data.times_s, dtype=float)
        if (times.shape != (self.settings.points,) or not np.all(np.isfinite(times)) or times.min() <= 0.0
                or times.max() >= gait.Tc):
            raise ConfigError("times_s", times.tolist(), f"{self.settings.points} instants inside the step, "
                              f"0 < t < T_c = {gait.Tc:g}", "s")
        fitted, info = adapt_step(gait, data.tau_hat, self.settings, self.biped, self.shape, self.after, times)
        return np.array([fitted.Ds, fitted.Tc, fitted.x_ed, fitted.x_sd]), info


class BroydenStep:
    """A secant (Broyden) step on the law's fixed-point map. Near the patient's gait p*, the law's update after a
    step on p is F(p) ~ G (p* - p) with G unknown (it depends on the patient's K, which the law does not know): the
    seed's rule steps by F, exact only if G = I. Broyden's rank-one update learns G from the updates seen,
    G += ((-dF) - G dp) dp^T / (dp^T dp) (dp the last step, dF the change in F), and the step is G^-1 F, from G =
    I: the first step is the law's own."""

    def __init__(self):
        self.response = np.eye(2)
        self.last_p: np.ndarray | None = None
        self.last_f: np.ndarray | None = None

    def __call__(self, p: np.ndarray, f: np.ndarray) -> np.ndarray:
        """The step from ``p`` given the law's update ``f`` there."""
        if self.last_p is not None:
            dp, df = p - self.last_p, f - self.last_f
            if dp @ dp > 1e-16:
                self.response += np.outer(-df - self.response @ dp, dp) / (dp @ dp)
        self.last_p, self.last_f = p.copy(), f.copy()
        if np.linalg.cond(self.response) > BROYDEN_CONDITION_MAX:
            return f
        return np.linalg.solve(self.response, f)


def stable_step(gait: Gait, margin: float, fitted: Gait, biped: Biped, shape: PatternShape
                ) -> tuple[Gait, float, float]:
    """The next step's gait: ``fitted`` with its hip by the ZMP search, or, where that pattern has no solution or
    lets the ZMP leave the support polygon, the longest part of the step toward it whose pattern is stable, found
    by :data:`BISECTIONS` bisections of the step's share (``gait`` kept where none is); and the share taken (1 the
    whole step, 0 none). The adaptation may change the walk only as far as the walk stays stable (the seed's
    premise: the patient changes the gait, the ZMP criterion keeps it upright). Halving the step, as this did
    before, takes a half where seven eighths are stable: a patient at the edge of the stable gaits (0.425 m /
    0.765 s, 15 % shorter and quicker than the nominal step) was still 3.5 % off after three steps."""
    def stable(share: float) -> tuple[Gait, float] | None:
        trial = fitted if share == 1.0 else fitted.scaled_to(gait.Ds + share * (fitted.Ds - gait.Ds),
                                                              gait.Tc + share * (fitted.Tc - gait.Tc))
        try:
            new, new_margin = optimal_gait(trial.Ds, trial.Tc, biped, shape, (trial.x_ed, trial.x_sd))
        except ConfigError:
            return None
        return (new, new_margin) if new_margin > 0.0 else None

    found = stable(1.0)
    if found is not None:
        return found[0], found[1], 1.0
    best, low, high = (gait, margin), 0.0, 1.0  # the current gait is stable (it was walked), the step's end is not
    for _ in range(BISECTIONS):
        share = 0.5 * (low + high)
        found = stable(share)
        if found is None:
            high = share
        else:
            best, low = found, share
    return best[0], best[1], low


class StepAdaptation:
    """The adaptation after each step (module docstring) as an AdaptationLaw on (D_s [m], T_c [s], x_ed [m], x_sd
    [m]): the step rule's step (``settings.step``; :class:`StepLaw`'s fit where the rule uses it: always for
    ``plain`` and ``broyden``, for ``newton`` until it can step itself) clipped to the law's box, and
    :func:`stable_step`; the diagnostics are the fit's (NaN where it did not run), whether the Newton step stepped
    (``newton_step`` 1, else 0), the new step's least ZMP margin and the share of the step taken (``step_share``).
    Unlike the Lokomat's laws it has a memory (the Newton step's last torques and learnt stiffness, or the secant's
    learnt response): one object per walk.
    ``transition_from``: the pattern the step just walked was a transition from (the closed-loop walk's, set
    before each call; None for a steady step). ``margin_m``: the walked gait's least ZMP margin, kept where no
    part of the step is stable."""

    def __init__(self, settings: AdaptationSettings, biped: Biped, shape: PatternShape, margin_m: float = 0.0):
        self.settings, self.biped, self.shape, self.margin_m = settings, biped, shape, margin_m
        self.secant = BroydenStep() if settings.step == "broyden" else None
        self.newton = NewtonStep() if settings.step == "newton" else None
        self.transition_from = None

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        settings = self.settings
        gait = Gait.of(data.params)
        p = np.array([gait.Ds, gait.Tc])
        update = None
        if self.newton is not None:
            # against the gait's steady pattern, not the transition the step walked: the patient's own angles are
            # its steady gait's (eq. 22), so the model q* - r(p) = Q (p* - p) holds for r the steady pattern at p;
            # against the transition's r its offset from the last step (the hip's, dying out over the whole step)
            # was read as a gait gap, and the walk's patients 11-15 % away in T_c took four steps, not three
            times = np.asarray(data.times_s, dtype=float)
            reference, rates = reference_angles(gait, times, self.biped, self.shape)
            walked = reference if data.angles is None else np.asarray(data.angles, dtype=float)
            update = self.newton(p, times, np.asarray(data.tau_hat, dtype=float), walked, reference, rates,
                                 angle_sensitivity(gait, times, self.biped, self.shape))
        # eqs. (20)-(21)'s fit where its update is used (every step but the Newton step's own, whose step does not
        # need it: fitting it anyway was some 45 % of a walk's time); its numbers are NaN where it did not run
        fit, newton = {"J_before": np.nan, "J": np.nan, "delta_rms_rad_s2": np.nan}, update is not None
        if update is None:
            params, fit = StepLaw(settings, self.biped, self.shape, self.transition_from).adapt(data)
            update = params[:2] - p
            if self.secant is not None:
                update = self.secant(p, update)
        moved = p + update
        fitted = gait.scaled_to(float(np.clip(moved[0], *settings.ds_range_m)),
                                float(np.clip(moved[1], *settings.tc_range_s)))
        new, self.margin_m, share = stable_step(gait, self.margin_m, fitted, self.biped, self.shape)
        return new.params(), {**fit, "zmp_margin_min_m": self.margin_m, "step_share": share,
                              "newton_step": float(newton)}


def adapt_walk(nominal: tuple[float, float], patient: tuple[float, float], steps: int, settings: AdaptationSettings,
               biped: Biped, shape: PatternShape) -> dict:
    """``steps`` steps of adaptation from the nominal gait toward eq. (22)'s patient (K from the nominal and the
    patient's gaits, module docstring): each step's parameters, torques, fit and ZMP margin (the new step's hip by
    the ZMP search, started at the fit's shares; a step that would let the ZMP out shortened to its stable part)."""
    gait, margin = optimal_gait(*nominal, biped, shape)
    wants = patient_gait(gait, *patient, biped, shape)
    stiffness = patient_stiffness(gait, wants, biped, shape, settings.points, settings.alignment)
    virtual = VirtualPatient(wants, stiffness)
    phases = phase_points(settings.points)
    history = [{"step": 0, "Ds": gait.Ds, "Tc": gait.Tc, "x_ed": gait.x_ed, "x_sd": gait.x_sd,
                "zmp_margin_min_m": margin}]
    law = StepAdaptation(settings, biped, shape, margin)
    for k in range(1, steps + 1):
        tau = virtual.torque(ReferenceAt(gait, biped, shape), phases, biped, shape, settings.alignment)
        params, fit = law.adapt(StrideData(phases * gait.Tc, tau, gait.params(), gait.Tc))
        gait = Gait.of(params)
        history.append({"step": k, "Ds": gait.Ds, "Tc": gait.Tc, "x_ed": gait.x_ed, "x_sd": gait.x_sd,
                        "torque_max_nm": float(np.abs(tau).max()), "Ds_error": gait.Ds / wants.Ds - 1.0,
                        "Tc_error": gait.Tc / wants.Tc - 1.0, **fit})
    return {"final": {"Ds": gait.Ds, "Tc": gait.Tc}, "history": history,
            "zmp_margin_min_m": min(h["zmp_margin_min_m"] for h in history),
            "patient_stiffness_nm_per_rad": stiffness.tolist()}


@dataclass(frozen=True)
class AdaptRequest:
    """What ``cogait exoskeleton adapt`` is asked: the nominal and the patient's gaits (D_s [m], T_c [s]), the steps
    walked, the law's settings and the pattern's shape."""

    nominal: tuple[float, float] = (0.5, 0.9)
    patient: tuple[float, float] = (0.54, 0.86)
    steps: int = 4
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)
    shape: PatternShape = field(default_factory=PatternShape)

    def __post_init__(self):
        for name in ("nominal", "patient"):  # inside the box the law's steps stay in
            ds, tc = getattr(self, name)
            check_range(f"{name}.Ds", ds, *self.settings.ds_range_m, "m")
            check_range(f"{name}.Tc", tc, *self.settings.tc_range_s, "s")
        check_range("steps", self.steps, 1, 100)
