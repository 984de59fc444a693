"""The seed's Fig. 9 as cogait walks it (seed 002, "Results"): the contact point's path against the plan over one
stance, (a) the first, with no disturbance and the leg starting below the heel-strike point (the trial's own start,
``start_below_m``), (b) the second stride's, walked in the gait, with three short hip and knee torque pulses in it;
the events marked in both and z stretched so that millimetres of error show (the path figure's helpers,
cogait.devices.skywalker.figures).

The pulses of (b): 8 N m at the hip and 4 N m at the knee for 50 ms, at 0.15, 0.35 and 0.55 s after the heel strike
(the seed prints no sizes or times; these are the issue's recovery case, each pulse ending at least 0.15 s before
the planned toe-off). Each panel's title gives its stance RMS and, in (b), each pulse's recovery time.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from cogait.devices.events import EventLog
from cogait.devices.skywalker.channels import CHANNELS
from cogait.devices.skywalker.config import Disturbance, SkywalkerConfig
from cogait.devices.skywalker.figures import DPI, TITLE_FONTSIZE, draw_path, new_figure, no_data, stance_segments
from cogait.devices.skywalker.metrics import contact_error, recovery_times, stance_rows
from cogait.devices.skywalker.simulate import Run, simulate

#: (b)'s pulses: (hip, knee) [N m], their length [s] and their times after the heel strike [s]
PULSE_NM = (8.0, 4.0)
PULSE_S = 0.05
PULSE_TIMES_S = (0.15, 0.35, 0.55)
_R = CHANNELS.ix


def fig9_runs(config: SkywalkerConfig) -> tuple[Run, Run]:
    """(a): one stride of ``config`` (its geometry, gains and start) without its disturbances; (b): two strides,
    the three pulses in the second, kept from the second's heel strike on."""
    pulses = tuple(Disturbance(stride=2, t_s=t, hip_nm=PULSE_NM[0], knee_nm=PULSE_NM[1], duration_s=PULSE_S)
                   for t in PULSE_TIMES_S)
    quiet = simulate(dataclasses.replace(config, strides=1, legs=1, disturbances=()))
    return quiet, _from_stride(simulate(dataclasses.replace(config, strides=2, legs=1, disturbances=pulses)), 2)


def _from_stride(run: Run, stride: int) -> Run:
    """``run`` from stride ``stride``'s heel strike on (its rows, events and strides; the whole run if it walked
    fewer)."""
    if len(run.stride_starts) < stride:
        return run
    start = float(run.stride_starts[stride - 1])
    keep = run.events.rows[:, 1] >= start
    return dataclasses.replace(run, rows=run.rows[run.rows[:, _R.time] > start],
                               events=EventLog(run.events.events, run.events.rows[keep]),
                               stride_starts=run.stride_starts[stride - 1:])


def _stance_rms_mm(run: Run) -> float:
    error = contact_error(run.rows)[stance_rows(run.rows)]
    return 1e3 * math.sqrt(float((error ** 2).mean())) if error.size else math.nan


def _recoveries(run: Run) -> str:
    return ", ".join("never" if r is None else f"{r * 1e3:.0f} ms" for r in recovery_times(run))


def fig9_figure(quiet: Run, pushed: Run):
    """The two panels (module docstring)."""
    fig = new_figure((10.0, 8.5))
    axes = fig.subplots(2, 1)
    titles = (f"(a) the first stance, no disturbance, the heel landing {quiet.config.start_below_m * 1e3:.0f} mm "
              f"below its point: stance RMS {_stance_rms_mm(quiet):.1f} mm",
              f"(b) the second, hip {PULSE_NM[0]:g} N m and knee {PULSE_NM[1]:g} N m for {PULSE_S * 1e3:.0f} ms at "
              f"{', '.join(f'{t:g}' for t in PULSE_TIMES_S)} s: stance RMS {_stance_rms_mm(pushed):.1f} mm, "
              f"back within 2 mm after {_recoveries(pushed)}")
    handles = []
    for ax, run, title in zip(axes, (quiet, pushed), titles, strict=True):
        segments = stance_segments(run)
        if segments:
            handles = draw_path(ax, run, segments)  # (b)'s, with its pulses, make the legend
            ax.margins(x=0.03, y=0.18)
            ax.set_xlabel("x, forward of the hip [m]")
            ax.set_ylabel("z, above the hip [m]")
            ax.grid(True, linewidth=0.4, alpha=0.5)
        else:
            no_data(ax, "no stance with a plan in this run")
        ax.set_title(title, loc="left", fontsize=9)
    if handles:
        axes[1].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    config = quiet.config
    fig.suptitle(f"MIT-Skywalker, cf. the seed's Fig. 9: the contact point against the plan over a stance (geometry "
                 f"{config.geometry}, gains {config.gains}; z stretched)", fontsize=TITLE_FONTSIZE)
    fig.tight_layout()
    return fig


def write_fig9(config: SkywalkerConfig, folder: Path, name: str = "skywalker_fig9.png") -> Path:
    """Walk (a) and (b) for ``config`` and write the figure under ``folder`` (made if missing)."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig9_figure(*fig9_runs(config)).savefig(path, dpi=DPI)
    return path
