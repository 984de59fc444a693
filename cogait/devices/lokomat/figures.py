"""Paper-style figures of one simulated Lokomat trial (after Jezernik, Colombo, Morari 2004, Figs. 5-7).

- ``fig5``: interaction (active patient) torque RMS per stride, hip and knee, true and estimated, and the Z
  factors of each stride's fit (Z1, Z2 in one panel; Z3, Z4 in another where the algorithm computes them).
- ``fig6``: initial, desired and adapted hip and knee trajectories over one nominal stride (solid,
  dashed, dash-dot, as the seed's Fig. 6).
- ``fig7``: the six trajectory parameters over strides, the patient's desired values dashed, the therapist's
  bounds dotted (an axis takes in a bound only when the data comes near it; a legend names only lines in view).

Stride numbers on the axes count from 1. Figures are drawn on :class:`matplotlib.figure.Figure`
directly (Agg canvas), so no window is ever opened and pyplot's global state is not touched.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES, TrajectoryParams
from cogait.gait.nominal import NominalGait
from cogait.units import DEG_PER_RAD

DPI = 120
TITLE_FONTSIZE = 10
JOINT_LABELS = ("hip", "knee")
_COLOURS = ("tab:blue", "tab:orange")


def trial_figures(result, out_dir: Path, prefix: str = "", label: str = "") -> list[Path]:
    """Write ``{prefix}fig5.png``, ``{prefix}fig6.png`` and ``{prefix}fig7.png`` under ``out_dir``.

    ``result`` is a :class:`cogait.devices.lokomat.result.LokomatResult`; ``label`` (e.g. which trial of a study
    it is) heads each title. Returns the written paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    writers = (("fig5", _fig5_torques_and_z), ("fig6", _fig6_trajectories), ("fig7", _fig7_parameters))
    paths = []
    for name, draw in writers:
        fig = draw(result, label)
        path = out / f"{prefix}{name}.png"
        _save(fig, path)
        paths.append(path)
    return paths


def describe(metrics: dict) -> str:
    """Which law, minimiser, extent w, estimator and models made a trial: one line, plus a second line
    naming the torque / acceleration models of the inverse and direct laws."""
    algorithm = metrics.get("algorithm", "?")
    text = f"{algorithm} algorithm"
    models = []
    if algorithm != "none":
        text += f", {metrics.get('optimiser', '?').replace('_', '-')}"
        w = metrics.get("extent_w")
        w_offset = metrics.get("offset_extent_w")
        if w is not None:
            text += f", w = {w:g}"
        if w_offset is not None and w_offset != w:
            text += f" (offsets {w_offset:g})"
        if algorithm in ("inverse", "direct") and metrics.get("torque_model"):
            models.append(f"torque model {metrics['torque_model'].replace('_', ' ')}")
        if algorithm == "direct" and metrics.get("acceleration_model"):
            models.append(f"acceleration model {metrics['acceleration_model'].replace('_', ' ')}")
    text += f"; estimator: {metrics.get('estimator', '?').replace('_', ' ')}"
    if metrics.get("protocol") == "open_loop":
        text += " (open loop)"
    if metrics.get("coupling") == "brace":
        text += "; patient coupled at the braces"
    return text + ("\n" + ", ".join(models) if models else "")


def _heading(title: str, result, label: str) -> str:
    """A figure's title: what it shows, which trial (``label``, when given) and what made it."""
    return "\n".join(x for x in (title, label, describe(result.metrics)) if x)


def _new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)  # a renderer from the start, so that the title can be measured before it is saved
    return fig


def _suptitle(fig: Figure, text: str) -> None:
    """The figure's title, each line too wide for the figure wrapped at spaces into as few lines of even length as
    fit: a trial's label and its law's description can be longer than the figure is wide, and a centred line
    runs off both edges."""
    title = fig.suptitle(text, fontsize=TITLE_FONTSIZE)
    renderer = fig.canvas.get_renderer()
    font = title.get_fontproperties()
    room = 0.96 * fig.bbox.width

    def fits(piece: str) -> bool:
        return renderer.get_text_width_height_descent(piece, font, ismath=False)[0] <= room

    lines = []
    for line in text.splitlines():
        pieces = [line]
        for k in range(1, len(line.split()) + 1):
            width = -(-len(line) // k)
            pieces = textwrap.wrap(line, width, break_on_hyphens=False)
            while len(pieces) > k:  # words do not split evenly: widen until k lines hold them
                width += 1
                pieces = textwrap.wrap(line, width, break_on_hyphens=False)
            if all(fits(piece) for piece in pieces):
                break
        lines += pieces
    title.set_text("\n".join(lines))


def _shown(ax, line) -> bool:
    """Whether any of ``line`` lies inside the axes' limits (drawn, it would be seen)."""
    path = line.get_transform().transform_path(line.get_path())
    return path.intersects_bbox(ax.bbox, filled=False)


def _legend(ax) -> None:
    """A legend of the lines the axes show, once per label: a line outside the limits (a therapist's bound
    far from the data) is left out, for the legend would name a line no one can find."""
    handles = {}
    for line in ax.get_lines():
        label = line.get_label()
        if not label.startswith("_") and label not in handles and _shown(ax, line):
            handles[label] = line
    if handles:
        ax.legend(handles=list(handles.values()), loc="best", fontsize=8, frameon=False)


def _save(fig: Figure, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


def _stride_markers(ax, result) -> None:
    """Dotted vertical lines where the patient starts acting and where adaptation starts."""
    config = result.config
    n = result.active_torque_rms_nm.shape[0]
    onset = getattr(getattr(config, "patient", None), "onset_stride", None)
    baseline = getattr(config, "baseline_strides", None)
    if onset is not None and 0 < onset < n:
        ax.axvline(onset + 0.5, color="0.5", linestyle=":", linewidth=1.0, label="patient active")
    if (baseline is not None and result.metrics.get("algorithm") != "none" and 0 < baseline < n
            and baseline != onset):
        ax.axvline(baseline + 0.5, color="0.3", linestyle="-.", linewidth=0.8, label="adaptation starts")


def _fig5_torques_and_z(result, label: str = "") -> Figure:
    rms = np.asarray(result.active_torque_rms_nm)
    z = np.asarray(result.z_factors)
    strides = np.arange(1, rms.shape[0] + 1)
    has_z34 = bool(np.isfinite(z[:, 2:4]).any())
    has_z12 = bool(np.isfinite(z[:, 0:2]).any())
    n_panels = 1 + has_z12 + has_z34
    fig = _new_figure((7.5, 2.4 + 1.9 * n_panels))
    axes = fig.subplots(n_panels, 1, sharex=True, squeeze=False)[:, 0]

    ax = axes[0]
    estimate = np.asarray(result.estimate_rms_nm)
    # open loop the estimator is handed the true torques: a dashed line alone would vanish into the solid one,
    # so the estimate also carries open rings, drawn above the truth
    every = max(1, round(len(strides) / 25))
    for j, joint in enumerate(JOINT_LABELS):
        ax.plot(strides, rms[:, j], color=_COLOURS[j], linewidth=1.4, zorder=2, label=f"{joint}, true")
        ax.plot(strides, estimate[:, j], color=_COLOURS[j], linewidth=1.0, linestyle="--", marker="o",
                markersize=3.5, markerfacecolor="white", markevery=every, zorder=3, label=f"{joint}, estimated")
    _stride_markers(ax, result)
    ax.set_ylabel("interaction torque\nRMS per stride [N m]")
    ax.set_title("A: interaction torques, true and as the estimator saw them", loc="left", fontsize=10)

    panels = []
    if has_z12:
        panels.append(("B: Z factors of the torque / angle fit", (0, 1)))
    if has_z34:
        panels.append(("C: Z factors of the acceleration fit", (2, 3)))
    for ax, (title, cols) in zip(axes[1:], panels, strict=True):
        for k, col in enumerate(cols):
            ax.plot(strides, z[:, col], marker=".", markersize=3, linewidth=1.0, color=_COLOURS[k],
                    label=f"Z{col + 1} ({JOINT_LABELS[k]})")
        ax.axhline(1.0, color="0.6", linewidth=0.8, linestyle="--")
        ax.set_ylabel("Z [-]")
        ax.set_title(title, loc="left", fontsize=10)
        ax.set_ylim(bottom=0.0)
    axes[-1].set_xlabel("stride")
    axes[-1].set_xlim(0.5, strides[-1] + 0.5)
    for ax in axes:
        _legend(ax)
    _suptitle(fig, _heading("Interaction torques and Z factors", result, label))
    fig.tight_layout()
    return fig


def _degrees_to_params(values: dict) -> TrajectoryParams:
    return TrajectoryParams.from_degrees(**{k: float(values[k]) for k in PARAM_NAMES})


def _fig6_trajectories(result, label: str = "") -> Figure:
    period = float(getattr(result.config, "stride_period_s", 2.0))
    gait = NominalGait(period)
    initial = TrajectoryParams.from_array(np.asarray(result.params[0], dtype=float))
    desired = _degrees_to_params(result.metrics["desired_params"])
    adapted = _degrees_to_params(result.metrics["final_params"])
    t = np.linspace(0.0, period, 401)
    curves = (("initial", initial, "-", "0.35"), ("desired", desired, "--", "tab:green"),
              ("adapted", adapted, "-.", "tab:red"))
    fig = _new_figure((7.5, 6.0))
    axes = fig.subplots(2, 1, sharex=True)
    for j, (ax, joint) in enumerate(zip(axes, JOINT_LABELS, strict=True)):
        for name, params, style, colour in curves:
            ax.plot(t, params.angles(gait, t)[:, j] * DEG_PER_RAD, linestyle=style, color=colour,
                    linewidth=1.5, label=name)
        ax.set_ylabel(f"{joint} flexion [deg]")
        ax.set_title(f"{'AB'[j]}: {joint}", loc="left", fontsize=10)
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(f"time from heel strike [s] (nominal stride {period:g} s)")
    axes[-1].set_xlim(0.0, period)
    for ax in axes:
        _legend(ax)
    _suptitle(fig, _heading("Initial, desired and adapted trajectories", result, label))
    fig.tight_layout()
    return fig


def _min_span(ax, span: float) -> None:
    low, high = ax.get_ylim()
    if high - low < span:
        mid = 0.5 * (low + high)
        ax.set_ylim(mid - 0.5 * span, mid + 0.5 * span)
    ax.ticklabel_format(axis="y", useOffset=False)


def _bounds(result) -> dict | None:
    """{parameter: (low, high)} of the therapist's boxes (d in deg), or None without an adapting law."""
    config = result.config
    if result.metrics.get("algorithm", "none") == "none" or not hasattr(config, "adaptation_settings"):
        return None
    lower, upper = config.adaptation_settings().bounds.arrays()
    scale = np.where([name.startswith("d") for name in PARAM_NAMES], DEG_PER_RAD, 1.0)
    return {name: (lower[i] * scale[i], upper[i] * scale[i]) for i, name in enumerate(PARAM_NAMES)}


def _bound_lines(ax, bounds: tuple[float, float]) -> None:
    """Dotted lines at the bounds; the axis keeps its data's range unless the data comes near a bound, so a
    parameter far from its box is not flattened, and one at its bound shows it. Both lines carry the label:
    the legend names whichever of them is in view."""
    low, high = ax.get_ylim()
    span = high - low
    for bound in bounds:
        ax.axhline(bound, color="tab:red", linestyle=(0, (1, 2)), linewidth=1.0, label="therapist's bounds")
        if low - 0.1 * span <= bound <= high + 0.1 * span:
            low, high = min(low, bound - 0.05 * span), max(high, bound + 0.05 * span)
    ax.set_ylim(low, high)


def _fig7_parameters(result, label: str = "") -> Figure:
    params = np.array(result.params, dtype=float)
    params[:, [2, 5]] *= DEG_PER_RAD
    desired = result.metrics["desired_params"]
    bounds = _bounds(result)
    x = np.arange(1, params.shape[0] + 1)  # row s is in force during stride s + 1; the last is final
    fig = _new_figure((9.0, 7.0))
    axes = fig.subplots(3, 2, sharex=True)
    # (letter, unit, smallest y span shown: tiny changes are not blown up to the full panel)
    quantities = (("a", "-", 0.04), ("c", "-", 0.04), ("d", "deg", 2.0))
    for j, joint in enumerate(JOINT_LABELS):
        for row, (letter, unit, min_span) in enumerate(quantities):
            name = f"{letter}{j + 1}"
            col = PARAM_NAMES.index(name)
            ax = axes[row, j]
            ax.plot(x, params[:, col], drawstyle="steps-post", color=_COLOURS[j], linewidth=1.4,
                    label="adapted")
            ax.axhline(float(desired[name]), color="tab:green", linestyle="--", linewidth=1.2,
                       label="desired")
            if bounds is not None:
                _bound_lines(ax, bounds[name])
            _stride_markers(ax, result)
            ax.set_ylabel(f"{name} [{unit}]")
            _min_span(ax, min_span)
            ax.grid(True, linewidth=0.4, alpha=0.5)
            if row == 0:
                ax.set_title(f"{joint} ({letter}{j + 1}, c{j + 1}, d{j + 1})", fontsize=10)
        axes[-1, j].set_xlabel("stride")
    axes[-1, 0].set_xlim(0.5, x[-1] + 0.5)
    for ax in axes[0]:  # once every limit is final: what the legend names must be in view
        _legend(ax)
    _suptitle(fig, _heading("Trajectory parameters over strides", result, label))
    fig.tight_layout()
    return fig
