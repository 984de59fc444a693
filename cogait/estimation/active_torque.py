"""Stride-synchronous estimates of the active patient torque tau_PAT,ACT (Jezernik 2004, section II-D).

Each stride the device hands over the measured drive-torque profile (phase bins x hip/knee, the mean
of tau_BS in each bin) and the model torque of the current reference (eq. 3, PAT+ORT model; with the
treadmill on, less the J^T F of its expected load, which eq. 4's tau_BS carries too). Every
estimator returns a profile of the same shape.

Sign convention (SEED-NOTES): eq. (4) has tau_BS = ... - tau_PAT,ACT, so a patient pushing toward
flexion *lowers* the measured torque. All estimators here return the active torque itself,
tau_hat = -(measured - baseline): positive when the patient pushes toward flexion. The adaptation
laws are written for this sign.

- :class:`DoubleMovingAverage` - the seed's choice: the moving average of the last N strides minus
  that of strides N+1..2N back, both recursive with exponential forgetting. It sees *changes*: once the
  adaptation itself changes the torque, the estimate sees that too.
- :class:`PassiveBaseline` - the measured torque minus the average recorded while the patient was
  passive (strides ``skip`` .. ``baseline_strides``). With ``compensate_reference`` the baseline follows
  the model-predicted torque change of the adapted reference (baseline + tau_model(q_r) -
  tau_model(q_r at baseline)); without it this is the seed's "initially averaged baseline".
- :class:`ModelBaseline` - the measured torque minus the model torque of the reference (eq. 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_choice, check_integer, check_range


@dataclass(frozen=True)
class DoubleMovingAverage:
    """Recursive double moving average over ``window`` strides with forgetting factor ``forgetting``."""

    window: int = 5
    forgetting: float = 0.9

    def __post_init__(self):
        check_integer("window", self.window, 1, 50, "strides")
        check_range("forgetting", self.forgetting, 0.0, 1.0)

    def init_state(self, shape: tuple[int, ...]) -> dict:
        """Empty state: ring buffer of the last 2N profiles and the two recursive sums."""
        n = self.window
        return {"buffer": np.zeros((2 * n, *shape)), "seen": 0, "recent": np.zeros(shape),
                "old": np.zeros(shape)}

    uses_reference_torque = False

    def update(self, measured: np.ndarray, reference_torque: np.ndarray | None, state: dict):
        """(tau_hat, new_state) for one stride (``reference_torque`` is not used); zero until 2N strides
        have been seen."""
        seen = state["seen"]
        tau_hat, buffer, recent, old = _double_moving_average(np.asarray(measured, dtype=np.float64),
                                                              state["buffer"], seen, state["recent"], state["old"],
                                                              self.window, self.forgetting)
        return tau_hat, {"buffer": buffer, "seen": seen + 1, "recent": recent, "old": old}


@numba.njit(cache=True, nogil=True)
def _double_moving_average(measured, buffer, seen, recent, old, window, forgetting):
    """One stride of :class:`DoubleMovingAverage` into new arrays: (tau_hat, buffer, recent, old)."""
    n = window
    lam = forgetting
    lam_n = lam**n
    slot_n = (seen - n) % (2 * n)  # ring buffer slots of the profiles N and 2N strides back
    slot_2n = seen % (2 * n)
    has_n = 1.0 if seen >= n else 0.0
    has_2n = 1.0 if seen >= 2 * n else 0.0
    norm = (1.0 - lam_n) / (1.0 - lam) if lam < 1.0 else float(n)
    ready = seen + 1 >= 2 * n
    new_recent = np.empty_like(recent)
    new_old = np.empty_like(old)
    tau_hat = np.zeros_like(measured)
    for i in range(measured.shape[0]):
        for j in range(measured.shape[1]):
            back_n = has_n * buffer[slot_n, i, j]
            back_2n = has_2n * buffer[slot_2n, i, j]
            new_recent[i, j] = lam * recent[i, j] + measured[i, j] - lam_n * back_n
            new_old[i, j] = lam * old[i, j] + back_n - lam_n * back_2n
            if ready:
                tau_hat[i, j] = -(new_recent[i, j] - new_old[i, j]) / norm
    new_buffer = buffer.copy()
    new_buffer[slot_2n] = measured
    return tau_hat, new_buffer, new_recent, new_old


@dataclass(frozen=True)
class PassiveBaseline:
    """Measured minus the passive-phase average (optionally following the reference's model torque)."""

    baseline_strides: int = 30
    skip_strides: int = 5
    compensate_reference: bool = True

    def __post_init__(self):
        check_integer("baseline_strides", self.baseline_strides, 1, 10_000, "strides")
        check_integer("skip_strides", self.skip_strides, 0, self.baseline_strides - 1, "strides")

    def init_state(self, shape: tuple[int, ...]) -> dict:
        """Empty state: running sums of the passive phase."""
        return {"seen": 0, "sum": np.zeros(shape), "model_sum": np.zeros(shape), "count": 0}

    uses_reference_torque = True

    def update(self, measured: np.ndarray, reference_torque: np.ndarray, state: dict):
        """(tau_hat, new_state); zero while the baseline is being recorded."""
        seen = state["seen"]
        new_state = dict(state, seen=seen + 1)
        if seen < self.baseline_strides:
            if seen >= self.skip_strides:
                new_state["sum"] = state["sum"] + measured
                new_state["model_sum"] = state["model_sum"] + reference_torque
                new_state["count"] = state["count"] + 1
            return np.zeros_like(measured), new_state
        return _baseline_estimate(np.asarray(measured, dtype=np.float64), reference_torque, state["sum"],
                                  state["model_sum"], state["count"], self.compensate_reference), new_state


@numba.njit(cache=True, nogil=True)
def _baseline_estimate(measured, reference_torque, total, model_total, count, compensate):
    """-(measured - baseline) with baseline = total / count, plus reference_torque - model_total / count when
    ``compensate``."""
    out = np.empty_like(measured)
    for i in range(measured.shape[0]):
        for j in range(measured.shape[1]):
            baseline = total[i, j] / count
            if compensate:
                baseline = baseline + reference_torque[i, j] - model_total[i, j] / count
            out[i, j] = -(measured[i, j] - baseline)
    return out


@dataclass(frozen=True)
class ModelBaseline:
    """Measured minus the model torque of the current reference (eq. 3 with the PAT+ORT model)."""

    def init_state(self, shape: tuple[int, ...]) -> dict:
        """No state is needed."""
        return {}

    uses_reference_torque = True

    def update(self, measured: np.ndarray, reference_torque: np.ndarray, state: dict):
        """(tau_hat, state)."""
        return -(measured - reference_torque), state


ESTIMATORS = ("double_moving_average", "passive_baseline", "compensated_baseline", "model_baseline")


def make_estimator(name: str, baseline_strides: int = 30, window: int = 5, forgetting: float = 0.9):
    """An estimator by name; ``compensated_baseline`` is the passive baseline that follows the reference."""
    check_choice("estimator", name, ESTIMATORS)
    if name == "double_moving_average":
        return DoubleMovingAverage(window, forgetting)
    if name == "model_baseline":
        return ModelBaseline()
    return PassiveBaseline(baseline_strides=baseline_strides,
                           skip_strides=min(5, baseline_strides - 1),
                           compensate_reference=name == "compensated_baseline")
