"""The result of a simulated Lokomat trial: time-major arrays, per-stride arrays, metrics."""

from __future__ import annotations

import json
import math
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cogait.devices.lokomat.channels import RECORD, RESULT_JOINTS
from cogait.provenance import stamp

CHANNELS = RESULT_JOINTS


@dataclass
class LokomatResult:
    """Arrays are time-major. ``record`` has the columns of :data:`cogait.devices.lokomat.channels.RECORD`:
    time [s], then per joint measured angle [rad], reference [rad], true active torque [N m] and measured
    drive torque [N m]; the properties below give each quantity as (T, 4) in CHANNELS order.
    ``params`` (strides + 1, 6): row s is the parameter set in force during stride s, the last row the
    final one. ``z_factors`` (strides, 4): Z1..Z4 of the fit after each stride (NaN where not used).
    ``active_torque_rms_nm`` and ``estimate_rms_nm`` (strides, 2): per stride, hip and knee.
    """

    config: object
    record: np.ndarray
    params: np.ndarray
    z_factors: np.ndarray
    active_torque_rms_nm: np.ndarray
    estimate_rms_nm: np.ndarray
    metrics: dict

    def _column(self, quantity: str) -> np.ndarray:
        return RECORD.columns(self.record, [f"{joint}_{quantity}" for joint in CHANNELS])

    @property
    def time_s(self) -> np.ndarray:
        """Sample times of the record [s]."""
        return RECORD.column(self.record, "time")

    @property
    def angle_rad(self) -> np.ndarray:
        """Measured joint angles (T, 4) in CHANNELS order [rad]."""
        return self._column("angle")

    @property
    def reference_rad(self) -> np.ndarray:
        """Reference joint angles (T, 4) [rad]."""
        return self._column("reference")

    @property
    def active_torque_nm(self) -> np.ndarray:
        """True active patient torque, the interaction torque (T, 4) [N m]."""
        return self._column("active_torque")

    @property
    def measured_torque_nm(self) -> np.ndarray:
        """Measured drive torque tau_BS (T, 4) [N m]."""
        return self._column("measured_torque")

    def json_payload(self) -> dict:
        """What the JSON holds: cogait's version, the git commit and the resolved config
        (:func:`cogait.provenance.stamp`), then the metrics (with their diagnostics)."""
        return stamp(self.config.to_mapping()) | self.metrics

    def to_json(self, path: str | os.PathLike) -> None:
        """Write :meth:`json_payload` as JSON, atomically (a failure leaves no half-written file)."""
        write_json_atomic(path, self.json_payload())

    def save(self, path: str | os.PathLike) -> None:
        """Write all arrays and the JSON payload (provenance and metrics) to an .npz file."""
        np.savez_compressed(path, time_s=self.time_s, angle_rad=self.angle_rad,
                            reference_rad=self.reference_rad, active_torque_nm=self.active_torque_nm,
                            measured_torque_nm=self.measured_torque_nm, params=self.params,
                            z_factors=self.z_factors, active_torque_rms_nm=self.active_torque_rms_nm,
                            estimate_rms_nm=self.estimate_rms_nm, metrics=json_text(self.json_payload()))

    def plot(self, out_dir: str | os.PathLike, prefix: str = "") -> list[Path]:
        """Paper-style figures (Fig. 5-7 of the seed) as PNG files; returns their paths."""
        from cogait.devices.lokomat.figures import trial_figures

        return trial_figures(self, Path(out_dir), prefix)


def _strict(value):
    """NaN and infinities become null (strict JSON); containers are walked."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_strict(v) for v in value]
    return value


def json_text(payload: dict) -> str:
    """``payload`` as strict JSON text (NaN and infinities as null), indented."""
    return json.dumps(_strict(payload), indent=2, allow_nan=False)


def write_json_atomic(path: str | os.PathLike, payload: dict) -> None:
    """Serialise first (NaN as null), then write a temporary file beside ``path`` and rename it into place. An
    OSError names ``path``, never the temporary file."""
    text = json_text(payload)
    target = Path(path)
    tmp = target.parent / f".{target.name}.{os.getpid()}.{secrets.token_hex(6)}.tmp"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        # created exclusively with mode 0666, which the umask trims as for any new file (mkstemp's private
        # 0600 would outlive the rename)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as e:
        raise OSError(e.errno, f"cannot write {target}: {e.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
        os.replace(tmp, target)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(e.errno, f"cannot write {target}: {e.strerror}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
